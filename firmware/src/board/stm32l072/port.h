/* Internals shared by the STM32L072 port's files (not part of board.h). */
#ifndef STM32L072_PORT_H
#define STM32L072_PORT_H

#include <stdint.h>

#include "board.h"

#define UART_RX_RING 128u /* power of two */

struct board {
    uint32_t clock_hz; /* 32 MHz from HSI16 x6 /3, or the 2.1 MHz MSI if the PLL failed */
    volatile uint32_t tick_ms;
    /* USART2 RX ring: written by the interrupt, read by the main loop. */
    volatile uint8_t rx[UART_RX_RING];
    volatile uint32_t rx_head; /* ISR writes */
    volatile uint32_t rx_tail; /* main loop reads */
    volatile uint32_t rx_overruns;
    bool adc_ready;
};

/* The one board of this image (the vector table's handlers need it). */
extern board_t stm32l072_board;

/* system.c */
uint32_t stm32l072_clock_init(void);
void stm32l072_tick_init(board_t *b);

/* uart.c */
void stm32l072_uart_init(board_t *b, uint32_t baud);

/* light.c / adc.c */
void stm32l072_light_init(board_t *b);
void stm32l072_adc_init(board_t *b);

#endif
