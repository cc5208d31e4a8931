/**
 * @file timers.h
 * @brief The cycle tick (TIM2, real-time mode) and the cycle counter: DWT->CYCCNT
 *        (core cycles, silicon) or, where the DWT does not count (QEMU models
 *        none: it reads 0), TIM5 at prescaler 1, which QEMU runs on 1 GHz of
 *        virtual time: one tick per instruction under -icount shift=0.
 */
#ifndef STM32_TIMERS_H
#define STM32_TIMERS_H
#include <stdint.h>

#include "hw.h"

typedef enum { COUNTER_DWT = 0, COUNTER_TIM5 = 1 } counter_src_t;

/** Start the cycle counter: the DWT if it counts, TIM5 otherwise. */
counter_src_t counter_init(void);
uint32_t counter_read(void);

/** TIM2 updating at rate_hz from its clock tim_hz (PSC to 1 MHz, ARR to the rate). 0, or -1 if not reachable. */
int tick_init(stm32_tim2_t *t, uint32_t tim_hz, uint32_t rate_hz);
/** 1 once per update of TIM2 (the flag cleared), 0 otherwise. */
int tick_due(stm32_tim2_t *t);
#endif
