/**
 * @file platform.h
 * @brief The few services the controller's target programs need. A port to a
 *        board is a folder that implements these (cortex-m/: QEMU's MPS2
 *        boards; stm32f405/: the STM32F405); nothing in firmware/src changes.
 *
 *   plat_init()       clocks, FPU (done in startup), the cycle counter
 *   plat_ticks()      a free-running up-count of the cycle counter (low 32 bits)
 *   plat_ns()         the same count in nanoseconds, 64 bits
 *   plat_puts(s)      text output (semihosting in QEMU; a UART on a board)
 *   plat_exit(code)   end of the program (semihosting in QEMU; a halt loop on a board)
 *   plat_diag_open(), plat_diag_write()  a binary host file for the PIL image's
 *                     diagnostics (semihosting; -1 where there is none)
 *   plat_counter_name(), plat_insns_per_tick()  what plat_ticks counts
 *   plat_stack_paint(), plat_stack_used()  the stack's high-water mark (plat_common.c)
 */
#ifndef PLATFORM_H
#define PLATFORM_H
#include <stdint.h>

void plat_init(void);
uint32_t plat_ticks(void);
int64_t plat_ns(void);
void plat_puts(const char *s);
void plat_exit(int code);
int plat_diag_open(const char *path);
/** 0 when all n bytes were written. */
int plat_diag_write(int handle, const void *buf, uint32_t n);
/** "systick", "tim5" (QEMU: 1 GHz of virtual time), "dwt" (core cycles on silicon). */
const char *plat_counter_name(void);
/** Instructions per tick under QEMU -icount shift=0 (0: the counter counts core cycles, not instructions). */
uint32_t plat_insns_per_tick(void);
/** The cycle tick of real-time mode (PIL_TICK; the STM32F405's TIM2): 0, or -1 when the rate cannot be made. */
int plat_tick_init(uint32_t rate_hz);
/** 1 once per tick. */
int plat_tick_due(void);
/** v in decimal at p; returns the end (no NUL). */
char *plat_fmt_dec(char *p, uint32_t v);
/** One line "KEY value\n" through plat_puts. */
void plat_put_kv(const char *key, uint32_t v);
/** Fill the free stack with a pattern (call first in main) ... */
void plat_stack_paint(void);
/** ... and the high-water mark since [bytes]. */
uint32_t plat_stack_used(void);
/** MPS2: instructions per SysTick tick under QEMU -icount shift=0 (SysTick on the 25 MHz clock: 40). */
#define PLAT_INSNS_PER_TICK 40u
#endif
