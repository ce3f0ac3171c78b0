#include "board_host.h"

#include <string.h>

/* Calibration figures of a typical part (values made up, conditions as on
 * the STM32L0: VREFINT and TS_CAL1 at 30 degC, TS_CAL2 at 130 degC, 3.0 V). */
#define SIM_VREFINT_CAL 1671u
#define SIM_TS_CAL1 670u
#define SIM_TS_CAL2 905u
#define SIM_CAL_VDDA_MV 3000u

void board_host_init(board_t *b)
{
    memset(b, 0, sizeof(*b));
    b->clock_hz = 32000000u;
    b->mux = BOARD_MUX_PWM;
    b->pb12 = BOARD_PIN_ANALOG;
    b->pb14 = BOARD_PIN_ANALOG;
    b->pa4 = BOARD_PIN_ANALOG;
    b->adc.vrefint_cal = SIM_VREFINT_CAL;
    b->adc.ts_cal1 = SIM_TS_CAL1;
    b->adc.ts_cal2 = SIM_TS_CAL2;
    b->adc.ts_cal1_c = 30;
    b->adc.ts_cal2_c = 130;
    b->adc.cal_vdda_mv = SIM_CAL_VDDA_MV;
    board_host_set_sensors(b, 3300, 2500);
}

uint32_t board_clock_hz(const board_t *b) { return b->clock_hz; }

void board_pwm_start(board_t *b, const board_pwm_cfg_t *cfg)
{
    b->pwm.running = true;
    b->pwm.psc = cfg->psc;
    b->pwm.arr = cfg->arr;
    b->pwm.ccr = cfg->ccr;
    b->pwm.starts++;
    b->pb14 = BOARD_PIN_ALTERNATE;
}

void board_pwm_stop(board_t *b)
{
    b->pwm.running = false;
    /* The port forces the compare output low; the pin stays with the timer. */
}

void board_dac_start(board_t *b, const board_dac_cfg_t *cfg)
{
    b->dac.running = true;
    b->dac.table = cfg->table;
    b->dac.len = cfg->len;
    b->dac.psc = cfg->psc;
    b->dac.arr = cfg->arr;
    b->dac.starts++;
}

void board_dac_stop(board_t *b)
{
    b->dac.running = false;
    b->dac.table = NULL;
}

void board_mux_select(board_t *b, board_mux_t path) { b->mux = path; }

void board_uart_write(board_t *b, const char *data, size_t len)
{
    size_t room = sizeof(b->uart_out) - b->uart_out_len;

    if (len > room) {
        b->uart_out_dropped += (uint32_t)(len - room);
        len = room;
    }
    memcpy(&b->uart_out[b->uart_out_len], data, len);
    b->uart_out_len += len;
}

int board_uart_read(board_t *b)
{
    unsigned char c;

    if (b->uart_in_len == 0) {
        return -1;
    }
    c = (unsigned char)b->uart_in[b->uart_in_head];
    b->uart_in_head = (b->uart_in_head + 1u) % sizeof(b->uart_in);
    b->uart_in_len--;
    return c;
}

uint32_t board_tick_ms(const board_t *b) { return b->tick_ms; }

bool board_adc_read(board_t *b, board_adc_sample_t *out)
{
    if (b->adc_fail) {
        return false;
    }
    *out = b->adc;
    return true;
}

void board_idle(board_t *b) { (void)b; }

void board_host_advance(board_t *b, uint32_t ms) { b->tick_ms += ms; }

size_t board_host_uart_input(board_t *b, const char *data, size_t len)
{
    size_t n = 0;

    while (n < len && b->uart_in_len < sizeof(b->uart_in)) {
        b->uart_in[(b->uart_in_head + b->uart_in_len) % sizeof(b->uart_in)] = data[n++];
        b->uart_in_len++;
    }
    return n;
}

size_t board_host_uart_take(board_t *b, char *out, size_t cap)
{
    size_t n;

    if (cap == 0) {
        return 0;
    }
    n = b->uart_out_len < cap - 1u ? b->uart_out_len : cap - 1u;
    memcpy(out, b->uart_out, n);
    out[n] = '\0';
    memmove(b->uart_out, &b->uart_out[n], b->uart_out_len - n);
    b->uart_out_len -= n;
    return n;
}

void board_host_set_sensors(board_t *b, uint16_t vdda_mv, int16_t temp_cc)
{
    /* Inverse of the app's conversion, rounded to the nearest raw count. */
    int64_t span = (int64_t)SIM_TS_CAL2 - SIM_TS_CAL1;
    /* Reading at 3.0 V, times 10000: cal1 + span (T - 30 C) / 100 C. */
    int64_t at_cal = (int64_t)SIM_TS_CAL1 * 10000 + span * ((int64_t)temp_cc - 3000);
    int64_t raw;

    if (vdda_mv == 0) {
        b->adc.vrefint_raw = 0;
        return;
    }
    b->adc.vrefint_raw = (uint16_t)((SIM_CAL_VDDA_MV * SIM_VREFINT_CAL + vdda_mv / 2u) / vdda_mv);
    /* at_cal / 10000 is the reading at 3.0 V; scale to the actual VDDA. */
    raw = (at_cal * SIM_CAL_VDDA_MV + (int64_t)vdda_mv * 5000) / ((int64_t)vdda_mv * 10000);
    b->adc.ts_raw = (uint16_t)(raw < 0 ? 0 : raw > 4095 ? 4095 : raw);
}

uint32_t board_host_pwm_mhz(const board_t *b)
{
    uint64_t div = ((uint64_t)b->pwm.psc + 1u) * ((uint64_t)b->pwm.arr + 1u);

    if (!b->pwm.running) {
        return 0;
    }
    return (uint32_t)(((uint64_t)b->clock_hz * 1000u + div / 2u) / div);
}

uint32_t board_host_dac_sample_rate_hz(const board_t *b)
{
    uint64_t div = ((uint64_t)b->dac.psc + 1u) * ((uint64_t)b->dac.arr + 1u);

    if (!b->dac.running) {
        return 0;
    }
    return (uint32_t)(b->clock_hz / div);
}
