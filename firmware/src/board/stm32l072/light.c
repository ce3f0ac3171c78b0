/*
 * Light-driver outputs (thesis Table 4.1): PWM on PB14 = TIM21_CH2 (AF6),
 * sine on PA4 = DAC channel 1 triggered by TIM6 TRGO and fed by DMA1
 * channel 2 in circular mode, path multiplexer on PA9 (0 PWM, 1 DAC), PB12
 * kept analog (high impedance) because the shield routes it to a pin the
 * board also drives.
 */
#include "port.h"
#include "regs.h"

static void pin_mode(uint32_t base, unsigned pin, uint32_t mode)
{
    GPIO_MODER(base) = (GPIO_MODER(base) & ~(3u << (2u * pin))) | (mode << (2u * pin));
}

static void pin_no_pull(uint32_t base, unsigned pin) { GPIO_PUPDR(base) &= ~(3u << (2u * pin)); }

void stm32l072_light_init(board_t *b)
{
    (void)b;
    RCC_IOPENR |= RCC_IOPENR_GPIOA | RCC_IOPENR_GPIOB;
    RCC_APB2ENR |= RCC_APB2ENR_TIM21;
    RCC_APB1ENR |= RCC_APB1ENR_TIM6 | RCC_APB1ENR_DAC;
    RCC_AHBENR |= RCC_AHBENR_DMA1;

    /* PB12: analog = input buffer off, no pull: high impedance. */
    pin_no_pull(GPIOB_BASE, 12);
    pin_mode(GPIOB_BASE, 12, GPIO_MODE_ANALOG);

    /* PA9 mux, push-pull, starts on the PWM path (0). */
    GPIO_BSRR(GPIOA_BASE) = 1u << (9 + 16);
    GPIO_OTYPER(GPIOA_BASE) &= ~(1u << 9);
    pin_no_pull(GPIOA_BASE, 9);
    pin_mode(GPIOA_BASE, 9, GPIO_MODE_OUTPUT);

    /* PA4 analog for the DAC output. */
    pin_no_pull(GPIOA_BASE, 4);
    pin_mode(GPIOA_BASE, 4, GPIO_MODE_ANALOG);

    /* PB14 to TIM21_CH2, forced low until a PWM is started. */
    TIM_CR1(TIM21_BASE) = 0;
    TIM_CCMR1(TIM21_BASE) = TIM_CCMR1_OC2M_FORCE_LOW;
    TIM_CCER(TIM21_BASE) = TIM_CCER_CC2E;
    GPIO_AFRH(GPIOB_BASE) = (GPIO_AFRH(GPIOB_BASE) & ~(0xFu << 24)) | (AF6_TIM21 << 24);
    GPIO_OSPEEDR(GPIOB_BASE) = (GPIO_OSPEEDR(GPIOB_BASE) & ~(3u << 28)) | (2u << 28);
    pin_no_pull(GPIOB_BASE, 14);
    pin_mode(GPIOB_BASE, 14, GPIO_MODE_AF);

    board_dac_stop(b);
}

void board_pwm_start(board_t *b, const board_pwm_cfg_t *cfg)
{
    (void)b;
    TIM_CR1(TIM21_BASE) = 0;
    TIM_PSC(TIM21_BASE) = cfg->psc;
    TIM_ARR(TIM21_BASE) = cfg->arr;
    TIM_CCR2(TIM21_BASE) = cfg->ccr;
    TIM_CCMR1(TIM21_BASE) = TIM_CCMR1_OC2M_PWM1 | TIM_CCMR1_OC2PE;
    TIM_CCER(TIM21_BASE) = TIM_CCER_CC2E;
    /* Load the preloaded PSC/ARR/CCR now, then run from zero. */
    TIM_EGR(TIM21_BASE) = TIM_EGR_UG;
    TIM_CNT(TIM21_BASE) = 0;
    TIM_CR1(TIM21_BASE) = TIM_CR1_ARPE | TIM_CR1_CEN;
}

void board_pwm_stop(board_t *b)
{
    (void)b;
    /* Forced inactive keeps PB14 driven low (not floating) while stopped. */
    TIM_CCMR1(TIM21_BASE) = (TIM_CCMR1(TIM21_BASE) & ~TIM_CCMR1_OC2M_MASK) | TIM_CCMR1_OC2M_FORCE_LOW;
    TIM_CR1(TIM21_BASE) = 0;
}

void board_dac_start(board_t *b, const board_dac_cfg_t *cfg)
{
    board_dac_stop(b);
    /* TIM6 first, with its update as TRGO set only after UG: in the reset
     * MMS mode UG itself is TRGO and would clock one sample early. */
    TIM_PSC(TIM6_BASE) = cfg->psc;
    TIM_ARR(TIM6_BASE) = cfg->arr;
    TIM_EGR(TIM6_BASE) = TIM_EGR_UG;
    TIM_CR2(TIM6_BASE) = TIM_CR2_MMS_UPDATE;

    /* DMA1 channel 2: 16-bit table entries to the 32-bit DHR12R1 register
     * (zero-extended), circular over the whole table. */
    DMA_CCR2 = 0;
    DMA_CSELR = (DMA_CSELR & ~DMA_CSELR_C2S_MASK) | DMA_CSELR_C2S_DAC1;
    DMA_CPAR2 = DAC_DHR12R1_ADDR;
    DMA_CMAR2 = (uint32_t)(uintptr_t)cfg->table;
    DMA_CNDTR2 = cfg->len;
    DMA_CCR2 = DMA_CCR_MINC | DMA_CCR_CIRC | DMA_CCR_DIR_M2P | DMA_CCR_MSIZE_16 | DMA_CCR_PSIZE_32 |
               DMA_CCR_PL_HIGH | DMA_CCR_EN;

    /* Output buffer on (BOFF1 = 0), TIM6 trigger, DMA request per trigger. */
    DAC_SR = DAC_SR_DMAUDR1;
    DAC_DHR12R1 = cfg->table[0];
    DAC_CR = DAC_CR_TSEL1_TIM6 | DAC_CR_TEN1 | DAC_CR_DMAEN1 | DAC_CR_EN1;

    TIM_CNT(TIM6_BASE) = 0;
    TIM_CR1(TIM6_BASE) = TIM_CR1_ARPE | TIM_CR1_CEN;
}

void board_dac_stop(board_t *b)
{
    (void)b;
    TIM_CR1(TIM6_BASE) = 0;
    DMA_CCR2 = 0;
    /* Without a trigger the DAC copies DHR to the output at once: drive 0 V. */
    DAC_CR = DAC_CR_EN1;
    DAC_DHR12R1 = 0;
}

void board_mux_select(board_t *b, board_mux_t path)
{
    (void)b;
    GPIO_BSRR(GPIOA_BASE) = path == BOARD_MUX_DAC ? (1u << 9) : (1u << (9 + 16));
}
