#include "board.h"

void gpio_af(stm32_gpio_t *g, uint32_t p, uint32_t af)
{
    g->MODER = (g->MODER & ~(3u << (2u * p))) | (2u << (2u * p));     /* alternate function */
    g->OSPEEDR |= 3u << (2u * p);                                       /* very high speed */
    g->PUPDR = (g->PUPDR & ~(3u << (2u * p))) | (1u << (2u * p));     /* pull-up */
    if (p < 8u) {
        g->AFRL = (g->AFRL & ~(0xFu << (4u * p))) | (af << (4u * p));
    } else {
        g->AFRH = (g->AFRH & ~(0xFu << (4u * (p - 8u)))) | (af << (4u * (p - 8u)));
    }
}
