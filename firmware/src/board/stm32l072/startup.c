/*
 * Reset handler and vector table of the STM32L072CZ (Cortex-M0+: 16 system
 * exceptions, 32 interrupts, RM0367 table "Vector table"). Only the handlers
 * this image uses are implemented; every other vector traps in a loop.
 */
#include <stdint.h>

#include "port.h"

typedef void (*vector_t)(void);

/* Linker script symbols. */
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;

int main(void);
void Reset_Handler(void);
void Default_Handler(void);
void HardFault_Handler(void);

/* Overridable by the files that use them. */
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));
void USART2_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));

void Reset_Handler(void)
{
    uint32_t *src = &_sidata;
    uint32_t *dst;

    for (dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0;
    }
    (void)main();
    for (;;) {
    }
}

void Default_Handler(void)
{
    for (;;) {
    }
}

/* Separate from Default_Handler so a debugger shows which one fired. */
void HardFault_Handler(void)
{
    for (;;) {
    }
}

/* The initial stack pointer is data, the rest are handlers: a struct keeps
 * both without casting between object and function pointers. */
typedef struct {
    uint32_t *initial_sp;
    vector_t vectors[15 + 32];
} vector_table_t;

__attribute__((section(".isr_vector"), used)) const vector_table_t vector_table = {
    &_estack,
    {
        Reset_Handler, NMI_Handler, HardFault_Handler, 0, 0, 0, 0, 0, 0, 0, SVC_Handler, 0, 0, PendSV_Handler,
        SysTick_Handler,
        /* IRQ 0..31: WWDG, PVD, RTC, FLASH, RCC_CRS, EXTI0_1, EXTI2_3, EXTI4_15, TSC, DMA1_CH1, DMA1_CH2_3,
         * DMA1_CH4_7, ADC_COMP, LPTIM1, USART4_5, TIM2, TIM3, TIM6_DAC, TIM7, -, TIM21, I2C3, TIM22, I2C1,
         * I2C2, SPI1, SPI2, USART1, USART2 (28), LPUART1_RNG, LCD, USB */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, 0, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, USART2_IRQHandler, Default_Handler, Default_Handler,
        Default_Handler,
    },
};
