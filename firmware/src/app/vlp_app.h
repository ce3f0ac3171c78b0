/*
 * The node application: downlink -> light -> report, the bench console,
 * the alive schedule and the trace. Everything lives in one caller-owned
 * vlp_app_t; the app reaches the hardware only through board.h and the
 * network only through link.h.
 */
#ifndef VLP_APP_H
#define VLP_APP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "alive.h"
#include "board.h"
#include "console.h"
#include "light.h"
#include "link.h"
#include "vlp_protocol.h"

#ifndef VLP_APP_ALIVE_PERIOD_S
#define VLP_APP_ALIVE_PERIOD_S 300u
#endif

typedef struct {
    uint32_t alive_period_s; /* 0 disables the alive uplink */
    bool console_echo;       /* echo typed characters (a terminal wants it, the host API does not) */
} vlp_app_config_t;

typedef struct {
    uint32_t downlinks;      /* fPort 10 frames received */
    uint32_t rejected;       /* of which invalid (answered with result 1-3) */
    uint32_t other_port;     /* downlinks on other ports, ignored */
    uint32_t reports_sent;
    uint32_t reports_failed; /* link refused the fPort 2 uplink */
    uint32_t alive_sent;
    uint32_t alive_failed;
    uint32_t console_lines;
} vlp_app_stats_t;

typedef struct {
    board_t *board;
    link_t link;
    vlp_app_config_t cfg;
    light_state_t light;
    console_line_t line;
    alive_sched_t alive;
    uint32_t last_tick_ms;
    uint64_t uptime_ms;
    bool joined;
    vlp_app_stats_t stats;
} vlp_app_t;

void vlp_app_config_default(vlp_app_config_t *cfg);

/* Sets up the outputs, applies the default light and prints the banner.
 * `link` must have been created with vlp_app_on_downlink and this `app`. */
void vlp_app_init(vlp_app_t *app, board_t *board, link_t link, const vlp_app_config_t *cfg);

/* link_rx_fn: `ctx` is the vlp_app_t. fPort 10 frames are applied and
 * answered with an fPort 2 report; other ports are logged and ignored. */
void vlp_app_on_downlink(void *ctx, uint8_t fport, const uint8_t *data, size_t len);

/* Parses and applies one fPort 10 payload, logs it and sends the report.
 * The report (also when the link refuses it) goes to *report if non-NULL. */
vlp_status_t vlp_app_handle_light(vlp_app_t *app, const uint8_t *data, size_t len, vlp_report_t *report);

/* Executes one console line (without end-of-line). */
console_status_t vlp_app_console_line(vlp_app_t *app, const char *line, size_t len);

/* Main-loop step: advance time, read console bytes, run the link, send the
 * alive when due. Never blocks. */
void vlp_app_poll(vlp_app_t *app);

/* Builds and sends one alive uplink now; false if the link refused it. */
bool vlp_app_send_alive(vlp_app_t *app);

/* The alive payload the node would send now. */
void vlp_app_alive(vlp_app_t *app, vlp_alive_t *out);

/* Prints the running light, link state, sensors and counters. */
void vlp_app_print_status(vlp_app_t *app);

#endif
