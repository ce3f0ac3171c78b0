/* LoRaMac-node side of the seam (see lmn_shim.h). Compiled only when
 * LORAMAC_NODE_DIR is set, with LoRaMac-node's include directories. */
#include "lmn_shim.h"

#include "board.h" /* LoRaMac-node's */
#include "lpm-board.h"
#include "timer.h"
#include "uart.h"

extern Uart_t Uart2; /* defined by LoRaMac-node's B-L072Z-LRWAN1 board.c */

void vlp_lmn_mcu_init(uint32_t baud)
{
    BoardInitMcu();
    BoardInitPeriph();
    /* The stack's board opens USART2 at 921600; the bench console and the
     * ST-LINK VCP convention here is 115200 8N1. */
    UartConfig(&Uart2, RX_TX, baud, UART_8_BIT, UART_1_STOP_BIT, NO_PARITY, NO_FLOW_CTRL);
    /* STOP mode would halt TIM21/TIM6/DAC, i.e. the light: allow sleep only. */
    LpmSetStopMode(LPM_APPLI_ID, LPM_DISABLE);
}

uint32_t vlp_lmn_tick_ms(void) { return (uint32_t)TimerGetCurrentTime(); }

void vlp_lmn_uart_write(const char *data, size_t len)
{
    while (len > 0) {
        uint16_t n = len > 64u ? 64u : (uint16_t)len;

        /* The TX FIFO refuses a chunk while full: retry until it fits. */
        while (UartPutBuffer(&Uart2, (uint8_t *)(uintptr_t)data, n) != 0) {
        }
        data += n;
        len -= n;
    }
}

int vlp_lmn_uart_getc(void)
{
    uint8_t c;

    return UartGetChar(&Uart2, &c) == 0 ? (int)c : -1;
}

void vlp_lmn_idle(void) { BoardLowPowerHandler(); }
