/*
 * The few STM32L072 registers this port touches, written out by hand from
 * RM0367 (STM32L0x2 reference manual: memory map, RCC, PWR, FLASH, GPIO,
 * TIM21, TIM6, DAC, DMA, USART, ADC chapters) and, for the factory
 * calibration addresses, from the STM32L072xx datasheet (DS10182). Core
 * registers (SysTick, NVIC) are the ARMv6-M architecture's. No vendor
 * header is used.
 */
#ifndef STM32L072_REGS_H
#define STM32L072_REGS_H

#include <stdint.h>

#define REG32(addr) (*(volatile uint32_t *)(uintptr_t)(addr))
#define REG16_RO(addr) (*(const volatile uint16_t *)(uintptr_t)(addr))

/* ---- memory map (RM0367 section 2.2.2) ---- */
#define TIM6_BASE 0x40001000u
#define USART2_BASE 0x40004400u
#define PWR_BASE 0x40007000u
#define DAC_BASE 0x40007400u
#define TIM21_BASE 0x40010800u
#define ADC_BASE 0x40012400u
#define DMA1_BASE 0x40020000u
#define RCC_BASE 0x40021000u
#define FLASH_BASE 0x40022000u
#define GPIOA_BASE 0x50000000u
#define GPIOB_BASE 0x50000400u

/* ---- RCC ---- */
#define RCC_CR REG32(RCC_BASE + 0x00u)
#define RCC_CR_HSI16ON (1u << 0)
#define RCC_CR_HSI16RDYF (1u << 2)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)
#define RCC_CFGR REG32(RCC_BASE + 0x0Cu)
#define RCC_CFGR_SW_MASK (3u << 0)
#define RCC_CFGR_SW_PLL (3u << 0)
#define RCC_CFGR_SWS_MASK (3u << 2)
#define RCC_CFGR_SWS_PLL (3u << 2)
#define RCC_CFGR_HPRE_MASK (0xFu << 4)
#define RCC_CFGR_PPRE1_MASK (7u << 8)
#define RCC_CFGR_PPRE2_MASK (7u << 11)
#define RCC_CFGR_PLLSRC_HSI16 (0u << 16)
#define RCC_CFGR_PLLSRC_MASK (1u << 16)
#define RCC_CFGR_PLLMUL_MASK (0xFu << 18)
#define RCC_CFGR_PLLMUL_6 (2u << 18)
#define RCC_CFGR_PLLDIV_MASK (3u << 22)
#define RCC_CFGR_PLLDIV_3 (2u << 22)
#define RCC_IOPENR REG32(RCC_BASE + 0x2Cu)
#define RCC_IOPENR_GPIOA (1u << 0)
#define RCC_IOPENR_GPIOB (1u << 1)
#define RCC_AHBENR REG32(RCC_BASE + 0x30u)
#define RCC_AHBENR_DMA1 (1u << 0)
#define RCC_APB2ENR REG32(RCC_BASE + 0x34u)
#define RCC_APB2ENR_TIM21 (1u << 2)
#define RCC_APB2ENR_ADC (1u << 9)
#define RCC_APB1ENR REG32(RCC_BASE + 0x38u)
#define RCC_APB1ENR_TIM6 (1u << 4)
#define RCC_APB1ENR_USART2 (1u << 17)
#define RCC_APB1ENR_PWR (1u << 28)
#define RCC_APB1ENR_DAC (1u << 29)

/* ---- PWR: core voltage range 1 (1.8 V) is required for 32 MHz ---- */
#define PWR_CR REG32(PWR_BASE + 0x00u)
#define PWR_CR_VOS_MASK (3u << 11)
#define PWR_CR_VOS_RANGE1 (1u << 11)
#define PWR_CSR REG32(PWR_BASE + 0x04u)
#define PWR_CSR_VOSF (1u << 4)

/* ---- FLASH: one wait state above 16 MHz in range 1 ---- */
#define FLASH_ACR REG32(FLASH_BASE + 0x00u)
#define FLASH_ACR_LATENCY (1u << 0)
#define FLASH_ACR_PRFTEN (1u << 1)

/* ---- GPIO ---- */
#define GPIO_MODER(base) REG32((base) + 0x00u)
#define GPIO_OTYPER(base) REG32((base) + 0x04u)
#define GPIO_OSPEEDR(base) REG32((base) + 0x08u)
#define GPIO_PUPDR(base) REG32((base) + 0x0Cu)
#define GPIO_BSRR(base) REG32((base) + 0x18u)
#define GPIO_AFRL(base) REG32((base) + 0x20u)
#define GPIO_AFRH(base) REG32((base) + 0x24u)
#define GPIO_MODE_INPUT 0u
#define GPIO_MODE_OUTPUT 1u
#define GPIO_MODE_AF 2u
#define GPIO_MODE_ANALOG 3u
#define AF4_USART2 4u /* PA2 TX, PA3 RX */
#define AF6_TIM21 6u  /* PB14 = TIM21_CH2 */

/* ---- TIM21 (PWM) and TIM6 (DAC sample clock), general-purpose timer layout ---- */
#define TIM_CR1(base) REG32((base) + 0x00u)
#define TIM_CR1_CEN (1u << 0)
#define TIM_CR1_ARPE (1u << 7)
#define TIM_CR2(base) REG32((base) + 0x04u)
#define TIM_CR2_MMS_UPDATE (2u << 4)
#define TIM_EGR(base) REG32((base) + 0x14u)
#define TIM_EGR_UG (1u << 0)
#define TIM_CCMR1(base) REG32((base) + 0x18u)
#define TIM_CCMR1_OC2PE (1u << 11)
#define TIM_CCMR1_OC2M_MASK (7u << 12)
#define TIM_CCMR1_OC2M_FORCE_LOW (4u << 12)
#define TIM_CCMR1_OC2M_PWM1 (6u << 12)
#define TIM_CCER(base) REG32((base) + 0x20u)
#define TIM_CCER_CC2E (1u << 4)
#define TIM_CNT(base) REG32((base) + 0x24u)
#define TIM_PSC(base) REG32((base) + 0x28u)
#define TIM_ARR(base) REG32((base) + 0x2Cu)
#define TIM_CCR2(base) REG32((base) + 0x38u)

