/*
 * Light configuration: turns a validated vlp_light_t into register values
 * (signal_gen) and drives the board. Owns the DAC table, which the DMA reads
 * for as long as the sine runs, so a light_state_t must outlive the output.
 */
#ifndef LIGHT_H
#define LIGHT_H

#include "board.h"
#include "signal_gen.h"
#include "vlp_protocol.h"

typedef struct {
    vlp_light_t req;       /* the light, as requested */
    sg_pwm_t pwm;          /* valid when req.modulation == VLP_MOD_PWM */
    sg_sine_t sine;        /* valid when req.modulation == VLP_MOD_SIN */
    uint32_t achieved_mhz; /* 0 when off */
} light_plan_t;

typedef struct {
    light_plan_t cur; /* what the hardware is doing now */
    uint16_t table[SG_SINE_TABLE_MAX];
} light_state_t;

/* Thesis default (Listing 4.4): sine 100 Hz, 75 %, phase 0. */
#define LIGHT_DEFAULT_MODULATION VLP_MOD_SIN
#define LIGHT_DEFAULT_FREQUENCY_HZ 100u
#define LIGHT_DEFAULT_LEVEL_PCT 75u

/* Leaves everything off (state and hardware). */
void light_init(light_state_t *ls, board_t *b);

/* Computes the registers for `req` without touching the hardware. On error
 * `plan` is unchanged. */
vlp_status_t light_plan(const vlp_light_t *req, uint32_t clock_hz, light_plan_t *plan, vlp_field_t *field);

/* Validates, plans and applies `req`; on any error the running light and the
 * hardware are left exactly as they were. */
vlp_status_t light_apply(light_state_t *ls, board_t *b, const vlp_light_t *req, vlp_field_t *field);

/* The fPort 2 report for the running light with the given result. */
void light_report(const light_state_t *ls, vlp_status_t result, vlp_report_t *out);

vlp_light_t light_default(void);

#endif
