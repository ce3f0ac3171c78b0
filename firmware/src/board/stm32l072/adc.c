/* Internal ADC channels for the alive uplink: VREFINT (supply) and the
 * temperature sensor, single conversions at 160.5 ADC cycles (20 us at
 * PCLK/4 = 8 MHz, above the sensor's minimum sampling time). */
#include "port.h"
#include "regs.h"

#define ADC_WAIT 200000u

static void delay_cycles(uint32_t cycles)
{
    /* About 4 cycles per turn on the M0+; only for microsecond waits. */
    volatile uint32_t n = cycles / 4u + 1u;

    while (n != 0) {
        n--;
    }
}

static bool wait_flag(uint32_t flag)
{
    uint32_t n;

    for (n = 0; n < ADC_WAIT; n++) {
        if (ADC_ISR & flag) {
            return true;
        }
    }
    return false;
}

void stm32l072_adc_init(board_t *b)
{
    uint32_t n;

    b->adc_ready = false;
    RCC_APB2ENR |= RCC_APB2ENR_ADC;
    ADC_CFGR2 = ADC_CFGR2_CKMODE_PCLK_DIV4;
    ADC_CR = ADC_CR_ADVREGEN;
    delay_cycles(b->clock_hz / 50000u); /* > 20 us regulator start-up */
    /* Calibrate while disabled, then enable. */
    ADC_ISR = ADC_ISR_EOCAL;
    ADC_CR |= ADC_CR_ADCAL;
    for (n = 0; n < ADC_WAIT && (ADC_CR & ADC_CR_ADCAL); n++) {
    }
    if (ADC_CR & ADC_CR_ADCAL) {
        return;
    }
    ADC_SMPR = ADC_SMPR_160_5;
    ADC_CCR |= ADC_CCR_VREFEN | ADC_CCR_TSEN;
    ADC_ISR = ADC_ISR_ADRDY;
    ADC_CR |= ADC_CR_ADEN;
    if (!wait_flag(ADC_ISR_ADRDY)) {
        return;
    }
    /* VREFINT and sensor start-up (a few ms at most) passes before the first
     * alive, which is sent after the join. */
    b->adc_ready = true;
}

static bool convert(uint32_t channel, uint16_t *out)
{
    ADC_CHSELR = 1u << channel;
    ADC_CR |= ADC_CR_ADSTART;
    if (!wait_flag(ADC_ISR_EOC)) {
        return false;
    }
    *out = (uint16_t)(ADC_DR & 0xFFFu); /* reading DR clears EOC */
    return true;
}

bool board_adc_read(board_t *b, board_adc_sample_t *out)
{
    if (!b->adc_ready) {
        return false;
    }
    if (!convert(ADC_CH_VREFINT, &out->vrefint_raw) || !convert(ADC_CH_TEMP, &out->ts_raw)) {
        return false;
    }
    out->vrefint_cal = VREFINT_CAL;
    out->ts_cal1 = TS_CAL1;
    out->ts_cal2 = TS_CAL2;
    out->ts_cal1_c = TS_CAL1_C;
    out->ts_cal2_c = TS_CAL2_C;
    out->cal_vdda_mv = CAL_VDDA_MV;
    return true;
}