/* ---- DAC channel 1 (PA4) ---- */
#define DAC_CR REG32(DAC_BASE + 0x00u)
#define DAC_CR_EN1 (1u << 0)
#define DAC_CR_TEN1 (1u << 2)
#define DAC_CR_TSEL1_TIM6 (0u << 3)
#define DAC_CR_DMAEN1 (1u << 12)
#define DAC_DHR12R1_ADDR (DAC_BASE + 0x08u)
#define DAC_DHR12R1 REG32(DAC_DHR12R1_ADDR)
#define DAC_SR REG32(DAC_BASE + 0x34u)
#define DAC_SR_DMAUDR1 (1u << 13)

/* ---- DMA1 channel 2 (request 9: DAC channel 1 / TIM6_UP) ---- */
#define DMA_CCR2 REG32(DMA1_BASE + 0x1Cu)
#define DMA_CNDTR2 REG32(DMA1_BASE + 0x20u)
#define DMA_CPAR2 REG32(DMA1_BASE + 0x24u)
#define DMA_CMAR2 REG32(DMA1_BASE + 0x28u)
#define DMA_CSELR REG32(DMA1_BASE + 0xA8u)
#define DMA_CSELR_C2S_MASK (0xFu << 4)
#define DMA_CSELR_C2S_DAC1 (9u << 4)
#define DMA_CCR_EN (1u << 0)
#define DMA_CCR_DIR_M2P (1u << 4)
#define DMA_CCR_CIRC (1u << 5)
#define DMA_CCR_MINC (1u << 7)
#define DMA_CCR_PSIZE_32 (2u << 8)
#define DMA_CCR_MSIZE_16 (1u << 10)
#define DMA_CCR_PL_HIGH (2u << 12)

/* ---- USART2 (ST-LINK virtual COM port on the B-L072Z-LRWAN1) ---- */
#define USART_CR1(base) REG32((base) + 0x00u)
#define USART_CR1_UE (1u << 0)
#define USART_CR1_RE (1u << 2)
#define USART_CR1_TE (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_BRR(base) REG32((base) + 0x0Cu)
#define USART_ISR(base) REG32((base) + 0x1Cu)
#define USART_ISR_ORE (1u << 3)
#define USART_ISR_RXNE (1u << 5)
#define USART_ISR_TC (1u << 6)
#define USART_ISR_TXE (1u << 7)
#define USART_ICR(base) REG32((base) + 0x20u)
#define USART_ICR_ALL 0x0000000Fu /* PE, FE, NF, ORE */
#define USART_RDR(base) REG32((base) + 0x24u)
#define USART_TDR(base) REG32((base) + 0x28u)
#define USART2_IRQN 28u

/* ---- ADC (VREFINT = channel 17, temperature sensor = channel 18) ---- */
#define ADC_ISR REG32(ADC_BASE + 0x00u)
#define ADC_ISR_ADRDY (1u << 0)
#define ADC_ISR_EOC (1u << 2)
#define ADC_ISR_EOCAL (1u << 11)
#define ADC_CR REG32(ADC_BASE + 0x08u)
#define ADC_CR_ADEN (1u << 0)
#define ADC_CR_ADSTART (1u << 2)
#define ADC_CR_ADVREGEN (1u << 28)
#define ADC_CR_ADCAL (1u << 31)
#define ADC_CFGR2 REG32(ADC_BASE + 0x10u)
#define ADC_CFGR2_CKMODE_PCLK_DIV4 (2u << 30)
#define ADC_SMPR REG32(ADC_BASE + 0x14u)
#define ADC_SMPR_160_5 7u
#define ADC_CHSELR REG32(ADC_BASE + 0x28u)
#define ADC_DR REG32(ADC_BASE + 0x40u)
#define ADC_CCR REG32(ADC_BASE + 0x308u)
#define ADC_CCR_VREFEN (1u << 22)
#define ADC_CCR_TSEN (1u << 23)
#define ADC_CH_VREFINT 17u
#define ADC_CH_TEMP 18u

/* Factory calibration (DS10182): raw 12-bit readings at VDDA = 3.0 V;
 * TS_CAL1 at 30 degC, TS_CAL2 at 130 degC. */
#define VREFINT_CAL REG16_RO(0x1FF80078u)
#define TS_CAL1 REG16_RO(0x1FF8007Au)
#define TS_CAL2 REG16_RO(0x1FF8007Eu)
#define CAL_VDDA_MV 3000u
#define TS_CAL1_C 30
#define TS_CAL2_C 130

/* ---- Cortex-M0+ core (ARMv6-M) ---- */
#define SYST_CSR REG32(0xE000E010u)
#define SYST_RVR REG32(0xE000E014u)
#define SYST_CVR REG32(0xE000E018u)
#define SYST_CSR_ENABLE (1u << 0)
#define SYST_CSR_TICKINT (1u << 1)
#define SYST_CSR_CLKSOURCE (1u << 2)
#define NVIC_ISER REG32(0xE000E100u)

#endif
