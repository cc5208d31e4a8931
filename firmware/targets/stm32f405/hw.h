/**
 * @file hw.h
 * @brief What the STM32F405 drivers share: the register definitions generated
 *        from the part's SVD (build/svd/stm32f40x.h, never typed by hand),
 *        the Cortex-M4 core registers the SVD does not describe, and the poll
 *        hook of every bounded wait.
 *
 * Every wait on the hardware is bounded (a poll count, not a clock: the
 * clock may be the thing that is not running) and calls hw_poll() once per
 * pass. On the part it is an empty weak function; the register-level fakes of
 * tests/c/stm32 define it to play the hardware's side (INRQ -> INAK, ...).
 */
#ifndef STM32_HW_H
#define STM32_HW_H
#include <stdint.h>

#include "stm32f40x.h"

/* Cortex-M4 core registers (ARMv7-M Architecture Reference Manual, B3.2 and C1) */
#define CORE_REG(a) (*(volatile uint32_t *)(a))
#define SCB_CPACR CORE_REG(0xE000ED88u)
#define DEMCR CORE_REG(0xE000EDFCu)      /* bit 24 TRCENA */
#define DWT_CTRL CORE_REG(0xE0001000u)   /* bit 0 CYCCNTENA */
#define DWT_CYCCNT CORE_REG(0xE0001004u)

void hw_poll(void);
#endif
