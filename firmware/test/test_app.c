/* The app on the host port: downlink -> light -> report, console, alive,
 * trace, as the node would do them. */
#include <stdlib.h>
#include <string.h>

#include "alive.h"
#include "board_host.h"
#include "link_host.h"
#include "tests.h"
#include "vlp_app.h"
#include "vlp_host.h"

typedef struct {
    board_t board;
    link_host_t link;
    vlp_app_t app;
    char trace[BOARD_HOST_UART_OUT];
} node_t;

static node_t *node_new(bool joined, uint32_t alive_s)
{
    node_t *n = calloc(1, sizeof(*n));
    vlp_app_config_t cfg;

    board_host_init(&n->board);
    link_host_init(&n->link, vlp_app_on_downlink, &n->app, joined);
    vlp_app_config_default(&cfg);
    cfg.alive_period_s = alive_s;
    cfg.console_echo = false;
    vlp_app_init(&n->app, &n->board, link_host_as_link(&n->link), &cfg);
    vlp_app_poll(&n->app);
    return n;
}

static const char *trace(node_t *n)
{
    board_host_uart_take(&n->board, n->trace, sizeof(n->trace));
    return n->trace;
}

/* Delivers a downlink and returns the fPort 2 report bytes (hex). */
static bool downlink(node_t *n, const char *hex, char *report_hex, size_t cap)
{
    uint8_t b[64];
    int len = hex_decode(hex, b, sizeof(b));
    link_host_frame_t f;

    link_host_deliver(&n->link, VLP_FPORT_LIGHT, b, (size_t)len);
    if (!link_host_pop(&n->link, &f) || f.fport != VLP_FPORT_REPORT) {
        return false;
    }
    hex_encode(f.data, f.len, report_hex, cap);
    return true;
}

static const char *vector_hex(const char *section, const char *which, const char *name)
{
    const json_node_t *c;

    for (c = json_child(&V, vec_list(section, which)); c; c = json_next(&V, c)) {
        const char *nm = json_get_str(&V, c, "name");
        if (nm != NULL && strcmp(nm, name) == 0) {
            return json_get_str(&V, c, "hex");
        }
    }
    return NULL;
}

static void test_boot_applies_the_thesis_default_sine(void)
{
    node_t *n = node_new(true, 0);
    const char *t = trace(n);

    EXPECT(n->board.dac.running && !n->board.pwm.running, "DAC on, PWM off");
    EXPECT(n->board.mux == BOARD_MUX_DAC, "mux on DAC path");
    EXPECT(n->board.pb12 == BOARD_PIN_ANALOG, "PB12 high impedance");
    EXPECT(n->app.light.cur.req.modulation == VLP_MOD_SIN && n->app.light.cur.req.frequency_hz == 100 &&
               n->app.light.cur.req.level_pct == 75,
           "default sine 100 Hz 75 %%");
    EXPECT(n->app.light.cur.achieved_mhz == 100000u, "exactly 100 Hz");
    EXPECT(n->board.dac.table == n->app.light.table && n->board.dac.len == 1000, "DMA table N %u", n->board.dac.len);
    EXPECT(strstr(t, "SINUS(2)") && strstr(t, "Amplitude: 75 %"), "boot trace:\n%s", t);
    free(n);
}

