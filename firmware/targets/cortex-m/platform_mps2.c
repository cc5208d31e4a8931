/* QEMU's MPS2 boards (AN386 Cortex-M4, AN500 Cortex-M7): SysTick as the cycle
 * timer, ARM semihosting for output and exit. */
#include "platform.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static uint32_t last_cvr;
static uint32_t ticks_hi;

static int semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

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

void plat_puts(const char *s)
{
    (void)semihost(0x04, s); /* SYS_WRITE0 */
}

void plat_exit(int code)
{
    /* SYS_EXIT: ADP_Stopped_ApplicationExit (QEMU exits 0) or RunTimeErrorUnknown (exits 1) */
    (void)semihost(0x18, (const void *)(code == 0 ? 0x20026u : 0x20023u));
    for (;;) {
    }
}

extern uint32_t _stack_bottom, _estack;

void plat_stack_paint(void)
{
    volatile uint32_t *w = &_stack_bottom;
    uint32_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    while ((uint32_t)w < sp - 256u) {
        *w++ = 0xA5A5A5A5u;
    }
}

uint32_t plat_stack_used(void)
{
    const uint32_t *w = &_stack_bottom;
    while (w < &_estack && *w == 0xA5A5A5A5u) {
        ++w;
    }
    return (uint32_t)((uintptr_t)&_estack - (uintptr_t)w);
}

char *plat_fmt_dec(char *p, uint32_t v)
{
    char tmp[12];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    while (n > 0) {
        *p++ = tmp[--n];
    }
    return p;
}

void plat_put_kv(const char *key, uint32_t v)
{
    char line[64], *p = line;
    while (*key != '\0' && p < line + 40) {
        *p++ = *key++;
    }
    *p++ = ' ';
    p = plat_fmt_dec(p, v);
    *p++ = '\n';
    *p = '\0';
    plat_puts(line);
}
