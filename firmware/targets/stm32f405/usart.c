#include "usart.h"

uint32_t usart_brr(uint32_t pclk_hz, uint32_t baud)
{
    uint32_t div16;
    if (baud == 0u || pclk_hz / baud < 16u) {
        return 0u; /* USARTDIV below 1 */
    }
    div16 = (pclk_hz + baud / 2u) / baud; /* 16 x USARTDIV: mantissa << 4 | fraction */
    return div16 > 0xFFFFu ? 0u : div16;
}

int usart_init(stm32_usart_t *u, uint32_t pclk_hz, uint32_t baud)
{
    const uint32_t brr = usart_brr(pclk_hz, baud);
    if (brr == 0u) {
        return -1;
    }
    u->CR1 = 0u;
    u->BRR = brr;
    u->CR2 = 0u;
    u->CR3 = 0u;
    u->CR1 = USART_CR1_UE_Msk | USART_CR1_TE_Msk | USART_CR1_RE_Msk;
    return 0;
}

int usart_getc(stm32_usart_t *u, uint8_t *c, uint32_t *overruns)
{
    const uint32_t sr = u->SR;
    if ((sr & USART_SR_ORE_Msk) != 0u) {
        ++*overruns; /* the SR read then the DR read below clear it (RM0090 30.6.1) */
    }
    if ((sr & (USART_SR_RXNE_Msk | USART_SR_ORE_Msk)) == 0u) {
        return 0;
    }
    *c = (uint8_t)(u->DR & 0xFFu);
    return (sr & USART_SR_RXNE_Msk) != 0u;
}

void usart_putc(stm32_usart_t *u, uint8_t c)
{
    while ((u->SR & USART_SR_TXE_Msk) == 0u) {
    }
    u->DR = c;
}
