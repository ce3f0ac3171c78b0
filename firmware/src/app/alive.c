#include "alive.h"

#include <stddef.h>

uint16_t alive_vdda_mv(const board_adc_sample_t *s)
{
    uint32_t mv;

    if (s == NULL || s->vrefint_raw == 0) {
        return 0;
    }
    mv = ((uint32_t)s->cal_vdda_mv * s->vrefint_cal + s->vrefint_raw / 2u) / s->vrefint_raw;
    return mv > UINT16_MAX ? UINT16_MAX : (uint16_t)mv;
}

/* Signed division rounded to the nearest, halves away from zero. */
static int64_t div_round(int64_t num, int64_t den)
{
    if (den < 0) {
        num = -num;
        den = -den;
    }
    return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}

int16_t alive_temperature_cc(const board_adc_sample_t *s, uint16_t vdda_mv)
{
    int64_t span_cal, num, den, t;

    if (s == NULL || s->ts_cal2 == s->ts_cal1 || s->cal_vdda_mv == 0 || vdda_mv == 0) {
        return 0;
    }
    span_cal = (int64_t)s->ts_cal2 - s->ts_cal1;
    /* T = t1 + (t2 - t1) (raw * vdda / cal_vdda - cal1) / (cal2 - cal1) */
    num = ((int64_t)s->ts_cal2_c - s->ts_cal1_c) * 100 *
          ((int64_t)s->ts_raw * vdda_mv - (int64_t)s->ts_cal1 * s->cal_vdda_mv);
    den = span_cal * s->cal_vdda_mv;
    t = (int64_t)s->ts_cal1_c * 100 + div_round(num, den);
    if (t > INT16_MAX) {
        t = INT16_MAX;
    }
    if (t < INT16_MIN) {
        t = INT16_MIN;
    }
    return (int16_t)t;
}

void alive_sched_init(alive_sched_t *s, uint32_t period_s)
{
    s->period_ms = (uint64_t)period_s * 1000u;
    s->next_ms = 0;
    s->armed = false;
}

void alive_sched_start(alive_sched_t *s, uint64_t now_ms)
{
    s->next_ms = now_ms;
    s->armed = s->period_ms != 0;
}

void alive_sched_stop(alive_sched_t *s) { s->armed = false; }

bool alive_sched_due(alive_sched_t *s, uint64_t now_ms)
{
    if (!s->armed || now_ms < s->next_ms) {
        return false;
    }
    s->next_ms += s->period_ms;
    if (s->next_ms <= now_ms) {
        /* Asleep or busy for more than a period: one alive, then realign. */
        s->next_ms = now_ms + s->period_ms;
    }
    return true;
}
