#include "timers.h"

static counter_src_t src;

counter_src_t counter_init(void)
{
    volatile int i;
    DEMCR |= 1u << 24; /* TRCENA */
    DWT_CYCCNT = 0u;
    DWT_CTRL |= 1u;    /* CYCCNTENA */
    for (i = 0; i < 16; ++i) {
    }
    if (DWT_CYCCNT != 0u) {
        src = COUNTER_DWT;
        return src;
    }
    RCC->APB1ENR |= RCC_APB1ENR_TIM5EN_Msk;
    TIM5->CR1 = 0u;
    TIM5->PSC = 0u;
    TIM5->ARR = 0xFFFFFFFFu;
    TIM5->EGR = TIM5_EGR_UG_Msk;
    TIM5->CR1 = TIM5_CR1_CEN_Msk;
    src = COUNTER_TIM5;
    return src;
}

uint32_t counter_read(void)
{
    return src == COUNTER_DWT ? DWT_CYCCNT : TIM5->CNT;
}

int tick_init(stm32_tim2_t *t, uint32_t tim_hz, uint32_t rate_hz)
{
    const uint32_t psc = tim_hz / 1000000u;
    if (psc == 0u || psc * 1000000u != tim_hz || rate_hz == 0u || 1000000u % rate_hz != 0u) {
        return -1;
    }
    t->CR1 = 0u;
    t->PSC = psc - 1u;                 /* 1 MHz */
    t->ARR = 1000000u / rate_hz - 1u;  /* rate_hz updates */
    t->EGR = TIM2_EGR_UG_Msk;          /* load PSC now */
    t->SR = 0u;
    /* the update interrupt enabled in the timer but not in the NVIC: polled, never taken. The part sets UIF
     * without UIE; QEMU's model (stm32f2xx_timer) only with it, so it is set for both */
    t->DIER = TIM2_DIER_UIE_Msk;
    t->CR1 = TIM2_CR1_CEN_Msk;
    return 0;
}

int tick_due(stm32_tim2_t *t)
{
    if ((t->SR & TIM2_SR_UIF_Msk) == 0u) {
        return 0;
    }
    t->SR = ~TIM2_SR_UIF_Msk; /* rc_w0: write 0 to clear, 1 leaves the others */
    return 1;
}