/* Figure 4.4: the received configuration, then the applied parameters. */
static void test_trace_follows_figure_4_4(void)
{
    node_t *n = node_new(true, 0);
    char rep[64];
    const char *t;
    static const char *const order_sin[] = {"LGHT_PARSER: Received configuration", "Modulation: SINUS(2),",
                                            "Frequency: 1000 Hz,", "Amplitude: 100 %,", "Phase: 0 deg",
                                            "LIGHT_CONF: Setting light modulation", "SIN: Setting ...",
                                            "SIN: Parameters:", "Frequency: 1000 Hz (achieved 1000.000 Hz),",
                                            "Amplitude: 100 %,", "REPORT: fPort 2 0002000f4240640000"};
    static const char *const order_pwm[] = {"Modulation: PWM(1),", "Frequency: 500 Hz,", "DutyCycle: 50",
                                            "PWM: Setting ...", "PWM: Parameters:",
                                            "Frequency: 500 Hz (achieved 500.000 Hz),",
                                            "Duty Cycle: 50 % (achieved 50.00 %),", "TIM21 PSC=0 ARR=63999 CCR2=32000"};
    const char *at;
    size_t i;

    trace(n);
    EXPECT(downlink(n, "02000003e8640000", rep, sizeof(rep)), "report");
    t = trace(n);
    for (at = t, i = 0; i < sizeof(order_sin) / sizeof(order_sin[0]); i++) {
        const char *hit = strstr(at, order_sin[i]);
        EXPECT(hit != NULL, "missing (in order) '%s' in:\n%s", order_sin[i], t);
        at = hit ? hit : at;
    }
    EXPECT(downlink(n, "01000001f432", rep, sizeof(rep)), "report");
    t = trace(n);
    for (at = t, i = 0; i < sizeof(order_pwm) / sizeof(order_pwm[0]); i++) {
        const char *hit = strstr(at, order_pwm[i]);
        EXPECT(hit != NULL, "missing (in order) '%s' in:\n%s", order_pwm[i], t);
        at = hit ? hit : at;
    }
    /* Timestamps as in the figure: <s>s<ms>: */
    board_host_advance(&n->board, 1713809);
    vlp_app_poll(&n->app);
    EXPECT(downlink(n, "00", rep, sizeof(rep)), "report");
    t = trace(n);
    EXPECT(strstr(t, "1713s809:LIGHT_CONF: Setting light modulation") != NULL, "timestamp:\n%s", t);
    free(n);
}

static void test_every_valid_vector_is_applied_and_reported(void)
{
    const json_node_t *c;

    for (c = json_child(&V, vec_list("downlink_light_config", "valid")); c; c = json_next(&V, c)) {
        node_t *n = node_new(true, 0);
        const char *hex = json_get_str(&V, c, "hex");
        uint8_t b[16], r[16];
        int len = hex_decode(hex, b, sizeof(b));
        char rep[64];
        vlp_light_t want;
        vlp_report_t got;
        double err;

        case_begin("app applies: %s", json_get_str(&V, c, "name"));
        vlp_light_parse(b, (size_t)len, &want, NULL);
        EXPECT(downlink(n, hex, rep, sizeof(rep)), "no report");
        EXPECT(hex_decode(rep, r, sizeof(r)) == 9 && vlp_report_parse(r, 9, &got, NULL) == VLP_OK, "report %s",
               rep);
        EXPECT(got.result == 0 && got.modulation == want.modulation && got.level_pct == want.level_pct &&
                   got.phase_deg == want.phase_deg,
               "report %s", rep);
        if (want.modulation == VLP_MOD_OFF) {
            EXPECT(got.achieved_mhz == 0 && !n->board.pwm.running && !n->board.dac.running &&
                       n->board.mux == BOARD_MUX_PWM,
                   "off: outputs stopped");
        } else {
            err = ((double)got.achieved_mhz / 1000.0 - want.frequency_hz) / want.frequency_hz;
            /* PWM up to 100 kHz has only 320 counts per period: 0.16 %. */
            EXPECT(err < 0.002 && err > -0.002, "achieved %u mHz for %u Hz", got.achieved_mhz, want.frequency_hz);
        }
        if (want.modulation == VLP_MOD_PWM) {
            EXPECT(n->board.pwm.running && !n->board.dac.running && n->board.mux == BOARD_MUX_PWM, "PWM path");
            EXPECT(board_host_pwm_mhz(&n->board) == got.achieved_mhz, "board %u vs report %u",
                   board_host_pwm_mhz(&n->board), got.achieved_mhz);
        }
        if (want.modulation == VLP_MOD_SIN) {
            EXPECT(n->board.dac.running && !n->board.pwm.running && n->board.mux == BOARD_MUX_DAC, "DAC path");
            EXPECT(board_host_dac_sample_rate_hz(&n->board) <= SG_DAC_MAX_RATE_HZ, "DAC rate %u",
                   board_host_dac_sample_rate_hz(&n->board));
        }
        EXPECT(n->board.pb12 == BOARD_PIN_ANALOG, "PB12");
        case_end();
        free(n);
    }
}

