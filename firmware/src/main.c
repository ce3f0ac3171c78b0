/* Target image: bring the board up, start the link, run the app loop. */
#include "board.h"
#include "link.h"
#include "vlp_app.h"

/* Static, not on the 2 KiB stack: the app holds the 2 KiB DMA table. */
static vlp_app_t app;

int main(void)
{
    board_t *board = board_init();
    link_t link = link_image_init(vlp_app_on_downlink, &app);
    vlp_app_config_t cfg;

    vlp_app_config_default(&cfg);
    vlp_app_init(&app, board, link, &cfg);
    for (;;) {
        vlp_app_poll(&app);
        board_idle(board);
    }
}
