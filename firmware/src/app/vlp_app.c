#include "vlp_app.h"

#include "fmt.h"

#define LINE_MAX 160u

/* ---- trace ------------------------------------------------------------ */

static void out_line(vlp_app_t *app, fmt_t *f)
{
    fmt_str(f, "\r\n");
    board_uart_write(app->board, f->buf, f->len);
    fmt_reset(f);
}

/* "1713s809:" as in the thesis's Figure 4.4 (uptime seconds, milliseconds). */
static void stamp(vlp_app_t *app, fmt_t *f)
{
    fmt_u32(f, (uint32_t)(app->uptime_ms / 1000u));
    fmt_char(f, 's');
    if (app->uptime_ms % 1000u < 100u) {
        fmt_char(f, '0');
    }
    if (app->uptime_ms % 1000u < 10u) {
        fmt_char(f, '0');
    }
    fmt_u32(f, (uint32_t)(app->uptime_ms % 1000u));
    fmt_char(f, ':');
}

static void say(vlp_app_t *app, const char *tag, const char *text)
{
    char buf[LINE_MAX];
    fmt_t f;

    fmt_init(&f, buf, sizeof(buf));
    stamp(app, &f);
    fmt_str(&f, tag);
    fmt_str(&f, text);
    out_line(app, &f);
}

static const char *mod_label(uint8_t modulation)
{
    switch (modulation) {
    case VLP_MOD_OFF: return "OFF(0)";
    case VLP_MOD_PWM: return "PWM(1)";
    case VLP_MOD_SIN: return "SINUS(2)";
    default: return "UNKNOWN";
    }
}

static void fmt_hz_mhz(fmt_t *f, uint32_t mhz)
{
    fmt_fixed(f, (int64_t)mhz, 3);
    fmt_str(f, " Hz");
}

/* The request, one field a line, as LGHT_PARSER printed it. */
static void log_request(vlp_app_t *app, const char *source, const vlp_light_t *l)
{
    char buf[LINE_MAX];
    fmt_t f;

    fmt_init(&f, buf, sizeof(buf));
    stamp(app, &f);
    fmt_str(&f, "LGHT_PARSER: Received configuration (");
    fmt_str(&f, source);
    fmt_str(&f, "):");
    out_line(app, &f);
    fmt_str(&f, "Modulation: ");
    fmt_str(&f, mod_label(l->modulation));
    if (l->modulation == VLP_MOD_OFF) {
        out_line(app, &f);
        return;
    }
    fmt_char(&f, ',');
    out_line(app, &f);
    fmt_str(&f, "Frequency: ");
    fmt_u32(&f, l->frequency_hz);
    fmt_str(&f, " Hz,");
    out_line(app, &f);
    if (l->modulation == VLP_MOD_PWM) {
        fmt_str(&f, "DutyCycle: ");
        fmt_u32(&f, l->level_pct);
        out_line(app, &f);
        return;
    }
    fmt_str(&f, "Amplitude: ");
    fmt_u32(&f, l->level_pct);
    fmt_str(&f, " %,");
    out_line(app, &f);
    fmt_str(&f, "Phase: ");
    fmt_u32(&f, l->phase_deg);
    fmt_str(&f, " deg");
    out_line(app, &f);
}

/* What was applied: the requested values, the achieved frequency and the
 * register values, so a bench user can check the scope against them. */