static void test_every_invalid_vector_keeps_the_light(void)
{
    const json_node_t *c;

    for (c = json_child(&V, vec_list("downlink_light_config", "invalid")); c; c = json_next(&V, c)) {
        node_t *n = node_new(true, 0);
        char rep[64];
        char keep_pwm[64];
        uint32_t starts_pwm, starts_dac;
        board_t before;
        vlp_status_t want = status_from_name(json_get_str(&V, c, "error"));
        uint8_t r[16];
        vlp_report_t got;

        case_begin("app keeps light on: %s", json_get_str(&V, c, "name"));
        /* Running PWM 300 Hz 20 % first. */
        EXPECT(downlink(n, "010000012c14", keep_pwm, sizeof(keep_pwm)), "setup");
        starts_pwm = n->board.pwm.starts;
        starts_dac = n->board.dac.starts;
        before = n->board;
        EXPECT(downlink(n, json_get_str(&V, c, "hex"), rep, sizeof(rep)), "no report");
        EXPECT(hex_decode(rep, r, sizeof(r)) == 9 && vlp_report_parse(r, 9, &got, NULL) == VLP_OK, "report");
        EXPECT(got.result == (uint8_t)want, "result %u, want %u", got.result, want);
        /* The report describes the kept light: same bytes as before but the result. */
        EXPECT(strcmp(rep + 2, keep_pwm + 2) == 0, "report %s vs kept %s", rep, keep_pwm);
        EXPECT(n->board.pwm.starts == starts_pwm && n->board.dac.starts == starts_dac, "hardware reprogrammed");
        EXPECT(n->board.pwm.running && n->board.pwm.psc == before.pwm.psc && n->board.pwm.arr == before.pwm.arr &&
                   n->board.pwm.ccr == before.pwm.ccr && n->board.mux == BOARD_MUX_PWM,
               "registers changed");
        EXPECT(n->app.stats.rejected == 1, "rejected count %u", n->app.stats.rejected);
        case_end();
        free(n);
    }
}

static void test_reports_match_the_report_vectors(void)
{
    static const struct {
        const char *setup;  /* downlink before (or NULL) */
        const char *down;   /* downlink vector name */
        const char *report; /* expected report vector name */
    } cases[] = {
        {NULL, "thesis PWM 100 Hz 50 %", "applied PWM 100.000 Hz 50 %"},
        {NULL, "thesis default sine 100 Hz 75 %", "applied default sine 100 Hz 75 %"},
        {NULL, "sine highest frequency, amplitude 100 %, phase 359", "applied sine 10 kHz 100 % 359 deg"},
        {NULL, "off", "applied off"},
        {NULL, "sine as PWM-sized payload (the thesis's fall-through)", "bad length, kept the default sine"},
        {"00", "PWM frequency 0", "out of range, kept off"},
    };
    size_t i;

    for (i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        node_t *n = node_new(true, 0);
        const char *down = vector_hex("downlink_light_config", "valid", cases[i].down);
        const char *want = vector_hex("uplink_config_report", "valid", cases[i].report);
        char rep[64], tmp[64];

        if (down == NULL) {
            down = vector_hex("downlink_light_config", "invalid", cases[i].down);
        }
        case_begin("report bytes: %s -> %s", cases[i].down, cases[i].report);
        EXPECT(down != NULL && want != NULL, "vector missing");
        if (cases[i].setup != NULL) {
            EXPECT(downlink(n, cases[i].setup, tmp, sizeof(tmp)), "setup");
        }
        EXPECT(down && downlink(n, down, rep, sizeof(rep)), "no report");
        EXPECT(want && strcmp(rep, want) == 0, "report %s, want %s", rep, want ? want : "?");
        case_end();
        free(n);
    }
}

static void test_unknown_modulation_keeps_pwm_300(void)
{
    node_t *n = node_new(true, 0);
    char rep[64];
    uint8_t r[16];
    vlp_report_t got;

    EXPECT(downlink(n, "010000012c14", rep, sizeof(rep)), "setup");
    EXPECT(downlink(n, "03", rep, sizeof(rep)), "report");
    EXPECT(hex_decode(rep, r, sizeof(r)) == 9 && vlp_report_parse(r, 9, &got, NULL) == VLP_OK, "parse");
    /* The vector says 300000 mHz; the registers give 299.999 or 300.002 Hz. */
    EXPECT(got.result == 2 && got.modulation == 1 && got.level_pct == 20 && got.achieved_mhz >= 299850 &&
               got.achieved_mhz <= 300150,
           "report %s", rep);
    free(n);
}

