/*
 * Signal generator arithmetic: timer register choice and the sine table.
 *
 * Portable and pure (no board access): signal_gen computes register values,
 * the light module hands them to the board. Frequencies follow
 *   PWM  (TIM21):            f = clk / ((PSC+1)(ARR+1))
 *   sine (TIM6 -> DAC, DMA): f = clk C / ((PSC+1)(ARR+1) N)
 * with PSC, ARR 16-bit, N the DMA table length and C the periods it holds.
 */
#ifndef SIGNAL_GEN_H
#define SIGNAL_GEN_H

#include <stddef.h>
#include <stdint.h>

#define SG_CLOCK_HZ 32000000u

/* DAC update-rate limit: 1 MS/s, the "update rate" row of the DAC
 * characteristics in the STM32L072xx datasheet (DS10182), the largest rate
 * at which DAC_OUT still follows each new code (buffer on, 5 kOhm/50 pF). */
#define SG_DAC_MAX_RATE_HZ 1000000u

/* Sine table: at most 1024 half-words (2 KiB of the 20 KiB RAM) holding C
 * whole periods (1 <= C <= SG_SINE_CYCLES_MAX), at least 32 points per
 * period. The solver samples as fast as the DAC limit and the table allow,
 * and slows the sample clock step by step only until the frequency error is
 * within SG_SINE_GOOD_PPM (else it keeps the most accurate candidate seen):
 * as many points per period as the accuracy target leaves. */
#define SG_SINE_TABLE_MAX 1024u
#define SG_SINE_POINTS_MIN 32u
#define SG_SINE_CYCLES_MAX 16u
#ifndef SG_SINE_GOOD_PPM
#define SG_SINE_GOOD_PPM 20u
#endif

#define SG_DAC_FULL_SCALE 4095u

typedef enum {
    SG_OK = 0,
    SG_ERR_RANGE,   /* frequency not reachable with 16-bit registers and the limits */
    SG_ERR_ARGUMENT /* NULL pointer, zero clock, table too small */
} sg_status_t;

typedef struct {
    uint16_t psc;
    uint16_t arr;
    uint16_t ccr;          /* compare value for the requested duty */
    uint32_t achieved_mhz; /* clk / ((PSC+1)(ARR+1)), rounded to the nearest mHz */
    uint32_t duty_permyriad; /* CCR / (ARR+1) in 0.01 % */
} sg_pwm_t;

typedef struct {
    uint16_t psc;
    uint16_t arr;
    uint16_t table_len;
    uint16_t cycles;       /* whole sine periods in the table */
    uint32_t achieved_mhz; /* clk C / ((PSC+1)(ARR+1) N), rounded to the nearest mHz */
    uint32_t sample_rate_hz; /* DAC updates per second, floor */
} sg_sine_t;

sg_status_t sg_pwm_solve(uint32_t clock_hz, uint32_t freq_hz, uint8_t duty_pct, sg_pwm_t *out);
sg_status_t sg_sine_solve(uint32_t clock_hz, uint32_t freq_hz, uint32_t max_rate_hz, sg_sine_t *out);

/* Fills table[0..len) with `cycles` periods of an offset sine scaled by
 * amplitude_pct/100 (100 % spans the DAC's 0..4095, as in the thesis) and
 * starting at phase_deg. */
sg_status_t sg_sine_fill(uint16_t *table, size_t cap, uint16_t len, uint16_t cycles, uint8_t amplitude_pct,
                         uint16_t phase_deg);

/* sin(2 pi * phase / 2^32) in Q30, |error| < 4e-6; integer-only so that the
 * host and the Cortex-M0+ (no FPU) produce the same table bit for bit. */
int32_t sg_sin_q30(uint32_t phase);

/* clk / divider in mHz, rounded; 0 for a zero divider. */
uint32_t sg_achieved_mhz(uint32_t clock_hz, uint64_t divider);

#endif
