/* The PIL links on MPS2: UART0 carries bus a, UART1 bus b. */
#include "pil_link.h"
#include "uart_cmsdk.h"

static const uint32_t UART_BASE[2] = {UART0_BASE, UART1_BASE};

void link_init(void)
{
    uart_init(UART0_BASE);
    uart_init(UART1_BASE);
}

int link_getc(int b, uint8_t *c)
{
    return uart_getc(UART_BASE[b], c);
}

void link_putc(int b, uint8_t c)
{
    uart_putc(UART_BASE[b], c);
}

void link_write(int b, const char *s, int n)
{
    uart_write(UART_BASE[b], s, n);
}
