/* Clock tree (HSI16 -> PLL x6 /3 = 32 MHz, core range 1, one flash wait
 * state; RM0367 RCC/PWR/FLASH chapters) and the 1 ms SysTick. */
#include "port.h"
#include "regs.h"

#define MSI_DEFAULT_HZ 2097152u
#define WAIT_LIMIT 100000u

static int wait_set(volatile uint32_t *reg, uint32_t mask, uint32_t value)
{
    uint32_t n;

    for (n = 0; n < WAIT_LIMIT; n++) {
        if ((*reg & mask) == value) {
            return 1;
        }
    }
    return 0;
}

uint32_t stm32l072_clock_init(void)
{
    /* Range 1 before raising the clock; flash latency before switching. */
    RCC_APB1ENR |= RCC_APB1ENR_PWR;
    PWR_CR = (PWR_CR & ~PWR_CR_VOS_MASK) | PWR_CR_VOS_RANGE1;
    if (!wait_set(&PWR_CSR, PWR_CSR_VOSF, 0)) {
        return MSI_DEFAULT_HZ;
    }
    FLASH_ACR |= FLASH_ACR_LATENCY | FLASH_ACR_PRFTEN;
    if (!wait_set(&FLASH_ACR, FLASH_ACR_LATENCY, FLASH_ACR_LATENCY)) {
        return MSI_DEFAULT_HZ;
    }
    RCC_CR |= RCC_CR_HSI16ON;
    if (!wait_set(&RCC_CR, RCC_CR_HSI16RDYF, RCC_CR_HSI16RDYF)) {
        return MSI_DEFAULT_HZ;
    }
    RCC_CFGR = (RCC_CFGR & ~(RCC_CFGR_PLLSRC_MASK | RCC_CFGR_PLLMUL_MASK | RCC_CFGR_PLLDIV_MASK |
                             RCC_CFGR_HPRE_MASK | RCC_CFGR_PPRE1_MASK | RCC_CFGR_PPRE2_MASK)) |
               RCC_CFGR_PLLSRC_HSI16 | RCC_CFGR_PLLMUL_6 | RCC_CFGR_PLLDIV_3;
    RCC_CR |= RCC_CR_PLLON;
    if (!wait_set(&RCC_CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY)) {
        return MSI_DEFAULT_HZ; /* still on MSI: slower, but every frequency is computed from the real clock */
    }
    RCC_CFGR = (RCC_CFGR & ~RCC_CFGR_SW_MASK) | RCC_CFGR_SW_PLL;
    if (!wait_set(&RCC_CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL)) {
        return MSI_DEFAULT_HZ;
    }
    return 32000000u;
}

void stm32l072_tick_init(board_t *b)
{
    SYST_RVR = b->clock_hz / 1000u - 1u;
    SYST_CVR = 0;
    SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_TICKINT | SYST_CSR_ENABLE;
}

void SysTick_Handler(void);
void SysTick_Handler(void) { stm32l072_board.tick_ms++; }

uint32_t board_clock_hz(const board_t *b) { return b->clock_hz; }

uint32_t board_tick_ms(const board_t *b) { return b->tick_ms; }

void board_idle(board_t *b)
{
    (void)b;
    /* SysTick or USART2 wakes the core within a millisecond. */
    __asm volatile("wfi");
}
