/*
 * Neutral seam between the two "board.h" headers: LoRaMac-node's
 * (src/boards/board.h) and ours (src/board/board.h) cannot be in one
 * translation unit. lmn_shim.c is compiled with LoRaMac-node's include
 * path and exports these plain functions; board_lmn.c is compiled with
 * ours and implements our board.h on top of them.
 */
#ifndef LMN_SHIM_H
#define LMN_SHIM_H

#include <stddef.h>
#include <stdint.h>

void vlp_lmn_mcu_init(uint32_t baud); /* BoardInitMcu/Periph, console baud, no STOP mode */
uint32_t vlp_lmn_tick_ms(void);
void vlp_lmn_uart_write(const char *data, size_t len);
int vlp_lmn_uart_getc(void);
void vlp_lmn_idle(void);

#endif