static void test_other_ports_are_ignored(void)
{
    node_t *n = node_new(true, 0);
    static const uint8_t p[] = {1, 0, 0, 0, 100, 50};
    link_host_frame_t f;

    trace(n);
    link_host_deliver(&n->link, 11, p, sizeof(p));
    link_host_deliver(&n->link, 0, NULL, 0);
    EXPECT(!link_host_pop(&n->link, &f), "no report for other ports");
    EXPECT(n->board.dac.running && n->app.stats.other_port == 2, "light unchanged");
    EXPECT(strstr(trace(n), "ignored downlink on fPort 11") != NULL, "logged");
    free(n);
}

static void test_report_is_not_sent_when_not_joined(void)
{
    node_t *n = node_new(false, 0);
    static const uint8_t p[] = {0};
    link_host_frame_t f;

    link_host_deliver(&n->link, VLP_FPORT_LIGHT, p, sizeof(p));
    EXPECT(!link_host_pop(&n->link, &f), "uplink while not joined");
    EXPECT(n->app.stats.reports_failed == 1 && !n->board.dac.running, "applied, report counted as failed");
    free(n);
}

static void test_console_over_the_uart(void)
{
    node_t *n = node_new(true, 0);
    const char *t;
    link_host_frame_t f;

    trace(n);
    board_host_uart_input(&n->board, "pwm 500 50\r\n", 12);
    vlp_app_poll(&n->app);
    EXPECT(n->board.pwm.running && n->board.mux == BOARD_MUX_PWM && n->board.pwm.arr == 63999 &&
               n->board.pwm.ccr == 32000,
           "pwm 500 50: arr %u ccr %u", n->board.pwm.arr, n->board.pwm.ccr);
    EXPECT(!link_host_pop(&n->link, &f), "console sends no report");
    t = trace(n);
    EXPECT(strstr(t, "Received configuration (console)") && strstr(t, "PWM: Parameters:"), "trace:\n%s", t);

    board_host_uart_input(&n->board, "sin 1000 100 400\r", 17);
    vlp_app_poll(&n->app);
    t = trace(n);
    EXPECT(n->board.pwm.running && strstr(t, "error: out of range (phase_deg)"), "rejected and kept:\n%s", t);

    board_host_uart_input(&n->board, "sin 1000 100 90\rstatus\r", 23);
    vlp_app_poll(&n->app);
    t = trace(n);
    EXPECT(n->board.dac.running && n->board.mux == BOARD_MUX_DAC, "sine running");
    EXPECT(strstr(t, "STATUS: light SINUS(2) 1000 Hz (achieved 1000.000 Hz) 100 % 90 deg") != NULL, "status:\n%s", t);
    EXPECT(strstr(t, "STATUS: link joined") != NULL, "link state");

    board_host_uart_input(&n->board, "off\rbogus\rhelp\r", 15);
    vlp_app_poll(&n->app);
    t = trace(n);
    EXPECT(!n->board.dac.running && !n->board.pwm.running, "off");
    EXPECT(strstr(t, "unknown command") && strstr(t, "pwm <Hz 1-100000>"), "help and error:\n%s", t);
    free(n);
}

static void test_console_echo(void)
{
    board_t b;
    link_host_t lh;
    vlp_app_t *app = calloc(1, sizeof(*app));
    vlp_app_config_t cfg;
    char out[BOARD_HOST_UART_OUT];

    board_host_init(&b);
    link_host_init(&lh, vlp_app_on_downlink, app, false);
    vlp_app_config_default(&cfg);
    vlp_app_init(app, &b, link_host_as_link(&lh), &cfg);
    board_host_uart_take(&b, out, sizeof(out));
    board_host_uart_input(&b, "of\bff\r", 6);
    vlp_app_poll(app);
    board_host_uart_take(&b, out, sizeof(out));
    EXPECT(strncmp(out, "of\b \bff\r\n", 9) == 0, "echo: '%.12s'", out);
    free(app);
}

