/* Our board.h for the LoRaMac-node image: the stack's board owns startup,
 * clocks (HSI16 PLL, 32 MHz), RTC time and USART2; the light driver and
 * ADC stay on this firmware's register-level port (light.c, adc.c). */
#include "lmn_shim.h"
#include "port.h"

board_t stm32l072_board;

board_t *board_init(void)
{
    board_t *b = &stm32l072_board;

    vlp_lmn_mcu_init(115200u);
    b->clock_hz = 32000000u;
    stm32l072_light_init(b);
    stm32l072_adc_init(b);
    return b;
}

uint32_t board_clock_hz(const board_t *b) { return b->clock_hz; }

uint32_t board_tick_ms(const board_t *b)
{
    (void)b;
    return vlp_lmn_tick_ms();
}

void board_uart_write(board_t *b, const char *data, size_t len)
{
    (void)b;
    vlp_lmn_uart_write(data, len);
}

int board_uart_read(board_t *b)
{
    (void)b;
    return vlp_lmn_uart_getc();
}

void board_idle(board_t *b)
{
    (void)b;
    vlp_lmn_idle();
}
