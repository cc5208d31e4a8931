/**
 * @file usart.h
 * @brief Polled USART (RM0090 section 30), 8N1, oversampling by 16.
 *        QEMU's model ignores BRR and passes a byte per pass of its main loop.
 */
#ifndef STM32_USART_H
#define STM32_USART_H
#include <stdint.h>

#include "hw.h"

/** BRR for pclk_hz and baud (USARTDIV = pclk / (16 baud), 4 fraction bits, rounded); 0 when out of range. */
uint32_t usart_brr(uint32_t pclk_hz, uint32_t baud);
/** Enable: 8N1, TX and RX; BRR as above. 0, or -1 when the baud rate cannot be made from pclk_hz. */
int usart_init(stm32_usart_t *u, uint32_t pclk_hz, uint32_t baud);
/** 1 and *c if a byte has come (an overrun is counted in *overruns and cleared), 0 otherwise. */
int usart_getc(stm32_usart_t *u, uint8_t *c, uint32_t *overruns);
/** Waits while the transmit register is full. */
void usart_putc(stm32_usart_t *u, uint8_t c);
#endif
