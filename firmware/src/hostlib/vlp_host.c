#include "vlp_host.h"

#include <stdlib.h>
#include <string.h>

#include "board_host.h"
#include "link_host.h"
#include "vlp_app.h"

struct vlp_host_node {
    board_t board;
    link_host_t link;
    vlp_app_t app;
};

uint32_t vlp_host_abi_version(void) { return VLP_HOST_ABI_VERSION; }

uint32_t vlp_host_signal_size(void) { return (uint32_t)sizeof(vlp_host_signal_t); }

vlp_host_node_t *vlp_host_node_new(uint32_t alive_period_s, int joined)
{
    vlp_host_node_t *n = calloc(1, sizeof(*n));
    vlp_app_config_t cfg;

    if (n == NULL) {
        return NULL;
    }
    board_host_init(&n->board);
    link_host_init(&n->link, vlp_app_on_downlink, &n->app, joined != 0);
    vlp_app_config_default(&cfg);
    cfg.alive_period_s = alive_period_s;
    cfg.console_echo = false;
    vlp_app_init(&n->app, &n->board, link_host_as_link(&n->link), &cfg);
    /* One loop pass: notices the link state like the first pass on the part. */
    vlp_app_poll(&n->app);
    return n;
}

void vlp_host_node_free(vlp_host_node_t *node) { free(node); }

int vlp_host_downlink(vlp_host_node_t *node, uint8_t fport, const uint8_t *data, size_t len, uint8_t *report,
                      size_t report_cap, size_t *report_len)
{
    link_host_frame_t fr;
    uint32_t sent_before;
    vlp_report_t rep;

    if (node == NULL || report_len == NULL || (data == NULL && len != 0) || (report == NULL && report_cap != 0)) {
        return VLP_HOST_EARG;
    }
    *report_len = 0;
    if (fport != VLP_FPORT_LIGHT) {
        link_host_deliver(&node->link, fport, data, len);
        return 0;
    }
    sent_before = node->link.sent;
    /* Same path as a real downlink: link callback -> app -> report uplink. */
    link_host_deliver(&node->link, fport, data, len);
    if (node->link.sent == sent_before) {
        return VLP_HOST_ENOREPORT;
    }
    /* The report is the newest frame; take it out of the queue. */
    {
        size_t last = (node->link.head + node->link.count - 1u) % LINK_HOST_QUEUE;

        fr = node->link.queue[last];
        node->link.count--;
    }
    if (fr.len > report_cap) {
        return VLP_HOST_ESPACE;
    }
    memcpy(report, fr.data, fr.len);
    *report_len = fr.len;
    if (vlp_report_parse(fr.data, fr.len, &rep, NULL) != VLP_OK) {
        return VLP_HOST_ENOREPORT;
    }
    return rep.result;
}

int vlp_host_console(vlp_host_node_t *node, const char *line, size_t len)
{
    if (node == NULL || (line == NULL && len != 0)) {
        return VLP_HOST_EARG;
    }
    return (int)vlp_app_console_line(&node->app, line, len);
}

