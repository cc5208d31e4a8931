/**
 * @file uart_cmsdk.h
 * @brief The CMSDK APB UART of the MPS2 boards (AN386, AN500: UART0 at
 *        0x40004000, UART1 at 0x40005000), polled: the PIL image's two links.
 */
#ifndef UART_CMSDK_H
#define UART_CMSDK_H
#include <stdint.h>

#define UART0_BASE 0x40004000u
#define UART1_BASE 0x40005000u

void uart_init(uint32_t base);
/** 1 and *c if a byte has come, 0 otherwise (never waits). */
int uart_getc(uint32_t base, uint8_t *c);
/** Send one byte: waits while the transmit buffer is full. */
void uart_putc(uint32_t base, uint8_t c);
void uart_write(uint32_t base, const char *s, int n);
#endif