static void test_alive_schedule_and_content(void)
{
    node_t *n = node_new(false, 60);
    link_host_frame_t f;
    vlp_alive_t a;
    unsigned count = 0;
    int i;

    board_host_set_sensors(&n->board, 3300, 2315);
    board_host_advance(&n->board, 120000);
    vlp_app_poll(&n->app);
    EXPECT(!link_host_pop(&n->link, &f), "no alive before join");
    link_host_set_joined(&n->link, true);
    vlp_app_poll(&n->app);
    EXPECT(link_host_pop(&n->link, &f) && f.fport == VLP_FPORT_ALIVE, "alive at join");
    EXPECT(vlp_alive_parse(f.data, f.len, &a, NULL) == VLP_OK, "alive parses");
    EXPECT(a.battery_mv >= 3298 && a.battery_mv <= 3302, "battery %u", a.battery_mv);
    EXPECT(a.temperature_cc >= 2315 - 50 && a.temperature_cc <= 2315 + 50, "temperature %d", a.temperature_cc);
    EXPECT(a.modulation == VLP_MOD_SIN && a.uptime_s == 120, "modulation %u uptime %u", a.modulation, a.uptime_s);
    /* Ten minutes in 250 ms steps: ten more alives, no burst. */
    for (i = 0; i < 2400; i++) {
        board_host_advance(&n->board, 250);
        vlp_app_poll(&n->app);
        while (link_host_pop(&n->link, &f)) {
            count += f.fport == VLP_FPORT_ALIVE;
        }
    }
    EXPECT(count == 10, "%u alives in 10 min at 60 s", count);
    /* A long stall (e.g. a blocked loop) gives one alive, not a burst. */
    board_host_advance(&n->board, 600000);
    vlp_app_poll(&n->app);
    vlp_app_poll(&n->app);
    count = 0;
    while (link_host_pop(&n->link, &f)) {
        count++;
    }
    EXPECT(count == 1, "%u alives after a stall", count);
    free(n);
}

static void test_alive_disabled_and_tick_wrap(void)
{
    node_t *n = node_new(true, 0);
    link_host_frame_t f;

    n->board.tick_ms = 0xFFFFF000u;
    n->app.last_tick_ms = 0xFFFFF000u;
    board_host_advance(&n->board, 0x2000u);
    vlp_app_poll(&n->app);
    EXPECT(n->app.uptime_ms == 0x2000u, "uptime across the wrap: %llu", (unsigned long long)n->app.uptime_ms);
    EXPECT(!link_host_pop(&n->link, &f), "period 0 sends nothing");
    free(n);
}

static void test_sensor_conversion(void)
{
    /* STM32L0 factory points: VREFINT_CAL 1671 at 3.0 V; TS_CAL1 670 at 30 C,
     * TS_CAL2 905 at 130 C (typical values). */
    board_adc_sample_t s = {0};
    uint16_t mv;

    s.vrefint_cal = 1671;
    s.cal_vdda_mv = 3000;
    s.ts_cal1 = 670;
    s.ts_cal2 = 905;
    s.ts_cal1_c = 30;
    s.ts_cal2_c = 130;
    s.vrefint_raw = 1671;
    s.ts_raw = 670;
    EXPECT(alive_vdda_mv(&s) == 3000, "vdda %u", alive_vdda_mv(&s));
    EXPECT(alive_temperature_cc(&s, 3000) == 3000, "30 C: %d", alive_temperature_cc(&s, 3000));
    s.ts_raw = 905;
    EXPECT(alive_temperature_cc(&s, 3000) == 13000, "130 C: %d", alive_temperature_cc(&s, 3000));
    s.vrefint_raw = 1519; /* 3.3 V */
    mv = alive_vdda_mv(&s);
    EXPECT(mv == 3300, "3.3 V: %u", mv);
    /* At 3.3 V the same temperature reads 3000/3300 of the 3.0 V count. */
    s.ts_raw = 609;
    EXPECT(alive_temperature_cc(&s, mv) >= 2950 && alive_temperature_cc(&s, mv) <= 3050, "30 C at 3.3 V: %d",
           alive_temperature_cc(&s, mv));
    s.ts_raw = 0;
    EXPECT(alive_temperature_cc(&s, mv) < -10000, "cold end: %d", alive_temperature_cc(&s, mv));
    s.ts_raw = 4095;
    EXPECT(alive_temperature_cc(&s, 3600) == INT16_MAX, "saturates: %d", alive_temperature_cc(&s, 3600));
    s.vrefint_raw = 0;
    EXPECT(alive_vdda_mv(&s) == 0, "no reading");
    s.ts_cal2 = s.ts_cal1;
    EXPECT(alive_temperature_cc(&s, 3000) == 0, "bad calibration");
}

