/* QEMU's MPS2 boards (AN386 Cortex-M4, AN500 Cortex-M7): SysTick as the cycle
 * timer; the console, host file and exit over semihosting (../common/plat_semihost.c). */
#include "platform.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static uint32_t last_cvr;
static uint32_t ticks_hi;
static uint32_t ns_last;
static uint64_t ns_hi;

void plat_init(void)
{
    SYST_RVR = 0x00FFFFFFu; /* 24-bit down counter, full range */
    SYST_CVR = 0u;
    SYST_CSR = 0x5u;        /* enable, processor clock, no interrupt */
    last_cvr = SYST_CVR;
    ticks_hi = 0u;
}

uint32_t plat_ticks(void)
{
    /* SysTick counts down and wraps every 2^24 ticks: unwrap (called far more often than that) */
    const uint32_t cvr = SYST_CVR & 0x00FFFFFFu;
    const uint32_t elapsed = (last_cvr - cvr) & 0x00FFFFFFu;
    last_cvr = cvr;
    ticks_hi += elapsed;
    return ticks_hi;
}

int64_t plat_ns(void)
{
    /* 64 bits from the 32-bit count (it wraps every 171 s; this is called every cycle). plat_ticks stays
     * 32-bit: its tail is inside every measured window */
    const uint32_t t = plat_ticks();
    if (t < ns_last) {
        ns_hi += (uint64_t)1 << 32;
    }
    ns_last = t;
    return (int64_t)((ns_hi | t) * 40u); /* SysTick on the 25 MHz clock */
}

const char *plat_counter_name(void)
{
    return "systick"; /* 25 MHz in QEMU's MPS2 models: 40 instructions per tick under -icount shift=0 */
}

uint32_t plat_insns_per_tick(void)
{
    return PLAT_INSNS_PER_TICK;
}
