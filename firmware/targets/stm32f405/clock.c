#include "clock.h"

#define HSI_HZ 16000000u
#define PLLN 336u
#define PLLP 2u
#define PLLQ 7u
#define FLASH_LATENCY 5u

/* wait until (reg & mask) == want, at most CLOCK_WAIT_POLLS passes; 1 if it came */
static int wait_bits(volatile uint32_t *reg, uint32_t mask, uint32_t want, uint32_t *polls)
{
    uint32_t n;
    for (n = 0; n < CLOCK_WAIT_POLLS; ++n) {
        if ((*reg & mask) == want) {
            *polls += n;
            return 1;
        }
        hw_poll();
    }
    *polls += n;
    return 0;
}

static clock_status_t on_hsi(stm32_rcc_t *rcc, clock_info_t *o, clock_status_t why)
{
    rcc->CFGR &= ~(RCC_CFGR_SW0_Msk | RCC_CFGR_SW1_Msk | RCC_CFGR_HPRE_Msk | RCC_CFGR_PPRE1_Msk | RCC_CFGR_PPRE2_Msk);
    rcc->CR &= ~(RCC_CR_PLLON_Msk | RCC_CR_HSEON_Msk);
    o->sysclk_hz = o->hclk_hz = o->pclk1_hz = o->pclk2_hz = o->tim_apb1_hz = HSI_HZ;
    o->status = why;
    return why;
}

clock_status_t clock_init(stm32_rcc_t *rcc, stm32_flash_t *flash, uint32_t hse_hz, clock_info_t *o)
{
    const uint32_t pllm = hse_hz / 1000000u;
    o->polls = 0u;
    if (pllm < 4u || pllm > 26u || pllm * 1000000u != hse_hz) {
        return on_hsi(rcc, o, CLOCK_ERR_HSE_HZ);
    }
    rcc->CR |= RCC_CR_HSEON_Msk;
    if (!wait_bits(&rcc->CR, RCC_CR_HSERDY_Msk, RCC_CR_HSERDY_Msk, &o->polls)) {
        return on_hsi(rcc, o, CLOCK_ERR_HSE_TIMEOUT);
    }
    /* the regulator: PWR_CR.VOS resets to scale 1 on the F405/F407 (RM0090 5.4.1), which 168 MHz needs;
     * nothing to write (the SVD of cmsis-svd 0.4 does not even list the field) */
    /* the wait states before the clock goes up (RM0090 3.5.1) */
    flash->ACR = (FLASH_LATENCY << FLASH_ACR_LATENCY_Pos) | FLASH_ACR_PRFTEN_Msk | FLASH_ACR_ICEN_Msk | FLASH_ACR_DCEN_Msk;
    /* AHB /1 (HPRE 0), APB1 /4 (PPRE1 0b101), APB2 /2 (PPRE2 0b100) */
    rcc->CFGR = (rcc->CFGR & ~(RCC_CFGR_HPRE_Msk | RCC_CFGR_PPRE1_Msk | RCC_CFGR_PPRE2_Msk)) |
                (5u << RCC_CFGR_PPRE1_Pos) | (4u << RCC_CFGR_PPRE2_Pos);
    rcc->PLLCFGR = (pllm << RCC_PLLCFGR_PLLM0_Pos) | (PLLN << RCC_PLLCFGR_PLLN0_Pos) |
                   ((PLLP / 2u - 1u) << RCC_PLLCFGR_PLLP0_Pos) | RCC_PLLCFGR_PLLSRC_Msk | (PLLQ << RCC_PLLCFGR_PLLQ0_Pos);
    rcc->CR |= RCC_CR_PLLON_Msk;
    if (!wait_bits(&rcc->CR, RCC_CR_PLLRDY_Msk, RCC_CR_PLLRDY_Msk, &o->polls)) {
        return on_hsi(rcc, o, CLOCK_ERR_PLL_TIMEOUT);
    }
    rcc->CFGR = (rcc->CFGR & ~(RCC_CFGR_SW0_Msk | RCC_CFGR_SW1_Msk)) | (2u << RCC_CFGR_SW0_Pos);
    if (!wait_bits(&rcc->CFGR, RCC_CFGR_SWS0_Msk | RCC_CFGR_SWS1_Msk, 2u << RCC_CFGR_SWS0_Pos, &o->polls)) {
        return on_hsi(rcc, o, CLOCK_ERR_SWITCH_TIMEOUT);
    }
    o->sysclk_hz = o->hclk_hz = (hse_hz / pllm) * PLLN / PLLP;
    o->pclk1_hz = o->hclk_hz / 4u;
    o->pclk2_hz = o->hclk_hz / 2u;
    o->tim_apb1_hz = 2u * o->pclk1_hz;
    o->status = CLOCK_OK;
    return CLOCK_OK;
}

const char *clock_status_str(clock_status_t s)
{
    switch (s) {
    case CLOCK_OK: return "pll-hse";
    case CLOCK_ERR_HSE_TIMEOUT: return "hse-timeout";
    case CLOCK_ERR_PLL_TIMEOUT: return "pll-timeout";
    case CLOCK_ERR_SWITCH_TIMEOUT: return "switch-timeout";
    case CLOCK_ERR_HSE_HZ: return "bad-hse-hz";
    }
    return "?";
}
