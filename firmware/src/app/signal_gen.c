#include "signal_gen.h"

#include <stdbool.h>

#define REG_MAX 65536u /* PSC+1 and ARR+1 range over 1..65536 */

/* A few prescalers past the smallest one sometimes divide exactly; more
 * would only cost time on a CPU without a divider. */
#define PWM_PSC_SPAN 64u

/* Sine search bounds: prescalers tried per sample divider, and sample
 * dividers tried in all (bounds the time on the part; the sweep shows
 * the accuracy target is met long before). */
#define SINE_SPLIT_SPAN 16u
#define SINE_MAX_STEPS 4096u

uint32_t sg_achieved_mhz(uint32_t clock_hz, uint64_t divider)
{
    uint64_t mhz;

    if (divider == 0) {
        return 0;
    }
    mhz = ((uint64_t)clock_hz * 1000u + divider / 2u) / divider;
    return mhz > UINT32_MAX ? UINT32_MAX : (uint32_t)mhz;
}

static uint64_t abs_diff(uint64_t a, uint64_t b) { return a > b ? a - b : b - a; }

sg_status_t sg_pwm_solve(uint32_t clock_hz, uint32_t freq_hz, uint8_t duty_pct, sg_pwm_t *out)
{
    uint64_t best_err = UINT64_MAX;
    uint32_t best_p = 0, best_a = 0;
    uint32_t p_min, p;

    if (out == NULL || clock_hz == 0 || duty_pct > 100u) {
        return SG_ERR_ARGUMENT;
    }
    /* At least 2 counts per period, so f <= clk/2. */
    if (freq_hz == 0 || freq_hz > clock_hz / 2u) {
        return SG_ERR_RANGE;
    }
    /* ARR+1 <= 65535 so that CCR = ARR+1 (100 % duty) still fits 16 bits. */
    p_min = (uint32_t)(((uint64_t)clock_hz + (uint64_t)freq_hz * (REG_MAX - 1u) - 1u) /
                       ((uint64_t)freq_hz * (REG_MAX - 1u)));
    if (p_min == 0) {
        p_min = 1;
    }
    /* Smallest prescaler first: the largest ARR gives the finest duty steps,
     * and a later prescaler only wins with a strictly smaller error. */
    for (p = p_min; p < p_min + PWM_PSC_SPAN && p <= REG_MAX; p++) {
        uint64_t fp = (uint64_t)freq_hz * p;
        uint64_t a = ((uint64_t)clock_hz + fp / 2u) / fp;
        uint64_t err;

        if (a < 2u || a > REG_MAX - 1u) {
            continue;
        }
        err = abs_diff(clock_hz, fp * a);
        if (err < best_err) {
            best_err = err;
            best_p = p;
            best_a = (uint32_t)a;
            if (err == 0) {
                break;
            }
        }
    }
    if (best_p == 0) {
        return SG_ERR_RANGE;
    }
    out->psc = (uint16_t)(best_p - 1u);
    out->arr = (uint16_t)(best_a - 1u);
    out->ccr = (uint16_t)(((uint32_t)duty_pct * best_a + 50u) / 100u);
    out->achieved_mhz = sg_achieved_mhz(clock_hz, (uint64_t)best_p * best_a);
    out->duty_permyriad = (uint32_t)(((uint64_t)out->ccr * 10000u + best_a / 2u) / best_a);
    return SG_OK;
}

/* Relative error |want - got| / want in parts per 10^9, for comparing
 * candidates with different cycle counts. */
static uint64_t err_ppb(uint64_t want, uint64_t got)
{
    return abs_diff(want, got) * 1000000000u / want;
}

/* M = (PSC+1)(ARR+1) with both factors <= 65536; the smallest PSC first
 * (finest ARR). False when no factor pair is found close to that. */
static bool split_divider(uint64_t m, uint32_t *p_out, uint32_t *a_out)
{
    uint64_t p = (m + REG_MAX - 1u) / REG_MAX;
    uint64_t last = p + SINE_SPLIT_SPAN;

    if (p == 0) {
        p = 1;
    }
    for (; p <= last && p <= REG_MAX; p++) {
        if (m % p == 0 && m / p <= REG_MAX) {
            *p_out = (uint32_t)p;
            *a_out = (uint32_t)(m / p);
            return true;
        }
    }
    return false;
}

