/*
 * The board contract: everything the portable app asks of the hardware.
 *
 * Implemented by src/board/stm32l072/ (registers of the real part) and by
 * src/board/host/ (a simulation that records what the hardware would do).
 * The app never includes a vendor header; it only calls these functions.
 * board_t is opaque to the app; each port defines it, so the host port can
 * run several independent nodes in one process.
 */
#ifndef BOARD_H
#define BOARD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct board board_t;

/* Output multiplexer on the light-driver shield (PA9). */
typedef enum {
    BOARD_MUX_PWM = 0, /* PB14 (TIM21 CH2) drives the LED */
    BOARD_MUX_DAC = 1  /* PA4 (DAC channel 1) drives the LED */
} board_mux_t;

/* TIM21 in PWM mode 1 on channel 2: period (PSC+1)(ARR+1), high for CCR counts. */
typedef struct {
    uint16_t psc;
    uint16_t arr;
    uint16_t ccr;
} board_pwm_cfg_t;

/* DAC channel 1 fed by a circular DMA over `table`, one sample per TIM6
 * update. The table is owned by the caller and must stay untouched while
 * the DAC runs (call board_dac_stop before rewriting it). */
typedef struct {
    const uint16_t *table; /* 12-bit right-aligned samples */
    uint16_t len;
    uint16_t psc;
    uint16_t arr;
} board_dac_cfg_t;

/* Raw internal ADC readings and the factory calibration needed to convert
 * them (values and conditions come from the port, not from the app). */
typedef struct {
    uint16_t vrefint_raw;
    uint16_t vrefint_cal;    /* VREFINT reading at cal_vdda_mv */
    uint16_t ts_raw;
    uint16_t ts_cal1;        /* temperature sensor reading at ts_cal1_c, cal_vdda_mv */
    uint16_t ts_cal2;        /* ... at ts_cal2_c */
    int16_t ts_cal1_c;
    int16_t ts_cal2_c;
    uint16_t cal_vdda_mv;
} board_adc_sample_t;

/* Brings the part up (clock, tick, UART, outputs idle, ADC) and returns its
 * board. Implemented by ports that run src/main.c; the host port has
 * board_host_init() instead, for any number of simulated boards. */
board_t *board_init(void);

/* Timer kernel clock in Hz (32 MHz on the node). */
uint32_t board_clock_hz(const board_t *b);

/* Start or retune the PWM; stop leaves PB14 driven low. */
void board_pwm_start(board_t *b, const board_pwm_cfg_t *cfg);
void board_pwm_stop(board_t *b);

/* Start the sample timer, DMA and DAC; stop halts them and drives 0. */
void board_dac_start(board_t *b, const board_dac_cfg_t *cfg);
void board_dac_stop(board_t *b);

void board_mux_select(board_t *b, board_mux_t path);

/* Console and trace (USART2, 115200 8N1). write blocks until queued;
 * read returns the next received byte or -1 when none is waiting. */
void board_uart_write(board_t *b, const char *data, size_t len);
int board_uart_read(board_t *b);

/* Milliseconds since boot; wraps after 49.7 days, callers use differences. */
uint32_t board_tick_ms(const board_t *b);

/* One VREFINT and temperature-sensor conversion; false if the ADC failed. */
bool board_adc_read(board_t *b, board_adc_sample_t *out);

/* Nothing to do until the next interrupt (sleep on the part, no-op on host). */
void board_idle(board_t *b);

#endif
