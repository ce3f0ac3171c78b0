/* Signal generator: register choice, sine table, fixed-point sine. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "signal_gen.h"
#include "tests.h"

static double pwm_hz(const sg_pwm_t *p) { return 32e6 / (((double)p->psc + 1) * ((double)p->arr + 1)); }

static double sine_hz(const sg_sine_t *s)
{
    return 32e6 * s->cycles / (((double)s->psc + 1) * ((double)s->arr + 1) * s->table_len);
}

static void test_pwm_thesis_frequencies_are_exact(void)
{
    static const uint32_t f[] = {100, 500, 1000, 2500, 20000, 100000};
    size_t i;

    for (i = 0; i < sizeof(f) / sizeof(f[0]); i++) {
        sg_pwm_t p;
        EXPECT(sg_pwm_solve(SG_CLOCK_HZ, f[i], 50, &p) == SG_OK, "%u Hz", f[i]);
        EXPECT(p.achieved_mhz == f[i] * 1000u, "%u Hz achieved %u mHz", f[i], p.achieved_mhz);
        EXPECT(fabs(pwm_hz(&p) - f[i]) < 1e-9, "%u Hz registers", f[i]);
    }
}

static void test_pwm_duty_compare_values(void)
{
    sg_pwm_t p;
    unsigned d;

    for (d = 0; d <= 100; d++) {
        EXPECT(sg_pwm_solve(SG_CLOCK_HZ, 1000, (uint8_t)d, &p) == SG_OK, "solve");
        /* 1 kHz: 32000 counts -> PSC 0, ARR 31999, CCR = 320 per % */
        EXPECT(p.psc == 0 && p.arr == 31999 && p.ccr == 320u * d, "duty %u: psc %u arr %u ccr %u", d, p.psc, p.arr,
               p.ccr);
        EXPECT(p.duty_permyriad == 100u * d, "duty %u: %u permyriad", d, p.duty_permyriad);
    }
    /* 100 % must be reachable with 16-bit CCR: CCR = ARR+1 <= 65535. */
    EXPECT(sg_pwm_solve(SG_CLOCK_HZ, 1, 100, &p) == SG_OK && (uint32_t)p.ccr == (uint32_t)p.arr + 1u,
           "1 Hz 100 %%: arr %u ccr %u", p.arr, p.ccr);
    EXPECT(sg_pwm_solve(SG_CLOCK_HZ, 488, 100, &p) == SG_OK && (uint32_t)p.ccr == (uint32_t)p.arr + 1u,
           "488 Hz 100 %%: arr %u ccr %u", p.arr, p.ccr);
}

static void test_pwm_rejects_what_it_cannot_make(void)
{
    sg_pwm_t p;

    EXPECT(sg_pwm_solve(SG_CLOCK_HZ, 0, 50, &p) == SG_ERR_RANGE, "0 Hz");
    EXPECT(sg_pwm_solve(SG_CLOCK_HZ, 16000001u, 50, &p) == SG_ERR_RANGE, "above clk/2");
    EXPECT(sg_pwm_solve(SG_CLOCK_HZ, 100, 101, &p) == SG_ERR_ARGUMENT, "duty 101");
    EXPECT(sg_pwm_solve(0, 100, 50, &p) == SG_ERR_ARGUMENT, "zero clock");
    EXPECT(sg_pwm_solve(SG_CLOCK_HZ, 100, 50, NULL) == SG_ERR_ARGUMENT, "NULL");
}

static void test_sine_default_and_limits(void)
{
    sg_sine_t s;

    /* Thesis default 100 Hz: exact, longest table, one period. */
    EXPECT(sg_sine_solve(SG_CLOCK_HZ, 100, SG_DAC_MAX_RATE_HZ, &s) == SG_OK, "100 Hz");
    EXPECT(s.achieved_mhz == 100000u, "100 Hz achieved %u", s.achieved_mhz);
    EXPECT(s.table_len == 1000 && s.cycles == 1 && s.psc == 0 && s.arr == 319, "100 Hz: N %u C %u psc %u arr %u",
           s.table_len, s.cycles, s.psc, s.arr);
    /* 10 kHz at the 1 MS/s limit: 100 points of one period. */
    EXPECT(sg_sine_solve(SG_CLOCK_HZ, 10000, SG_DAC_MAX_RATE_HZ, &s) == SG_OK, "10 kHz");
    EXPECT(s.achieved_mhz == 10000000u && s.sample_rate_hz <= SG_DAC_MAX_RATE_HZ, "10 kHz achieved %u rate %u",
           s.achieved_mhz, s.sample_rate_hz);
    /* 1 Hz: a full table at a slow sample clock (prescaler needed). */
    EXPECT(sg_sine_solve(SG_CLOCK_HZ, 1, SG_DAC_MAX_RATE_HZ, &s) == SG_OK, "1 Hz");
    EXPECT(s.achieved_mhz == 1000u && s.table_len <= SG_SINE_TABLE_MAX, "1 Hz: %u mHz N %u", s.achieved_mhz,
           s.table_len);
    /* Above the limit: 31 points per period would be needed at 1 MS/s. */
    EXPECT(sg_sine_solve(SG_CLOCK_HZ, 31251, SG_DAC_MAX_RATE_HZ, &s) == SG_ERR_RANGE, "31251 Hz refused");
    /* A lower DAC limit is honoured. */
    EXPECT(sg_sine_solve(SG_CLOCK_HZ, 5000, 200000, &s) == SG_OK && s.sample_rate_hz <= 200000u &&
               s.table_len / s.cycles >= SG_SINE_POINTS_MIN,
           "200 kS/s: rate %u N %u C %u", s.sample_rate_hz, s.table_len, s.cycles);
    EXPECT(sg_sine_solve(SG_CLOCK_HZ, 0, SG_DAC_MAX_RATE_HZ, &s) == SG_ERR_RANGE, "0 Hz");
    EXPECT(sg_sine_solve(SG_CLOCK_HZ, 100, 0, &s) == SG_ERR_ARGUMENT, "zero limit");
}

