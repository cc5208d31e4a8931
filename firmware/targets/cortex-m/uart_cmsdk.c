/* CMSDK APB UART: DATA 0x00, STATE 0x04 (bit 0 TX full, bit 1 RX full), CTRL 0x08 (bit 0 TX enable,
 * bit 1 RX enable), BAUDDIV 0x10 (>= 16; QEMU 7.2 ignores it). */
#include "uart_cmsdk.h"

#define REG(base, off) (*(volatile uint32_t *)((base) + (off)))
#define DATA 0x00u
#define STATE 0x04u
#define CTRL 0x08u
#define BAUDDIV 0x10u

void uart_init(uint32_t base)
{
    REG(base, BAUDDIV) = 16u;
    REG(base, CTRL) = 0x3u;
}

int uart_getc(uint32_t base, uint8_t *c)
{
    if ((REG(base, STATE) & 0x2u) == 0u) {
        return 0;
    }
    *c = (uint8_t)REG(base, DATA);
    return 1;
}

void uart_putc(uint32_t base, uint8_t c)
{
    while ((REG(base, STATE) & 0x1u) != 0u) {
    }
    REG(base, DATA) = c;
}

void uart_write(uint32_t base, const char *s, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        uart_putc(base, (uint8_t)s[i]);
    }
}
