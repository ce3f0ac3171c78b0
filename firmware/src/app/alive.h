/* Alive uplink (fPort 1): sensor conversion and the period schedule. */
#ifndef ALIVE_H
#define ALIVE_H

#include <stdbool.h>
#include <stdint.h>

#include "board.h"

/* VDDA = cal_vdda * VREFINT_CAL / VREFINT_raw, in mV; 0 if the reading is 0. */
uint16_t alive_vdda_mv(const board_adc_sample_t *s);

/* Linear between the two factory points, the sensor reading first rescaled
 * from the actual VDDA to the calibration VDDA; 0.01 degC, saturated to i16.
 * Returns 0 when the calibration is unusable (equal points, no VDDA). */
int16_t alive_temperature_cc(const board_adc_sample_t *s, uint16_t vdda_mv);

/* Period schedule on a 64-bit uptime in ms (no wrap in practice). */
typedef struct {
    uint64_t period_ms; /* 0: never */
    uint64_t next_ms;
    bool armed;
} alive_sched_t;

void alive_sched_init(alive_sched_t *s, uint32_t period_s);
/* (Re)starts the schedule: the first alive is due at `now_ms`. */
void alive_sched_start(alive_sched_t *s, uint64_t now_ms);
void alive_sched_stop(alive_sched_t *s);
/* True once per period; skips missed periods instead of bursting. */
bool alive_sched_due(alive_sched_t *s, uint64_t now_ms);

#endif
