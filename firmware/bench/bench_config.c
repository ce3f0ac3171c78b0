/*
 * Host time per configuration, as JSON: one fPort 10 downlink through the
 * whole app on the host port (parse, register search, DAC table fill,
 * trace lines, fPort 2 report), per kind of light; and the register
 * searches alone, averaged and worst over the swept ranges.
 * Figures are host wall-clock times (CLOCK_MONOTONIC), not target cycles.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "board_host.h"
#include "link_host.h"
#include "vlp_app.h"

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

typedef struct {
    const char *name;
    uint8_t payload[8];
    size_t len;
} config_t;

static const config_t configs[] = {
    {"pwm_100hz_50", {0x01, 0x00, 0x00, 0x00, 0x64, 0x32}, 6},
    {"pwm_19882hz_80", {0x01, 0x00, 0x00, 0x4d, 0xaa, 0x50}, 6},
    {"sine_100hz_75", {0x02, 0x00, 0x00, 0x00, 0x64, 0x4b, 0x00, 0x00}, 8},
    {"sine_1234hz_42_180", {0x02, 0x00, 0x00, 0x04, 0xd2, 0x2a, 0x00, 0xb4}, 8},
    {"sine_9759hz_100", {0x02, 0x00, 0x00, 0x26, 0x1f, 0x64, 0x00, 0x00}, 8},
    {"off", {0x00}, 1},
    {"invalid_fall_through", {0x02, 0x00, 0x00, 0x00, 0x64, 0x32}, 6},
};

int main(void)
{
    static vlp_app_t app;
    static board_t board;
    static link_host_t lh;
    vlp_app_config_t cfg;
    size_t i;
    int rounds = 2000;
    double t0, per, sum_all = 0;
    sg_sine_t s;
    sg_pwm_t p;
    uint32_t f;
    double worst_sine = 0, worst_pwm = 0, sum_sine = 0, sum_pwm = 0;
    uint32_t worst_sine_at = 0, worst_pwm_at = 0;

    board_host_init(&board);
    link_host_init(&lh, vlp_app_on_downlink, &app, true);
    vlp_app_config_default(&cfg);
    cfg.alive_period_s = 0;
    vlp_app_init(&app, &board, link_host_as_link(&lh), &cfg);

    printf("{\n  \"clock_source\": \"CLOCK_MONOTONIC, host\",\n  \"rounds\": %d,\n  \"per_configuration_us\": {", rounds);
    for (i = 0; i < sizeof(configs) / sizeof(configs[0]); i++) {
        int r;
        t0 = now_ns();
        for (r = 0; r < rounds; r++) {
            /* Every delivery reprograms the outputs, even with the same light. */
            link_host_deliver(&lh, VLP_FPORT_LIGHT, configs[i].payload, configs[i].len);
            link_host_pop(&lh, NULL);
            board.uart_out_len = 0;
        }
        per = (now_ns() - t0) / rounds / 1000.0;
        sum_all += per;
        printf("%s\n    \"%s\": %.2f", i ? "," : "", configs[i].name, per);
    }
    printf("\n  },\n  \"mean_configuration_us\": %.2f,\n", sum_all / (double)(sizeof(configs) / sizeof(configs[0])));

    /* Best of three per frequency, so that the worst case is the search's
     * and not a preemption's. */
    for (f = 1; f <= 10000u; f++) {
        int k;
        per = 1e30;
        for (k = 0; k < 3; k++) {
            double d;
            t0 = now_ns();
            sg_sine_solve(SG_CLOCK_HZ, f, SG_DAC_MAX_RATE_HZ, &s);
            d = now_ns() - t0;
            per = d < per ? d : per;
        }
        sum_sine += per;
        if (per > worst_sine) {
            worst_sine = per;
            worst_sine_at = f;
        }
    }
    for (f = 1; f <= 100000u; f++) {
        int k;
        per = 1e30;
        for (k = 0; k < 3; k++) {
            double d;
            t0 = now_ns();
            sg_pwm_solve(SG_CLOCK_HZ, f, 50, &p);
            d = now_ns() - t0;
            per = d < per ? d : per;
        }
        sum_pwm += per;
        if (per > worst_pwm) {
            worst_pwm = per;
            worst_pwm_at = f;
        }
    }
    printf("  \"sine_solve_us\": {\"mean\": %.3f, \"worst\": %.3f, \"worst_at_hz\": %u, \"range_hz\": [1, 10000]},\n",
           sum_sine / 10000.0 / 1000.0, worst_sine / 1000.0, worst_sine_at);
    printf("  \"pwm_solve_us\": {\"mean\": %.3f, \"worst\": %.3f, \"worst_at_hz\": %u, \"range_hz\": [1, 100000]}\n}\n",
           sum_pwm / 100000.0 / 1000.0, worst_pwm / 1000.0, worst_pwm_at);
    return 0;
}
