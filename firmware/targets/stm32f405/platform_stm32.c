/* The platform layer on the STM32F405: the clock tree, the cycle counter
 * (DWT->CYCCNT, or TIM5 in QEMU), TIM2 as the 1 kHz tick, and the console:
 * semihosting in the QEMU builds (../common/plat_semihost.c), USART3 on a
 * board (CONSOLE_USART3, here). */
#include "board.h"
#include "clock.h"
#include "platform.h"
#include "timers.h"
#include "usart.h"

static clock_info_t clk;
static counter_src_t counter;
static uint32_t last;
static uint64_t count; /* unwrapped */

__attribute__((weak)) void hw_poll(void)
{
}

const clock_info_t *board_clock(void)
{
    return &clk;
}

void plat_init(void)
{
    (void)clock_init(RCC, FLASH, HSE_HZ, &clk);
    counter = counter_init();
    last = counter_read();
    count = 0u;
#ifdef CONSOLE_USART3
    RCC->AHB1ENR |= RCC_AHB1ENR_GPIOBEN_Msk;
    RCC->APB1ENR |= RCC_APB1ENR_USART3EN_Msk;
    gpio_af(GPIOB, 10u, 7u);
    gpio_af(GPIOB, 11u, 7u);
    (void)usart_init(USART3, clk.pclk1_hz, CONSOLE_BAUD);
#endif
    plat_puts("CLOCK ");
    plat_puts(clock_status_str(clk.status));
    plat_puts("\n");
    plat_put_kv("SYSCLK_HZ", clk.sysclk_hz);
}

uint32_t plat_ticks(void)
{
    const uint32_t now = counter_read();
    count += (uint32_t)(now - last);
    last = now;
    return (uint32_t)count;
}

int64_t plat_ns(void)
{
    (void)plat_ticks();
    if (counter == COUNTER_TIM5) {
        return (int64_t)count; /* QEMU: 1 GHz of virtual time */
    }
    return (int64_t)(count * 1000u / (clk.sysclk_hz / 1000000u)); /* core cycles */
}

const char *plat_counter_name(void)
{
    return counter == COUNTER_DWT ? "dwt" : "tim5";
}

uint32_t plat_insns_per_tick(void)
{
    return counter == COUNTER_TIM5 ? 1u : 0u;
}

int plat_tick_init(uint32_t rate_hz)
{
    RCC->APB1ENR |= RCC_APB1ENR_TIM2EN_Msk;
    return tick_init(TIM2, clk.tim_apb1_hz, rate_hz);
}

int plat_tick_due(void)
{
    return tick_due(TIM2);
}

#ifdef CONSOLE_USART3
void plat_puts(const char *s)
{
    while (*s != '\0') {
        if (*s == '\n') {
            usart_putc(USART3, '\r');
        }
        usart_putc(USART3, (uint8_t)*s++);
    }
}

void plat_exit(int code)
{
    plat_put_kv("EXIT", (uint32_t)code);
    for (;;) {
        __asm__ volatile("wfi");
    }
}

int plat_diag_open(const char *path)
{
    (void)path;
    return -1;
}

int plat_diag_write(int handle, const void *buf, uint32_t n)
{
    (void)handle;
    (void)buf;
    (void)n;
    return -1;
}
#endif
