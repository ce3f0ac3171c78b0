/*
 * Exhaustive frequency sweep of the register solver: every integer
 * frequency 1-20000 Hz (PWM) and 1-5000 Hz (sine); fails if the worst
 * relative error exceeds 0.05 %, if a PWM duty step exceeds 1 % up to
 * 20 kHz, or if a sine breaks the DAC rate or table limits. The rest of
 * each range (PWM to 100 kHz, sine to 10 kHz) is reported, not judged.
 */
#include <math.h>
#include <stdlib.h>
#include <stdio.h>

#include "signal_gen.h"

#define LIMIT_REL 0.0005 /* 0.05 % */

typedef struct {
    double worst;
    uint32_t at;
    unsigned fails;
} worst_t;

static void track(worst_t *w, double err, uint32_t f)
{
    if (err > w->worst) {
        w->worst = err;
        w->at = f;
    }
}

static unsigned passed, failed;

static void verdict(const char *name, int ok)
{
    printf("%s %s\n", ok ? "ok  " : "FAIL", name);
    if (ok) {
        passed++;
    } else {
        failed++;
    }
}

int main(void)
{
    worst_t pwm = {0, 0, 0}, pwm_hi = {0, 0, 0}, sine = {0, 0, 0}, sine_hi = {0, 0, 0};
    double worst_step = 0;
    uint32_t worst_step_at = 0, f;
    unsigned solve_fail = 0, rate_fail = 0, table_fail = 0, duty_fail = 0;
    uint32_t min_points = 0xFFFFFFFFu, min_points_at = 0, max_rate = 0;
    sg_sine_t ws = {0};
    sg_pwm_t wp = {0};

    for (f = 1; f <= 100000u; f++) {
        sg_pwm_t p;
        double got, err, step;
        unsigned d;

        if (sg_pwm_solve(SG_CLOCK_HZ, f, 50, &p) != SG_OK) {
            solve_fail++;
            printf("pwm %u Hz: no solution\n", f);
            continue;
        }
        got = (double)SG_CLOCK_HZ / (((double)p.psc + 1) * ((double)p.arr + 1));
        err = fabs(got - f) / f;
        if (f <= 20000u) {
            if (err > pwm.worst) {
                wp = p;
            }
            track(&pwm, err, f);
            step = 100.0 / ((double)p.arr + 1);
            if (step > worst_step) {
                worst_step = step;
                worst_step_at = f;
            }
            /* Every duty: compare value within half a count of the request. */
            for (d = 0; d <= 100; d += 1) {
                sg_pwm_t q;
                double want, have;
                if (sg_pwm_solve(SG_CLOCK_HZ, f, (uint8_t)d, &q) != SG_OK || q.arr != p.arr || q.psc != p.psc) {
                    duty_fail++;
                    continue;
                }
                want = d / 100.0 * ((double)q.arr + 1);
                have = q.ccr;
                if (fabs(have - want) > 0.5 + 1e-9) {
                    duty_fail++;
                }
            }
        } else {
            track(&pwm_hi, err, f);
        }
    }
    for (f = 1; f <= 10000u; f++) {
        sg_sine_t s;
        double got, err;
        uint32_t points;

        if (sg_sine_solve(SG_CLOCK_HZ, f, SG_DAC_MAX_RATE_HZ, &s) != SG_OK) {
            solve_fail++;
            printf("sine %u Hz: no solution\n", f);
            continue;
        }
        got = (double)SG_CLOCK_HZ * s.cycles / (((double)s.psc + 1) * ((double)s.arr + 1) * s.table_len);
        err = fabs(got - f) / f;
        if (f <= 5000u) {
            if (err > sine.worst) {
                ws = s;
            }
            track(&sine, err, f);
        } else {
            track(&sine_hi, err, f);
        }
        /* The sample clock must respect the DAC limit exactly (integers). */
        if ((uint64_t)SG_CLOCK_HZ > (uint64_t)SG_DAC_MAX_RATE_HZ * ((uint64_t)s.psc + 1) * ((uint64_t)s.arr + 1)) {
            rate_fail++;
        }
        if (s.sample_rate_hz > max_rate) {
            max_rate = s.sample_rate_hz;
        }
        points = s.table_len / s.cycles;
        if (s.table_len > SG_SINE_TABLE_MAX || s.cycles == 0 || points < SG_SINE_POINTS_MIN || s.arr == 0) {
            table_fail++;
        }
        if (points < min_points) {
            min_points = points;
            min_points_at = f;
        }
        /* The report's mHz value matches the registers to rounding. */
        if (fabs(s.achieved_mhz - got * 1000.0) > 0.5 + 1e-6) {
            solve_fail++;
        }
    }

    printf("PWM  1-20000 Hz: worst error %.5f %% at %u Hz (PSC %u ARR %u)\n", pwm.worst * 100, pwm.at, wp.psc, wp.arr);
    printf("PWM  20001-100000 Hz (reported only): worst error %.5f %% at %u Hz\n", pwm_hi.worst * 100, pwm_hi.at);
    printf("PWM  duty step: worst %.4f %% at %u Hz (limit 1 %%)\n", worst_step, worst_step_at);
    printf("sine 1-5000 Hz: worst error %.5f %% at %u Hz (PSC %u ARR %u N %u periods %u)\n", sine.worst * 100,
           sine.at, ws.psc, ws.arr, ws.table_len, ws.cycles);
    printf("sine 5001-10000 Hz (reported only): worst error %.5f %% at %u Hz\n", sine_hi.worst * 100, sine_hi.at);
    printf("sine DAC rate: max %u S/s (limit %u); fewest points per period %u at %u Hz\n", max_rate,
           SG_DAC_MAX_RATE_HZ, min_points, min_points_at);
    printf("{\"pwm_worst_error_pct\": %.6f, \"pwm_worst_at_hz\": %u, \"pwm_duty_step_worst_pct\": %.4f, "
           "\"sine_worst_error_pct\": %.6f, \"sine_worst_at_hz\": %u, \"sine_10k_worst_error_pct\": %.6f}\n",
           pwm.worst * 100, pwm.at, worst_step, sine.worst * 100, sine.at,
           (sine.worst > sine_hi.worst ? sine.worst : sine_hi.worst) * 100);

    verdict("every frequency has a register solution", solve_fail == 0);
    verdict("PWM 1-20000 Hz worst error <= 0.05 %", pwm.worst <= LIMIT_REL);
    verdict("PWM duty step <= 1 % up to 20 kHz, every duty within half a count", worst_step <= 1.0 && duty_fail == 0);
    verdict("sine 1-5000 Hz worst error <= 0.05 %", sine.worst <= LIMIT_REL);
    verdict("sine sample rate <= DAC limit", rate_fail == 0);
    verdict("sine table within 1024 samples, >= 32 points per period", table_fail == 0);
    printf("%u passed, %u failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