sg_status_t sg_sine_solve(uint32_t clock_hz, uint32_t freq_hz, uint32_t max_rate_hz, sg_sine_t *out)
{
    uint64_t best_err = UINT64_MAX;
    uint32_t best_n = 0, best_p = 0, best_a = 0, best_c = 0;
    uint64_t m, m_lo, m_hi, steps;

    if (out == NULL || clock_hz == 0 || max_rate_hz == 0) {
        return SG_ERR_ARGUMENT;
    }
    if (freq_hz == 0) {
        return SG_ERR_RANGE;
    }
    /* M = (PSC+1)(ARR+1) is the sample period in clock ticks. Fastest
     * sampling first: the first M is the DAC limit or the full table,
     * whichever binds, and M grows (fewer points per period) only until the
     * frequency is within SG_SINE_GOOD_PPM. For each M the table holds the
     * C <= SG_SINE_CYCLES_MAX whole periods in N <= 1024 samples that
     * come closest: f = clk C / (M N). */
    m_lo = ((uint64_t)clock_hz + max_rate_hz - 1u) / max_rate_hz;
    {
        uint64_t full = ((uint64_t)clock_hz + (uint64_t)freq_hz * SG_SINE_TABLE_MAX - 1u) /
                        ((uint64_t)freq_hz * SG_SINE_TABLE_MAX);
        if (full > m_lo) {
            m_lo = full;
        }
    }
    if (m_lo < 2u) {
        m_lo = 2u;
    }
    /* At least SG_SINE_POINTS_MIN points per period: M <= clk / (32 f). */
    m_hi = (uint64_t)clock_hz / ((uint64_t)freq_hz * SG_SINE_POINTS_MIN);
    for (m = m_lo, steps = 0; m <= m_hi && steps < SINE_MAX_STEPS && best_err > SG_SINE_GOOD_PPM * 1000u;
         m++, steps++) {
        uint64_t fm = (uint64_t)freq_hz * m;
        uint32_t p, a, c;

        if (!split_divider(m, &p, &a)) {
            continue;
        }
        for (c = 1; c <= SG_SINE_CYCLES_MAX; c++) {
            uint64_t want = (uint64_t)clock_hz * c;
            uint64_t n = (want + fm / 2u) / fm;
            uint64_t err;

            if (n > SG_SINE_TABLE_MAX) {
                break; /* larger C only needs longer tables */
            }
            if (n < (uint64_t)SG_SINE_POINTS_MIN * c) {
                continue;
            }
            err = err_ppb(want, fm * n);
            if (err < best_err) {
                best_err = err;
                best_n = (uint32_t)n;
                best_p = p;
                best_a = a;
                best_c = c;
            }
        }
    }
    if (best_n == 0) {
        return SG_ERR_RANGE;
    }
    out->psc = (uint16_t)(best_p - 1u);
    out->arr = (uint16_t)(best_a - 1u);
    out->table_len = (uint16_t)best_n;
    out->cycles = (uint16_t)best_c;
    {
        uint64_t div = (uint64_t)best_p * best_a * best_n;
        uint64_t mhz = ((uint64_t)clock_hz * 1000u * best_c + div / 2u) / div;
        out->achieved_mhz = mhz > UINT32_MAX ? UINT32_MAX : (uint32_t)mhz;
    }
    out->sample_rate_hz = clock_hz / (best_p * best_a);
    return SG_OK;
}

/* Taylor coefficients of sin(pi/2 x) in Q30, signs folded into the nesting
 *   x (c1 - x^2 (c3 - x^2 (c5 - x^2 (c7 - x^2 c9))))
 * so that every partial value stays non-negative on [0, 1] and plain
 * unsigned shifts do (no implementation-defined signed shifts). */
#define C1 1686629713u /* (pi/2)^1 / 1! */
#define C3 693598668u  /* (pi/2)^3 / 3! */
#define C5 85569306u   /* (pi/2)^5 / 5! */
#define C7 5026995u    /* (pi/2)^7 / 7! */
#define C9 172272u     /* (pi/2)^9 / 9! */
#define Q30 (1u << 30)

static uint32_t quarter_sin_q30(uint32_t x)
{
    uint64_t x2 = ((uint64_t)x * x) >> 30;
    uint64_t p = C7 - ((x2 * C9) >> 30);

    p = C5 - ((x2 * p) >> 30);
    p = C3 - ((x2 * p) >> 30);
    p = C1 - ((x2 * p) >> 30);
    p = ((uint64_t)x * p) >> 30;
    return p > Q30 ? Q30 : (uint32_t)p;
}

int32_t sg_sin_q30(uint32_t phase)
{
    uint32_t quadrant = phase >> 30;
    uint32_t r = phase & (Q30 - 1u);
    uint32_t s;

    if (quadrant & 1u) {
        r = Q30 - r; /* mirror: sin(pi - t) = sin(t) */
    }
    s = quarter_sin_q30(r);
    return quadrant >= 2u ? -(int32_t)s : (int32_t)s;
}

sg_status_t sg_sine_fill(uint16_t *table, size_t cap, uint16_t len, uint16_t cycles, uint8_t amplitude_pct,
                         uint16_t phase_deg)
{
    uint32_t offset;
    uint32_t i;

    if (table == NULL || len == 0 || len > cap || cycles == 0 || cycles > len || amplitude_pct > 100u ||
        phase_deg >= 360u) {
        return SG_ERR_ARGUMENT;
    }
    offset = (uint32_t)(((uint64_t)phase_deg << 32) / 360u);
    for (i = 0; i < len; i++) {
        /* i C / N turns; mod 2^32 is one turn, so the truncation wraps for free. */
        uint32_t ph = (uint32_t)((((uint64_t)i * cycles) << 32) / len) + offset;
        uint64_t unit = (uint64_t)((int64_t)Q30 + sg_sin_q30(ph)); /* 0 .. 2^31 */
        uint64_t num = (uint64_t)amplitude_pct * SG_DAC_FULL_SCALE * unit;
        uint64_t den = 100ull << 31;

        table[i] = (uint16_t)((num + den / 2u) / den);
    }
    return SG_OK;
}
