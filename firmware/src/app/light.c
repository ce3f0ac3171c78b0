#include "light.h"

#include <stddef.h>

vlp_light_t light_default(void)
{
    vlp_light_t l = {LIGHT_DEFAULT_MODULATION, LIGHT_DEFAULT_LEVEL_PCT, 0, LIGHT_DEFAULT_FREQUENCY_HZ};
    return l;
}

static void outputs_off(board_t *b)
{
    board_dac_stop(b);
    board_pwm_stop(b);
    /* PWM path with PB14 low: the LED is dark whatever the DAC pin does. */
    board_mux_select(b, BOARD_MUX_PWM);
}

void light_init(light_state_t *ls, board_t *b)
{
    vlp_light_t off = {VLP_MOD_OFF, 0, 0, 0};

    ls->cur = (light_plan_t){0};
    ls->cur.req = off;
    outputs_off(b);
}

vlp_status_t light_plan(const vlp_light_t *req, uint32_t clock_hz, light_plan_t *plan, vlp_field_t *field)
{
    vlp_status_t st = vlp_light_check(req, field);
    sg_pwm_t pwm = {0};
    sg_sine_t sine = {0};

    if (st != VLP_OK) {
        return st;
    }
    if (plan == NULL) {
        return VLP_ERR_ARGUMENT;
    }
    /* Every frequency in range is reachable (the sweep tests prove it), but
     * a solver failure is still reported, never applied. */
    if (req->modulation == VLP_MOD_PWM && sg_pwm_solve(clock_hz, req->frequency_hz, req->level_pct, &pwm) != SG_OK) {
        if (field != NULL) {
            *field = VLP_FIELD_FREQUENCY;
        }
        return VLP_ERR_OUT_OF_RANGE;
    }
    if (req->modulation == VLP_MOD_SIN &&
        sg_sine_solve(clock_hz, req->frequency_hz, SG_DAC_MAX_RATE_HZ, &sine) != SG_OK) {
        if (field != NULL) {
            *field = VLP_FIELD_FREQUENCY;
        }
        return VLP_ERR_OUT_OF_RANGE;
    }
    plan->req = *req;
    plan->pwm = pwm;
    plan->sine = sine;
    plan->achieved_mhz = req->modulation == VLP_MOD_PWM   ? pwm.achieved_mhz
                         : req->modulation == VLP_MOD_SIN ? sine.achieved_mhz
                                                          : 0;
    return VLP_OK;
}

vlp_status_t light_apply(light_state_t *ls, board_t *b, const vlp_light_t *req, vlp_field_t *field)
{
    light_plan_t plan;
    vlp_status_t st;

    /* Plan first, so that nothing changes on error. */
    st = light_plan(req, board_clock_hz(b), &plan, field);
    if (st != VLP_OK) {
        return st;
    }
    ls->cur = plan;

    switch (plan.req.modulation) {
    case VLP_MOD_PWM: {
        board_pwm_cfg_t cfg = {plan.pwm.psc, plan.pwm.arr, plan.pwm.ccr};

        board_dac_stop(b);
        board_pwm_start(b, &cfg);
        board_mux_select(b, BOARD_MUX_PWM);
        break;
    }
    case VLP_MOD_SIN: {
        board_dac_cfg_t cfg = {ls->table, plan.sine.table_len, plan.sine.psc, plan.sine.arr};

        /* The DMA may be reading the table: stop it before rewriting. */
        board_dac_stop(b);
        board_pwm_stop(b);
        (void)sg_sine_fill(ls->table, SG_SINE_TABLE_MAX, plan.sine.table_len, plan.sine.cycles, plan.req.level_pct,
                           plan.req.phase_deg);
        board_dac_start(b, &cfg);
        board_mux_select(b, BOARD_MUX_DAC);
        break;
    }
    default:
        outputs_off(b);
        break;
    }
    return VLP_OK;
}

void light_report(const light_state_t *ls, vlp_status_t result, vlp_report_t *out)
{
    const vlp_light_t *l = &ls->cur.req;

    out->result = (uint8_t)result;
    out->modulation = l->modulation;
    out->achieved_mhz = ls->cur.achieved_mhz;
    out->level_pct = l->modulation == VLP_MOD_OFF ? 0 : l->level_pct;
    out->phase_deg = l->modulation == VLP_MOD_SIN ? l->phase_deg : 0;
}
