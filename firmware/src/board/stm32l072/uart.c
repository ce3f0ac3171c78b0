/* USART2 on PA2/PA3 (AF4), 8N1, polled transmit, interrupt-driven receive
 * into a ring so that typing during a long configuration is not lost. */
#include "port.h"
#include "regs.h"

void stm32l072_uart_init(board_t *b, uint32_t baud)
{
    RCC_IOPENR |= RCC_IOPENR_GPIOA;
    RCC_APB1ENR |= RCC_APB1ENR_USART2;
    GPIO_AFRL(GPIOA_BASE) = (GPIO_AFRL(GPIOA_BASE) & ~((0xFu << 8) | (0xFu << 12))) | (AF4_USART2 << 8) |
                            (AF4_USART2 << 12);
    GPIO_PUPDR(GPIOA_BASE) = (GPIO_PUPDR(GPIOA_BASE) & ~(3u << 6)) | (1u << 6); /* RX pull-up */
    GPIO_MODER(GPIOA_BASE) =
        (GPIO_MODER(GPIOA_BASE) & ~((3u << 4) | (3u << 6))) | (GPIO_MODE_AF << 4) | (GPIO_MODE_AF << 6);
    USART_CR1(USART2_BASE) = 0;
    /* Oversampling by 16: BRR = f_ck / baud, rounded (32 MHz: 278, +0.08 %). */
    USART_BRR(USART2_BASE) = (b->clock_hz + baud / 2u) / baud;
    USART_CR1(USART2_BASE) = USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE | USART_CR1_UE;
    NVIC_ISER = 1u << USART2_IRQN;
}

void USART2_IRQHandler(void);
void USART2_IRQHandler(void)
{
    board_t *b = &stm32l072_board;
    uint32_t isr = USART_ISR(USART2_BASE);

    if (isr & USART_ISR_RXNE) {
        uint8_t c = (uint8_t)USART_RDR(USART2_BASE);
        uint32_t head = b->rx_head;

        if (head - b->rx_tail < UART_RX_RING) {
            b->rx[head % UART_RX_RING] = c;
            b->rx_head = head + 1u;
        } else {
            b->rx_overruns++;
        }
    }
    if (isr & USART_ISR_ORE) {
        USART_ICR(USART2_BASE) = USART_ICR_ALL;
        b->rx_overruns++;
    }
}

void board_uart_write(board_t *b, const char *data, size_t len)
{
    size_t i;

    (void)b;
    for (i = 0; i < len; i++) {
        while ((USART_ISR(USART2_BASE) & USART_ISR_TXE) == 0) {
        }
        USART_TDR(USART2_BASE) = (uint8_t)data[i];
    }
}

int board_uart_read(board_t *b)
{
    uint32_t tail = b->rx_tail;
    int c;

    if (tail == b->rx_head) {
        return -1;
    }
    c = b->rx[tail % UART_RX_RING];
    b->rx_tail = tail + 1u;
    return c;
}