static void log_applied(vlp_app_t *app)
{
    const light_plan_t *p = &app->light.cur;
    char buf[LINE_MAX];
    fmt_t f;

    say(app, "LIGHT_CONF: ", "Setting light modulation");
    fmt_init(&f, buf, sizeof(buf));
    if (p->req.modulation == VLP_MOD_OFF) {
        say(app, "OFF: ", "Outputs stopped, LED dark");
        return;
    }
    if (p->req.modulation == VLP_MOD_PWM) {
        say(app, "PWM: ", "Setting ...");
        say(app, "PWM: ", "Parameters:");
        fmt_str(&f, "Frequency: ");
        fmt_u32(&f, p->req.frequency_hz);
        fmt_str(&f, " Hz (achieved ");
        fmt_hz_mhz(&f, p->achieved_mhz);
        fmt_str(&f, "),");
        out_line(app, &f);
        fmt_str(&f, "Duty Cycle: ");
        fmt_u32(&f, p->req.level_pct);
        fmt_str(&f, " % (achieved ");
        fmt_fixed(&f, (int64_t)p->pwm.duty_permyriad, 2);
        fmt_str(&f, " %),");
        out_line(app, &f);
        fmt_str(&f, "TIM21 PSC=");
        fmt_u32(&f, p->pwm.psc);
        fmt_str(&f, " ARR=");
        fmt_u32(&f, p->pwm.arr);
        fmt_str(&f, " CCR2=");
        fmt_u32(&f, p->pwm.ccr);
        out_line(app, &f);
        return;
    }
    say(app, "SIN: ", "Setting ...");
    say(app, "SIN: ", "Parameters:");
    fmt_str(&f, "Frequency: ");
    fmt_u32(&f, p->req.frequency_hz);
    fmt_str(&f, " Hz (achieved ");
    fmt_hz_mhz(&f, p->achieved_mhz);
    fmt_str(&f, "),");
    out_line(app, &f);
    fmt_str(&f, "Amplitude: ");
    fmt_u32(&f, p->req.level_pct);
    fmt_str(&f, " %,");
    out_line(app, &f);
    fmt_str(&f, "Phase: ");
    fmt_u32(&f, p->req.phase_deg);
    fmt_str(&f, " deg,");
    out_line(app, &f);
    fmt_str(&f, "TIM6 PSC=");
    fmt_u32(&f, p->sine.psc);
    fmt_str(&f, " ARR=");
    fmt_u32(&f, p->sine.arr);
    fmt_str(&f, ", table ");
    fmt_u32(&f, p->sine.table_len);
    fmt_str(&f, " samples / ");
    fmt_u32(&f, p->sine.cycles);
    fmt_str(&f, " period(s), DAC ");
    fmt_u32(&f, p->sine.sample_rate_hz);
    fmt_str(&f, " S/s");
    out_line(app, &f);
}

static void log_rejected(vlp_app_t *app, vlp_status_t st, vlp_field_t field)
{
    char buf[LINE_MAX];
    fmt_t f;
    const light_plan_t *p = &app->light.cur;

    fmt_init(&f, buf, sizeof(buf));
    stamp(app, &f);
    fmt_str(&f, "LGHT_PARSER: Rejected: ");
    fmt_str(&f, vlp_status_name(st));
    if (field != VLP_FIELD_NONE) {
        fmt_str(&f, " (");
        fmt_str(&f, vlp_field_name(field));
        fmt_char(&f, ')');
    }
    fmt_str(&f, "; keeping ");
    fmt_str(&f, mod_label(p->req.modulation));
    if (p->req.modulation != VLP_MOD_OFF) {
        fmt_char(&f, ' ');
        fmt_u32(&f, p->req.frequency_hz);
        fmt_str(&f, " Hz ");
        fmt_u32(&f, p->req.level_pct);
        fmt_str(&f, " %");
    }
    out_line(app, &f);
}

/* ---- light and report -------------------------------------------------- */