static void test_adc_failure_gives_zero_readings(void)
{
    node_t *n = node_new(true, 0);
    vlp_alive_t a;

    n->board.adc_fail = true;
    vlp_app_alive(&n->app, &a);
    EXPECT(a.battery_mv == 0 && a.temperature_cc == 0 && a.modulation == VLP_MOD_SIN, "zeros");
    free(n);
}

void test_app(void)
{
    RUN(test_boot_applies_the_thesis_default_sine);
    RUN(test_trace_follows_figure_4_4);
    test_every_valid_vector_is_applied_and_reported();
    test_every_invalid_vector_keeps_the_light();
    test_reports_match_the_report_vectors();
    RUN(test_unknown_modulation_keeps_pwm_300);
    RUN(test_other_ports_are_ignored);
    RUN(test_report_is_not_sent_when_not_joined);
    RUN(test_console_over_the_uart);
    RUN(test_console_echo);
    RUN(test_alive_schedule_and_content);
    RUN(test_alive_disabled_and_tick_wrap);
    RUN(test_sensor_conversion);
    RUN(test_adc_failure_gives_zero_readings);
}

/* The shared-library API, called directly. */
static void test_hostlib_api(void)
{
    vlp_host_node_t *node = vlp_host_node_new(30, 1);
    uint8_t rep[16], up[64], fport = 0;
    size_t rlen = 0, ulen = 0;
    vlp_host_signal_t sig;
    uint16_t table[SG_SINE_TABLE_MAX];
    char tr[256];
    static const uint8_t pwm[] = {0x01, 0x00, 0x00, 0x00, 0x64, 0x32};
    static const uint8_t bad[] = {0x02, 0x00, 0x00, 0x00, 0x64, 0x32};
    int n, total = 0;

    EXPECT(vlp_host_abi_version() == VLP_HOST_ABI_VERSION && vlp_host_signal_size() == sizeof(sig), "abi");
    EXPECT(node != NULL, "node");
    EXPECT(vlp_host_signal(node, &sig) == 0 && sig.modulation == 2 && sig.mux == 1 && sig.achieved_mhz == 100000 &&
               sig.table_len == 1000 && sig.level_pct == 75 && sig.pb12_hiz == 1 && sig.struct_size == sizeof(sig),
           "default signal");
    EXPECT(vlp_host_dac_table(node, table, SG_SINE_TABLE_MAX) == 1000 && table[0] == 1536, "table[0] %u", table[0]);
    EXPECT(vlp_host_dac_table(node, table, 10) == VLP_HOST_ESPACE, "small table buffer");
    EXPECT(vlp_host_pop_uplink(node, &fport, up, sizeof(up), &ulen) == 1 && fport == 1 && ulen == 9, "alive at join");
    EXPECT(vlp_host_downlink(node, 10, pwm, sizeof(pwm), rep, sizeof(rep), &rlen) == 0 && rlen == 9, "pwm");
    EXPECT(vlp_host_signal(node, &sig) == 0 && sig.modulation == 1 && sig.mux == 0 && sig.psc == 4 &&
               sig.arr == 63999 && sig.ccr == 32000 && sig.duty_permyriad == 5000 && sig.achieved_mhz == 100000,
           "pwm signal psc %u arr %u ccr %u", sig.psc, sig.arr, sig.ccr);
    EXPECT(vlp_host_dac_table(node, table, SG_SINE_TABLE_MAX) == 0, "no table while PWM");
    EXPECT(vlp_host_downlink(node, 10, bad, sizeof(bad), rep, sizeof(rep), &rlen) == 1 && rep[0] == 1 && rep[1] == 1,
           "bad length keeps pwm");
    EXPECT(vlp_host_downlink(node, 10, pwm, sizeof(pwm), rep, 4, &rlen) == VLP_HOST_ESPACE, "small report buffer");
    EXPECT(vlp_host_downlink(node, 3, pwm, sizeof(pwm), rep, sizeof(rep), &rlen) == 0 && rlen == 0, "other port");
    EXPECT(vlp_host_console(node, "sin 250 50 0", 12) == 0, "console");
    EXPECT(vlp_host_signal(node, &sig) == 0 && sig.modulation == 2 && sig.frequency_hz == 250, "console applied");
    EXPECT(vlp_host_console(node, "sin 250 50", 10) == CONSOLE_ERR_ARGS, "console error code");
    EXPECT(vlp_host_pop_uplink(node, &fport, up, sizeof(up), &ulen) == 0, "queue empty");
    EXPECT(vlp_host_advance(node, 30000) == 0 && vlp_host_pop_uplink(node, &fport, up, sizeof(up), &ulen) == 1 &&
               fport == 1 && up[4] == 2,
           "alive after 30 s");
    EXPECT(vlp_host_uptime_ms(node) == 30000, "uptime %llu", (unsigned long long)vlp_host_uptime_ms(node));
    EXPECT(vlp_host_set_sensors(node, 2900, -4000) == 0 && vlp_host_advance(node, 30000) == 0 &&
               vlp_host_pop_uplink(node, &fport, up, sizeof(up), &ulen) == 1,
           "alive");
    EXPECT(((up[0] << 8) | up[1]) >= 2898 && ((up[0] << 8) | up[1]) <= 2902, "battery %u", (up[0] << 8) | up[1]);
    EXPECT(vlp_host_set_joined(node, 0) == 0 && vlp_host_downlink(node, 10, pwm, 6, rep, 16, &rlen) ==
                                                   VLP_HOST_ENOREPORT,
           "no report when not joined");
    while ((n = vlp_host_read_trace(node, tr, sizeof(tr))) > 0) {
        total += n;
    }
    EXPECT(total > 500 && n == 0, "trace %d bytes", total);
    EXPECT(vlp_host_downlink(NULL, 10, pwm, 6, rep, 16, &rlen) == VLP_HOST_EARG, "NULL node");
    EXPECT(vlp_host_signal(node, NULL) == VLP_HOST_EARG, "NULL out");
    vlp_host_node_free(node);
    vlp_host_node_free(NULL);
}