static void test_fixed_point_sine_matches_libm(void)
{
    double worst = 0;
    uint32_t i;

    for (i = 0; i < 200000u; i++) {
        uint32_t ph = i * 21475u + (i >> 3);
        double ref = sin((double)ph * (2.0 * M_PI / 4294967296.0));
        double got = sg_sin_q30(ph) / 1073741824.0;
        if (fabs(got - ref) > worst) {
            worst = fabs(got - ref);
        }
    }
    EXPECT(worst < 4e-6, "worst sine error %g", worst);
    EXPECT(sg_sin_q30(0) == 0 && sg_sin_q30(1u << 30) == (1 << 30) && sg_sin_q30(3u << 30) == -(1 << 30),
           "quadrant points");
}

static void check_table(uint16_t len, uint16_t cycles, uint8_t amp, uint16_t phase)
{
    uint16_t t[SG_SINE_TABLE_MAX + 1];
    int worst = 0;
    uint16_t i;

    t[len] = 0xBEEF;
    EXPECT(sg_sine_fill(t, SG_SINE_TABLE_MAX, len, cycles, amp, phase) == SG_OK, "fill");
    for (i = 0; i < len; i++) {
        double th = 2.0 * M_PI * cycles * i / len + phase * M_PI / 180.0;
        double ref = amp / 100.0 * 4095.0 * (1.0 + sin(th)) / 2.0;
        int d = abs((int)t[i] - (int)lround(ref));
        if (d > worst) {
            worst = d;
        }
        EXPECT(t[i] <= 4095, "sample %u = %u", i, t[i]);
    }
    EXPECT(worst <= 1, "N %u C %u amp %u phase %u: worst %d LSB", len, cycles, amp, phase, worst);
    if (len < SG_SINE_TABLE_MAX) {
        EXPECT(t[len] == 0xBEEF, "wrote past len");
    }
}

static void test_sine_table_values(void)
{
    uint16_t t[SG_SINE_TABLE_MAX];
    uint16_t i, lo = 4095, hi = 0;

    check_table(1000, 1, 75, 0);
    check_table(100, 1, 100, 359);
    check_table(1024, 1, 42, 180);
    check_table(868, 9, 100, 90);
    check_table(33, 1, 1, 0);
    EXPECT(sg_sine_fill(t, SG_SINE_TABLE_MAX, 1000, 1, 100, 0) == SG_OK, "fill");
    for (i = 0; i < 1000; i++) {
        lo = t[i] < lo ? t[i] : lo;
        hi = t[i] > hi ? t[i] : hi;
    }
    EXPECT(lo == 0 && hi == 4095 && t[0] == 2048 && t[250] == 4095 && t[750] == 0, "100 %% spans 0..4095");
    EXPECT(sg_sine_fill(t, SG_SINE_TABLE_MAX, 400, 1, 50, 90) == SG_OK && t[0] == 2048, "phase 90 starts at peak");
    EXPECT(sg_sine_fill(t, SG_SINE_TABLE_MAX, 400, 1, 0, 0) == SG_OK, "amp 0");
    for (i = 0; i < 400; i++) {
        EXPECT(t[i] == 0, "amp 0 sample %u = %u", i, t[i]);
    }
    EXPECT(sg_sine_fill(t, 100, 101, 1, 50, 0) == SG_ERR_ARGUMENT, "len > cap");
    EXPECT(sg_sine_fill(t, 100, 0, 1, 50, 0) == SG_ERR_ARGUMENT, "len 0");
    EXPECT(sg_sine_fill(t, 100, 100, 1, 50, 360) == SG_ERR_ARGUMENT, "phase 360");
    EXPECT(sg_sine_fill(t, 100, 100, 0, 50, 0) == SG_ERR_ARGUMENT, "0 cycles");
}

static void test_achieved_rounding(void)
{
    EXPECT(sg_achieved_mhz(32000000u, 320000u) == 100000u, "100 Hz");
    EXPECT(sg_achieved_mhz(32000000u, 106667u) == 299999u, "299.999 Hz");
    EXPECT(sg_achieved_mhz(32000000u, 0) == 0, "zero divider");
    EXPECT(sg_achieved_mhz(32000000u, 1) == 0xFFFFFFFFu, "saturates");
    (void)pwm_hz;
    (void)sine_hz;
}

void test_signal(void)
{
    RUN(test_pwm_thesis_frequencies_are_exact);
    RUN(test_pwm_duty_compare_values);
    RUN(test_pwm_rejects_what_it_cannot_make);
    RUN(test_sine_default_and_limits);
    RUN(test_fixed_point_sine_matches_libm);
    RUN(test_sine_table_values);
    RUN(test_achieved_rounding);
}
