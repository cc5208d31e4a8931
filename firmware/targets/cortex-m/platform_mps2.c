/* QEMU's MPS2 boards (AN386 Cortex-M4, AN500 Cortex-M7): SysTick as the cycle
 * timer, ARM semihosting for output and exit. */
#include "platform.h"
#include "semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static uint32_t last_cvr;
static uint64_t ticks; /* unwrapped */

void plat_init(void)
{
    SYST_RVR = 0x00FFFFFFu; /* 24-bit down counter, full range */
    SYST_CVR = 0u;
    SYST_CSR = 0x5u;        /* enable, processor clock, no interrupt */
    last_cvr = SYST_CVR;
    ticks = 0u;
}

uint32_t plat_ticks(void)
{
    /* SysTick counts down and wraps every 2^24 ticks: unwrap (called far more often than that) */
    const uint32_t cvr = SYST_CVR & 0x00FFFFFFu;
    const uint32_t elapsed = (last_cvr - cvr) & 0x00FFFFFFu;
    last_cvr = cvr;
    ticks += elapsed;
    return (uint32_t)ticks;
}

int64_t plat_ns(void)
{
    (void)plat_ticks();
    return (int64_t)ticks * 40; /* SysTick on the 25 MHz clock */
}

void plat_puts(const char *s)
{
    semihost_puts(s);
}

void plat_exit(int code)
{
    semihost_exit(code);
}

int plat_diag_open(const char *path)
{
    return semihost_open_wb(path);
}

int plat_diag_write(int handle, const void *buf, uint32_t n)
{
    return semihost_write(handle, buf, n);
}

const char *plat_counter_name(void)
{
    return "systick"; /* 25 MHz in QEMU's MPS2 models: 40 instructions per tick under -icount shift=0 */
}

uint32_t plat_insns_per_tick(void)
{
    return PLAT_INSNS_PER_TICK;
}
