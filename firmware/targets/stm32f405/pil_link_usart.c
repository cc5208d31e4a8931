/* The PIL links on the STM32F405: USART1 carries bus a, USART2 bus b (slcan text). */
#include "board.h"
#include "clock.h"
#include "pil_link.h"
#include "platform.h"
#include "usart.h"

static stm32_usart_t *const U[2] = {USART1, USART2};
static uint32_t overruns[2];

void link_init(void)
{
    const clock_info_t *c = board_clock();
    RCC->AHB1ENR |= RCC_AHB1ENR_GPIOAEN_Msk;
    RCC->APB2ENR |= RCC_APB2ENR_USART1EN_Msk;
    RCC->APB1ENR |= RCC_APB1ENR_USART2EN_Msk;
    gpio_af(GPIOA, 9u, 7u);
    gpio_af(GPIOA, 10u, 7u);
    gpio_af(GPIOA, 2u, 7u);
    gpio_af(GPIOA, 3u, 7u);
    /* QEMU ignores BRR; on a board a baud rate the clock cannot make is said, and 115200 taken */
    if (usart_init(USART1, c->pclk2_hz, LINK_BAUD) != 0 || usart_init(USART2, c->pclk1_hz, LINK_BAUD) != 0) {
        plat_puts("LINK_BAUD not reachable from this clock: 115200\n");
        (void)usart_init(USART1, c->pclk2_hz, 115200u);
        (void)usart_init(USART2, c->pclk1_hz, 115200u);
    }
}

int link_getc(int b, uint8_t *c)
{
    return usart_getc(U[b], c, &overruns[b]);
}

void link_putc(int b, uint8_t c)
{
    usart_putc(U[b], c);
}

void link_write(int b, const char *s, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        usart_putc(U[b], (uint8_t)s[i]);
    }
}