static void test_hostlib_reports_even_when_uplinks_were_not_read(void)
{
    vlp_host_node_t *node = vlp_host_node_new(60, 1);
    static const uint8_t off[] = {0};
    uint8_t rep[16];
    size_t rlen = 0;

    /* An hour of alives nobody popped: the queue keeps the newest. */
    EXPECT(vlp_host_advance(node, 3600000u) == 0, "advance");
    EXPECT(vlp_host_downlink(node, 10, off, 1, rep, sizeof(rep), &rlen) == 0 && rlen == 9 && rep[0] == 0,
           "report after a full queue");
    vlp_host_node_free(node);
}

static void test_hostlib_nodes_are_independent(void)
{
    vlp_host_node_t *a = vlp_host_node_new(0, 1), *b = vlp_host_node_new(0, 1);
    static const uint8_t off[] = {0};
    uint8_t rep[16];
    size_t rlen;
    vlp_host_signal_t sa, sb;

    EXPECT(vlp_host_downlink(a, 10, off, 1, rep, sizeof(rep), &rlen) == 0, "a off");
    vlp_host_signal(a, &sa);
    vlp_host_signal(b, &sb);
    EXPECT(sa.modulation == 0 && sb.modulation == 2, "a %u b %u", sa.modulation, sb.modulation);
    vlp_host_node_free(a);
    vlp_host_node_free(b);
}

void test_hostlib(void)
{
    RUN(test_hostlib_api);
    RUN(test_hostlib_reports_even_when_uplinks_were_not_read);
    RUN(test_hostlib_nodes_are_independent);
}
