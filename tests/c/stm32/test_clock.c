/* The STM32F405 port's clock tree (firmware/targets/stm32f405/clock.c) against
 * a register-level fake of the RCC and the flash interface: in every bounded
 * wait (hw_poll) the fake sets HSERDY after HSEON, PLLRDY after PLLON and SWS
 * to SW, unless the step is made to fail; it records the flash wait states at
 * the moment the system clock switches to the PLL. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "clock.h"

static stm32_rcc_t rcc;
static stm32_flash_t flash;
enum { OK, NO_HSE, NO_PLL, NO_SWITCH };
static int fail;
static uint32_t acr_at_switch, polls;
static int switched;

void hw_poll(void)
{
    ++polls;
    if ((rcc.CR & RCC_CR_HSEON_Msk) && fail != NO_HSE) rcc.CR |= RCC_CR_HSERDY_Msk;
    if ((rcc.CR & RCC_CR_PLLON_Msk) && (rcc.CR & RCC_CR_HSERDY_Msk) && fail != NO_PLL) rcc.CR |= RCC_CR_PLLRDY_Msk;
    if (fail != NO_SWITCH) {
        const uint32_t sw = rcc.CFGR & (RCC_CFGR_SW0_Msk | RCC_CFGR_SW1_Msk);
        const uint32_t sws = (rcc.CFGR >> RCC_CFGR_SWS0_Pos) & 3u;
        if (sw != sws) {
            rcc.CFGR = (rcc.CFGR & ~(RCC_CFGR_SWS0_Msk | RCC_CFGR_SWS1_Msk)) | (sw << RCC_CFGR_SWS0_Pos);
            if (sw == 2u) {
                acr_at_switch = flash.ACR;
                switched = 1;
            }
        }
    }
}

static int setup(void **state)
{
    (void)state;
    memset(&rcc, 0, sizeof rcc);
    memset(&flash, 0, sizeof flash);
    rcc.CR = 0x00000083u;       /* RM0090 6.3.1 reset value: HSION, HSIRDY, HSITRIM 16 */
    rcc.PLLCFGR = 0x24003010u;  /* reset value */
    fail = OK;
    polls = 0;
    switched = 0;
    return 0;
}

static void test_168_mhz_from_an_8_mhz_crystal(void **state)
{
    clock_info_t c;
    const uint32_t p = rcc.PLLCFGR;
    (void)state;
    (void)p;
    assert_int_equal(clock_init(&rcc, &flash, 8000000u, &c), CLOCK_OK);
    assert_int_equal(c.sysclk_hz, 168000000u);
    assert_int_equal(c.hclk_hz, 168000000u);
    assert_int_equal(c.pclk1_hz, 42000000u);
    assert_int_equal(c.pclk2_hz, 84000000u);
    assert_int_equal(c.tim_apb1_hz, 84000000u);
    /* PLLM 8, PLLN 336, PLLP /2 (field 0), PLLQ 7, source HSE */
    assert_int_equal(rcc.PLLCFGR & 0x3Fu, 8u);
    assert_int_equal((rcc.PLLCFGR >> 6) & 0x1FFu, 336u);
    assert_int_equal((rcc.PLLCFGR >> 16) & 3u, 0u);
    assert_int_equal((rcc.PLLCFGR >> 24) & 0xFu, 7u);
    assert_true(rcc.PLLCFGR & RCC_PLLCFGR_PLLSRC_Msk);
    /* AHB /1, APB1 /4 (0b101), APB2 /2 (0b100) */
    assert_int_equal((rcc.CFGR >> 4) & 0xFu, 0u);
    assert_int_equal((rcc.CFGR >> 10) & 7u, 5u);
    assert_int_equal((rcc.CFGR >> 13) & 7u, 4u);
    /* 5 wait states, prefetch and caches, before the clock went up */
    assert_true(switched);
    assert_int_equal(acr_at_switch & FLASH_ACR_LATENCY_Msk, 5u);
    assert_true(acr_at_switch & FLASH_ACR_PRFTEN_Msk);
    assert_true(acr_at_switch & FLASH_ACR_ICEN_Msk);
    assert_true(acr_at_switch & FLASH_ACR_DCEN_Msk);
}

static void test_other_crystals(void **state)
{
    clock_info_t c;
    (void)state;
    assert_int_equal(clock_init(&rcc, &flash, 25000000u, &c), CLOCK_OK); /* the Netduino Plus 2's */
    assert_int_equal(rcc.PLLCFGR & 0x3Fu, 25u);
    assert_int_equal(c.sysclk_hz, 168000000u);
    setup(NULL);
    assert_int_equal(clock_init(&rcc, &flash, 12500000u, &c), CLOCK_ERR_HSE_HZ);
    assert_int_equal(c.sysclk_hz, 16000000u);
    assert_false(rcc.CR & RCC_CR_HSEON_Msk);
    setup(NULL);
    assert_int_equal(clock_init(&rcc, &flash, 30000000u, &c), CLOCK_ERR_HSE_HZ);
}

static void test_a_step_that_never_comes_leaves_the_part_on_the_hsi(void **state)
{
    static const int fails[] = {NO_HSE, NO_PLL, NO_SWITCH};
    static const clock_status_t want[] = {CLOCK_ERR_HSE_TIMEOUT, CLOCK_ERR_PLL_TIMEOUT, CLOCK_ERR_SWITCH_TIMEOUT};
    int i;
    (void)state;
    for (i = 0; i < 3; ++i) {
        clock_info_t c;
        setup(NULL);
        fail = fails[i];
        assert_int_equal(clock_init(&rcc, &flash, 8000000u, &c), want[i]);
        assert_int_equal(c.status, want[i]);
        assert_int_equal(c.sysclk_hz, 16000000u);
        assert_int_equal(c.pclk1_hz, 16000000u);
        assert_int_equal(c.pclk2_hz, 16000000u);
        assert_int_equal(rcc.CFGR & (RCC_CFGR_SW0_Msk | RCC_CFGR_SW1_Msk), 0u);   /* HSI selected */
        assert_int_equal(rcc.CFGR & (RCC_CFGR_PPRE1_Msk | RCC_CFGR_PPRE2_Msk), 0u); /* prescalers back at 1 */
        assert_false(rcc.CR & (RCC_CR_PLLON_Msk | RCC_CR_HSEON_Msk));
        assert_true(polls <= 3u * CLOCK_WAIT_POLLS); /* bounded */
        assert_true(c.polls >= CLOCK_WAIT_POLLS);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_168_mhz_from_an_8_mhz_crystal, setup),
        cmocka_unit_test_setup(test_other_crystals, setup),
        cmocka_unit_test_setup(test_a_step_that_never_comes_leaves_the_part_on_the_hsi, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