vlp_status_t vlp_app_handle_light(vlp_app_t *app, const uint8_t *data, size_t len, vlp_report_t *report)
{
    vlp_light_t req;
    vlp_field_t field = VLP_FIELD_NONE;
    vlp_status_t st;
    vlp_report_t rep;
    uint8_t payload[VLP_REPORT_LEN];
    size_t plen = 0;
    char src[40];
    fmt_t f;

    app->stats.downlinks++;
    fmt_init(&f, src, sizeof(src));
    fmt_str(&f, "fPort 10, ");
    fmt_u32(&f, (uint32_t)len);
    fmt_str(&f, " bytes");

    st = vlp_light_parse(data, len, &req, &field);
    if (st == VLP_OK) {
        log_request(app, src, &req);
        st = light_apply(&app->light, app->board, &req, &field);
    }
    if (st == VLP_OK) {
        log_applied(app);
    } else {
        app->stats.rejected++;
        log_rejected(app, st, field);
    }
    /* ERR_ARGUMENT cannot come from the wire (data == NULL, len > 0): report it as a length error. */
    light_report(&app->light, st == VLP_ERR_ARGUMENT ? VLP_ERR_BAD_LENGTH : st, &rep);
    if (report != NULL) {
        *report = rep;
    }
    if (vlp_report_build(&rep, payload, sizeof(payload), &plen) == VLP_OK &&
        link_send(&app->link, VLP_FPORT_REPORT, payload, plen) == LINK_OK) {
        char buf[LINE_MAX];

        app->stats.reports_sent++;
        fmt_init(&f, buf, sizeof(buf));
        stamp(app, &f);
        fmt_str(&f, "REPORT: fPort 2 ");
        fmt_hex(&f, payload, plen);
        out_line(app, &f);
    } else {
        app->stats.reports_failed++;
        say(app, "REPORT: ", "not sent (link refused the uplink)");
    }
    return st;
}

void vlp_app_on_downlink(void *ctx, uint8_t fport, const uint8_t *data, size_t len)
{
    vlp_app_t *app = ctx;

    if (fport == VLP_FPORT_LIGHT) {
        (void)vlp_app_handle_light(app, data, len, NULL);
        return;
    }
    app->stats.other_port++;
    {
        char buf[LINE_MAX];
        fmt_t f;

        fmt_init(&f, buf, sizeof(buf));
        stamp(app, &f);
        fmt_str(&f, "LINK: ignored downlink on fPort ");
        fmt_u32(&f, fport);
        fmt_str(&f, " (");
        fmt_u32(&f, (uint32_t)len);
        fmt_str(&f, " bytes)");
        out_line(app, &f);
    }
}

/* ---- alive ------------------------------------------------------------ */

void vlp_app_alive(vlp_app_t *app, vlp_alive_t *out)
{
    board_adc_sample_t s;
    uint64_t up_s = app->uptime_ms / 1000u;

    out->battery_mv = 0;
    out->temperature_cc = 0;
    if (board_adc_read(app->board, &s)) {
        out->battery_mv = alive_vdda_mv(&s);
        out->temperature_cc = alive_temperature_cc(&s, out->battery_mv);
    }
    out->modulation = app->light.cur.req.modulation;
    out->uptime_s = up_s > UINT32_MAX ? UINT32_MAX : (uint32_t)up_s;
}

bool vlp_app_send_alive(vlp_app_t *app)
{
    vlp_alive_t a;
    uint8_t payload[VLP_ALIVE_LEN];
    size_t plen = 0;
    char buf[LINE_MAX];
    fmt_t f;
    bool ok;

    vlp_app_alive(app, &a);
    ok = vlp_alive_build(&a, payload, sizeof(payload), &plen) == VLP_OK &&
         link_send(&app->link, VLP_FPORT_ALIVE, payload, plen) == LINK_OK;
    fmt_init(&f, buf, sizeof(buf));
    stamp(app, &f);
    fmt_str(&f, ok ? "ALIVE: fPort 1 " : "ALIVE: not sent ");
    fmt_hex(&f, payload, plen);
    fmt_str(&f, " (");
    fmt_u32(&f, a.battery_mv);
    fmt_str(&f, " mV, ");
    fmt_fixed(&f, a.temperature_cc, 2);
    fmt_str(&f, " C)");
    out_line(app, &f);
    if (ok) {
        app->stats.alive_sent++;
    } else {
        app->stats.alive_failed++;
    }
    return ok;
}