int vlp_host_signal(const vlp_host_node_t *node, vlp_host_signal_t *out)
{
    const board_t *b;
    const light_plan_t *p;

    if (node == NULL || out == NULL) {
        return VLP_HOST_EARG;
    }
    b = &node->board;
    p = &node->app.light.cur;
    memset(out, 0, sizeof(*out));
    out->struct_size = (uint32_t)sizeof(*out);
    out->mux = (uint8_t)b->mux;
    out->pb12_hiz = b->pb12 == BOARD_PIN_ANALOG;
    out->clock_hz = b->clock_hz;
    /* Described from what the board port was told, not from app state. */
    if (b->pwm.running && b->mux == BOARD_MUX_PWM) {
        uint32_t counts = (uint32_t)b->pwm.arr + 1u;

        out->modulation = VLP_MOD_PWM;
        out->psc = b->pwm.psc;
        out->arr = b->pwm.arr;
        out->ccr = b->pwm.ccr;
        out->achieved_mhz = board_host_pwm_mhz(b);
        out->duty_permyriad = (uint32_t)(((uint64_t)b->pwm.ccr * 10000u + counts / 2u) / counts);
    } else if (b->dac.running && b->mux == BOARD_MUX_DAC) {
        uint64_t div = ((uint64_t)b->dac.psc + 1u) * ((uint64_t)b->dac.arr + 1u) * b->dac.len;

        out->modulation = VLP_MOD_SIN;
        out->psc = b->dac.psc;
        out->arr = b->dac.arr;
        out->table_len = b->dac.len;
        out->table_cycles = p->sine.cycles;
        out->sample_rate_hz = board_host_dac_sample_rate_hz(b);
        out->achieved_mhz =
            div == 0 ? 0 : (uint32_t)(((uint64_t)b->clock_hz * 1000u * p->sine.cycles + div / 2u) / div);
    } else {
        out->modulation = VLP_MOD_OFF;
    }
    if (out->modulation != VLP_MOD_OFF) {
        out->frequency_hz = p->req.frequency_hz;
        out->level_pct = p->req.level_pct;
        out->phase_deg = out->modulation == VLP_MOD_SIN ? p->req.phase_deg : 0;
    }
    return 0;
}

int vlp_host_dac_table(const vlp_host_node_t *node, uint16_t *out, size_t cap)
{
    const board_t *b;

    if (node == NULL || (out == NULL && cap != 0)) {
        return VLP_HOST_EARG;
    }
    b = &node->board;
    if (!b->dac.running || b->dac.table == NULL) {
        return 0;
    }
    if (cap < b->dac.len) {
        return VLP_HOST_ESPACE;
    }
    memcpy(out, b->dac.table, (size_t)b->dac.len * sizeof(uint16_t));
    return b->dac.len;
}

int vlp_host_advance(vlp_host_node_t *node, uint32_t ms)
{
    if (node == NULL) {
        return VLP_HOST_EARG;
    }
    do {
        uint32_t step = ms > 1000u ? 1000u : ms;

        board_host_advance(&node->board, step);
        vlp_app_poll(&node->app);
        ms -= step;
    } while (ms != 0);
    return 0;
}

int vlp_host_set_joined(vlp_host_node_t *node, int joined)
{
    if (node == NULL) {
        return VLP_HOST_EARG;
    }
    link_host_set_joined(&node->link, joined != 0);
    vlp_app_poll(&node->app);
    return 0;
}

int vlp_host_set_sensors(vlp_host_node_t *node, uint16_t vdda_mv, int16_t temp_cc)
{
    if (node == NULL) {
        return VLP_HOST_EARG;
    }
    board_host_set_sensors(&node->board, vdda_mv, temp_cc);
    return 0;
}

int vlp_host_pop_uplink(vlp_host_node_t *node, uint8_t *fport, uint8_t *buf, size_t cap, size_t *len)
{
    link_host_frame_t fr;

    if (node == NULL || fport == NULL || len == NULL || (buf == NULL && cap != 0)) {
        return VLP_HOST_EARG;
    }
    if (node->link.count != 0 && node->link.queue[node->link.head].len > cap) {
        return VLP_HOST_ESPACE;
    }
    if (!link_host_pop(&node->link, &fr)) {
        *len = 0;
        return 0;
    }
    *fport = fr.fport;
    memcpy(buf, fr.data, fr.len);
    *len = fr.len;
    return 1;
}

int vlp_host_read_trace(vlp_host_node_t *node, char *buf, size_t cap)
{
    if (node == NULL || buf == NULL || cap == 0) {
        return VLP_HOST_EARG;
    }
    return (int)board_host_uart_take(&node->board, buf, cap);
}

uint64_t vlp_host_uptime_ms(const vlp_host_node_t *node) { return node == NULL ? 0 : node->app.uptime_ms; }
