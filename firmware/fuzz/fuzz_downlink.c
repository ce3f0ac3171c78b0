/*
 * libFuzzer target for every wire parser: the fPort 10 light parser, the
 * fPort 2 report and fPort 1 alive parsers, and the whole downlink path of
 * the app on the host port (parse, plan, DAC table fill, report, trace).
 * Properties checked beyond "no crash, no UB": a rejected payload leaves
 * the light untouched, an accepted one re-encodes to the same bytes, and
 * every report the node sends parses back.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "board_host.h"
#include "link_host.h"
#include "vlp_app.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check(int cond)
{
    if (!cond) {
        abort();
    }
}

static vlp_app_t *app;
static board_t *board;
static link_host_t *lh;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    vlp_light_t l = {0xAA, 0xAA, 0xAAAA, 0xAAAAAAAAu};
    vlp_report_t r;
    vlp_alive_t a;
    vlp_status_t st;
    uint8_t out[16];
    size_t olen = 0;
    link_host_frame_t f;
    light_plan_t before;
    char sink[512];

    /* An exact-size copy: ASan flags any read past `size`. */
    uint8_t *buf = malloc(size ? size : 1u);
    memcpy(buf, data, size);

    st = vlp_light_parse(size ? buf : NULL, size, &l, NULL);
    if (st == VLP_OK) {
        check(vlp_light_build(&l, out, sizeof(out), &olen) == VLP_OK);
        check(olen == size && memcmp(out, buf, size) == 0);
    } else {
        check(l.modulation == 0xAA && l.frequency_hz == 0xAAAAAAAAu);
        check(st >= VLP_ERR_BAD_LENGTH && st <= VLP_ERR_OUT_OF_RANGE);
    }
    if (vlp_report_parse(size ? buf : NULL, size, &r, NULL) == VLP_OK) {
        check(vlp_report_build(&r, out, sizeof(out), &olen) == VLP_OK && memcmp(out, buf, olen) == 0);
    }
    if (vlp_alive_parse(size ? buf : NULL, size, &a, NULL) == VLP_OK) {
        check(vlp_alive_build(&a, out, sizeof(out), &olen) == VLP_OK && memcmp(out, buf, olen) == 0);
    }

    /* One long-lived node, as in the field: state carries over inputs. */
    if (app == NULL) {
        app = calloc(1, sizeof(*app));
        board = calloc(1, sizeof(*board));
        lh = calloc(1, sizeof(*lh));
        board_host_init(board);
        link_host_init(lh, vlp_app_on_downlink, app, true);
        vlp_app_init(app, board, link_host_as_link(lh), NULL);
    }
    before = app->light.cur;
    link_host_deliver(lh, VLP_FPORT_LIGHT, size ? buf : NULL, size);
    check(link_host_pop(lh, &f) && f.fport == VLP_FPORT_REPORT);
    check(vlp_report_parse(f.data, f.len, &r, NULL) == VLP_OK);
    check(r.result == (uint8_t)st);
    if (st != VLP_OK) {
        check(memcmp(&before, &app->light.cur, sizeof(before)) == 0);
    } else if (l.modulation == VLP_MOD_SIN) {
        check(board->dac.running && board->dac.len <= SG_SINE_TABLE_MAX);
        check(board_host_dac_sample_rate_hz(board) <= SG_DAC_MAX_RATE_HZ);
    }
    check(board->pb12 == BOARD_PIN_ANALOG);
    while (board_host_uart_take(board, sink, sizeof(sink)) != 0) {
    }
    free(buf);
    return 0;
}
