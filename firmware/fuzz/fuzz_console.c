/*
 * libFuzzer target for the console: the line parser on the raw input, and
 * the byte-by-byte path through the UART, line editor and app. A line the
 * parser accepts as a light must pass the shared range check, and a
 * rejected light must leave the output untouched.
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
    console_cmd_t cmd;
    console_status_t st;
    char *line = malloc(size ? size : 1u);
    char sink[512];
    size_t i;

    memcpy(line, data, size);
    st = console_parse(size ? line : NULL, size, &cmd);
    if (st == CONSOLE_OK && cmd.kind == CONSOLE_CMD_LIGHT) {
        check(vlp_light_check(&cmd.light, NULL) == VLP_OK);
    }
    if (st == CONSOLE_ERR_RANGE) {
        check(vlp_light_check(&cmd.light, NULL) != VLP_OK);
    }

    if (app == NULL) {
        app = calloc(1, sizeof(*app));
        board = calloc(1, sizeof(*board));
        lh = calloc(1, sizeof(*lh));
        board_host_init(board);
        link_host_init(lh, vlp_app_on_downlink, app, true);
        vlp_app_init(app, board, link_host_as_link(lh), NULL);
    }
    /* Whole line through the app ... */
    {
        light_plan_t before = app->light.cur;
        console_status_t ast = vlp_app_console_line(app, size ? line : NULL, size);
        if (ast != CONSOLE_OK) {
            check(memcmp(&before, &app->light.cur, sizeof(before)) == 0);
        }
    }
    /* ... and as typed, through the UART queue and the line editor. */
    for (i = 0; i < size;) {
        i += board_host_uart_input(board, &line[i], size - i);
        vlp_app_poll(app);
        while (board_host_uart_take(board, sink, sizeof(sink)) != 0) {
        }
    }
    while (link_host_pop(lh, NULL)) {
    }
    check(board->pb12 == BOARD_PIN_ANALOG);
    free(line);
    return 0;
}
