/* Board bring-up for the B-L072Z-LRWAN1 (STM32L072CZ). */
#include "port.h"

board_t stm32l072_board;

board_t *board_init(void)
{
    board_t *b = &stm32l072_board;

    b->clock_hz = stm32l072_clock_init();
    stm32l072_tick_init(b);
    stm32l072_uart_init(b, 115200u);
    stm32l072_light_init(b);
    stm32l072_adc_init(b);
    return b;
}
