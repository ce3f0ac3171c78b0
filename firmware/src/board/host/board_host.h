/*
 * Host simulation port: implements board.h by recording, register for
 * register, what the STM32L072 port would program, so tests and the virtual
 * testbed can check the outputs without hardware. One board_t per simulated
 * node; no globals.
 */
#ifndef BOARD_HOST_H
#define BOARD_HOST_H

#include "board.h"

#define BOARD_HOST_UART_OUT 8192u
#define BOARD_HOST_UART_IN 256u

typedef enum {
    BOARD_PIN_ANALOG = 0, /* high impedance: input buffer off, no pull */
    BOARD_PIN_INPUT,
    BOARD_PIN_OUTPUT,
    BOARD_PIN_ALTERNATE
} board_pin_mode_t;

struct board {
    uint32_t clock_hz;
    uint32_t tick_ms;

    struct {
        bool running;
        uint16_t psc, arr, ccr;
        uint32_t starts; /* number of start calls, to see reprogramming */
    } pwm;

    struct {
        bool running;
        const uint16_t *table;
        uint16_t len;
        uint16_t psc, arr;
        uint32_t starts;
    } dac;

    board_mux_t mux;
    board_pin_mode_t pb12; /* must stay analog: the shield's pinout clash */
    board_pin_mode_t pb14;
    board_pin_mode_t pa4;

    /* USART2 as two byte queues. */
    char uart_out[BOARD_HOST_UART_OUT];
    size_t uart_out_len;
    uint32_t uart_out_dropped;
    char uart_in[BOARD_HOST_UART_IN];
    size_t uart_in_head, uart_in_len;

    board_adc_sample_t adc;
    bool adc_fail;
};

/* A reset board: 32 MHz, tick 0, outputs idle, PB12 analog, and ADC
 * readings that convert to 3300 mV and 25.00 degC. */
void board_host_init(board_t *b);

void board_host_advance(board_t *b, uint32_t ms);
/* Queues console input; returns the bytes accepted. */
size_t board_host_uart_input(board_t *b, const char *data, size_t len);
/* Moves up to cap-1 bytes of trace output into out (NUL-terminated) and
 * forgets them; returns the count. */
size_t board_host_uart_take(board_t *b, char *out, size_t cap);
/* Sets ADC raw readings that the app's conversion maps back to about
 * vdda_mv and temp_cc (rounding aside). */
void board_host_set_sensors(board_t *b, uint16_t vdda_mv, int16_t temp_cc);

/* What the registers make at the pins, computed from the recorded values
 * (independently of the app's own bookkeeping). */
uint32_t board_host_pwm_mhz(const board_t *b);
uint32_t board_host_dac_sample_rate_hz(const board_t *b);

#endif