/* ---- console ---------------------------------------------------------- */

static void print_help(vlp_app_t *app)
{
    static const char *const lines[] = {
        "commands:",
        "  pwm <Hz 1-100000> <duty % 0-100>",
        "  sin <Hz 1-10000> <amplitude % 0-100> <phase deg 0-359>",
        "  off",
        "  status",
    };
    size_t i;

    char buf[LINE_MAX];
    fmt_t f;

    fmt_init(&f, buf, sizeof(buf));
    for (i = 0; i < sizeof(lines) / sizeof(lines[0]); i++) {
        fmt_str(&f, lines[i]);
        out_line(app, &f);
    }
}

void vlp_app_print_status(vlp_app_t *app)
{
    const light_plan_t *p = &app->light.cur;
    char buf[LINE_MAX];
    fmt_t f;
    vlp_alive_t a;

    vlp_app_alive(app, &a);
    fmt_init(&f, buf, sizeof(buf));
    stamp(app, &f);
    fmt_str(&f, "STATUS: light ");
    fmt_str(&f, mod_label(p->req.modulation));
    if (p->req.modulation != VLP_MOD_OFF) {
        fmt_char(&f, ' ');
        fmt_u32(&f, p->req.frequency_hz);
        fmt_str(&f, " Hz (achieved ");
        fmt_hz_mhz(&f, p->achieved_mhz);
        fmt_str(&f, ") ");
        fmt_u32(&f, p->req.level_pct);
        fmt_str(&f, " %");
        if (p->req.modulation == VLP_MOD_SIN) {
            fmt_char(&f, ' ');
            fmt_u32(&f, p->req.phase_deg);
            fmt_str(&f, " deg");
        }
    }
    out_line(app, &f);
    stamp(app, &f);
    fmt_str(&f, "STATUS: link ");
    fmt_str(&f, app->joined ? "joined" : "not joined");
    fmt_str(&f, ", uptime ");
    fmt_u32(&f, a.uptime_s);
    fmt_str(&f, " s, battery ");
    fmt_u32(&f, a.battery_mv);
    fmt_str(&f, " mV, temperature ");
    fmt_fixed(&f, a.temperature_cc, 2);
    fmt_str(&f, " C");
    out_line(app, &f);
    stamp(app, &f);
    fmt_str(&f, "STATUS: downlinks ");
    fmt_u32(&f, app->stats.downlinks);
    fmt_str(&f, " (rejected ");
    fmt_u32(&f, app->stats.rejected);
    fmt_str(&f, "), reports ");
    fmt_u32(&f, app->stats.reports_sent);
    fmt_str(&f, ", alive ");
    fmt_u32(&f, app->stats.alive_sent);
    fmt_str(&f, " every ");
    fmt_u32(&f, app->cfg.alive_period_s);
    fmt_str(&f, " s");
    out_line(app, &f);
}

console_status_t vlp_app_console_line(vlp_app_t *app, const char *line, size_t len)
{
    console_cmd_t cmd;
    console_status_t st = console_parse(line, len, &cmd);
    char buf[LINE_MAX];
    fmt_t f;

    if (st == CONSOLE_EMPTY) {
        return st;
    }
    app->stats.console_lines++;
    if (st != CONSOLE_OK) {
        fmt_init(&f, buf, sizeof(buf));
        stamp(app, &f);
        fmt_str(&f, "CONSOLE: error: ");
        fmt_str(&f, console_status_text(st));
        if (cmd.field != VLP_FIELD_NONE && (st == CONSOLE_ERR_RANGE || st == CONSOLE_ERR_NUMBER)) {
            fmt_str(&f, " (");
            fmt_str(&f, vlp_field_name(cmd.field));
            fmt_char(&f, ')');
        }
        out_line(app, &f);
        return st;
    }
    switch (cmd.kind) {
    case CONSOLE_CMD_STATUS:
        vlp_app_print_status(app);
        break;
    case CONSOLE_CMD_HELP:
        print_help(app);
        break;
    case CONSOLE_CMD_LIGHT: {
        vlp_field_t field = VLP_FIELD_NONE;
        vlp_status_t vst;

        log_request(app, "console", &cmd.light);
        vst = light_apply(&app->light, app->board, &cmd.light, &field);
        if (vst == VLP_OK) {
            log_applied(app);
        } else {
            log_rejected(app, vst, field);
            st = CONSOLE_ERR_RANGE;
        }
        break;
    }
    }
    return st;
}

