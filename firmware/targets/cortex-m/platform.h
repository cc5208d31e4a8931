/**
 * @file platform.h
 * @brief The few services the controller's target programs need. A port to a
 *        board (an STM32 with FDCAN, say) is a new folder that implements
 *        these; nothing in firmware/src changes.
 *
 *   plat_init()       clocks, FPU (done in startup), the cycle timer
 *   plat_ticks()      a free-running up-count of the cycle timer
 *   plat_puts(s)      text output (semihosting here; a UART on a board)
 *   plat_exit(code)   end of the program (semihosting here; a reset loop on a board)
 *   plat_stack_paint(), plat_stack_used()  the stack's high-water mark
 */
#ifndef PLATFORM_H
#define PLATFORM_H
#include <stdint.h>

void plat_init(void);
uint32_t plat_ticks(void);
void plat_puts(const char *s);
void plat_exit(int code);
/** v in decimal at p; returns the end (no NUL). */
char *plat_fmt_dec(char *p, uint32_t v);
/** One line "KEY value\n" through plat_puts. */
void plat_put_kv(const char *key, uint32_t v);
/** Fill the free stack with a pattern (call first in main) ... */
void plat_stack_paint(void);
/** ... and the high-water mark since [bytes]. */
uint32_t plat_stack_used(void);
/** Instructions per timer tick on this board under QEMU -icount shift=0 (SysTick on the 25 MHz clock: 40). */
#define PLAT_INSNS_PER_TICK 40u
#endif
