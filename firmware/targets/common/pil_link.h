/**
 * @file pil_link.h
 * @brief The PIL image's two byte links, one per CAN bus of the DBC (slcan
 *        text): the CMSDK UARTs on MPS2, USART1 and USART2 on the STM32F405.
 *        Polled; getc never waits, putc waits while the transmitter is busy.
 */
#ifndef PIL_LINK_H
#define PIL_LINK_H
#include <stdint.h>

void link_init(void);
/** 1 and *c if a byte has come on bus b (0: a, 1: b), 0 otherwise. */
int link_getc(int b, uint8_t *c);
void link_putc(int b, uint8_t c);
void link_write(int b, const char *s, int n);
/* PIL_LINK_CAN (the STM32F405's bxCAN, board builds): frames, not text */
/** 1 and the oldest received frame of bus b, 0 if none. */
int link_recv_frame(int b, uint32_t *id, uint8_t d[8], int *dlc);
/** 0 when queued; < 0 when the controller's mailboxes are full (the frame is lost and counted). */
int link_send_frame(int b, uint32_t id, const uint8_t d[8]);
#endif