static void console_byte(vlp_app_t *app, char c)
{
    const char *line = NULL;
    size_t len = 0;
    console_line_status_t ls = console_line_feed(&app->line, c, &line, &len);

    if (app->cfg.console_echo) {
        if (c == '\r' || c == '\n') {
            board_uart_write(app->board, "\r\n", ls == CONSOLE_LINE_PENDING ? 0u : 2u);
        } else if (c == '\b' || c == 0x7F) {
            board_uart_write(app->board, "\b \b", 3);
        } else if (c >= ' ' && c < 0x7F) {
            board_uart_write(app->board, &c, 1);
        }
    }
    if (ls == CONSOLE_LINE_READY) {
        (void)vlp_app_console_line(app, line, len);
    } else if (ls == CONSOLE_LINE_OVERFLOW) {
        app->stats.console_lines++;
        say(app, "CONSOLE: error: ", console_status_text(CONSOLE_ERR_TOO_LONG));
    }
}

/* ---- lifecycle -------------------------------------------------------- */

void vlp_app_config_default(vlp_app_config_t *cfg)
{
    cfg->alive_period_s = VLP_APP_ALIVE_PERIOD_S;
    cfg->console_echo = true;
}

static void advance_time(vlp_app_t *app)
{
    uint32_t now = board_tick_ms(app->board);

    /* Unsigned difference survives the 49.7-day wrap of the tick. */
    app->uptime_ms += (uint32_t)(now - app->last_tick_ms);
    app->last_tick_ms = now;
}

void vlp_app_init(vlp_app_t *app, board_t *board, link_t link, const vlp_app_config_t *cfg)
{
    vlp_light_t def = light_default();
    vlp_field_t field = VLP_FIELD_NONE;

    app->board = board;
    app->link = link;
    if (cfg != NULL) {
        app->cfg = *cfg;
    } else {
        vlp_app_config_default(&app->cfg);
    }
    console_line_init(&app->line);
    alive_sched_init(&app->alive, app->cfg.alive_period_s);
    app->last_tick_ms = board_tick_ms(board);
    app->uptime_ms = 0;
    app->joined = false;
    app->stats = (vlp_app_stats_t){0};

    light_init(&app->light, board);
    say(app, "VLP: ", "node firmware, wire protocol v1 (type 'help')");
    log_request(app, "default", &def);
    if (light_apply(&app->light, board, &def, &field) == VLP_OK) {
        log_applied(app);
    }
}

void vlp_app_poll(vlp_app_t *app)
{
    int c;
    bool joined;

    advance_time(app);
    /* Bounded so that a flood of bytes cannot starve the link. */
    for (unsigned i = 0; i < 64u && (c = board_uart_read(app->board)) >= 0; i++) {
        console_byte(app, (char)c);
    }
    link_process(&app->link);
    joined = link_joined(&app->link);
    if (joined != app->joined) {
        app->joined = joined;
        if (joined) {
            say(app, "LINK: ", "joined");
            alive_sched_start(&app->alive, app->uptime_ms);
        } else {
            say(app, "LINK: ", "link lost");
            alive_sched_stop(&app->alive);
        }
    }
    if (alive_sched_due(&app->alive, app->uptime_ms)) {
        (void)vlp_app_send_alive(app);
    }
}
