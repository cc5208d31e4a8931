/* What every target's reset does before main (its startup.c calls crt_init):
 * .data copied from flash, .bss zeroed, the FPU enabled (where there is one); and what the fault
 * handlers do: say what happened on the console, and stop. */
#include <stdint.h>

#include "crt0.h"
#include "platform.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss;

void crt_init(void)
{
    uint32_t *src = &_sidata, *dst = &_sdata;
    while (dst < &_edata) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss; ++dst) {
        *dst = 0u;
    }
#if defined(__ARM_FP)
    /* CPACR: full access to CP10 and CP11 (the FPU); a core without one (Cortex-M3) has no CPACR */
    *(volatile uint32_t *)0xE000ED88u |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
}

void crt_fault(const char *what, int code)
{
    plat_puts(what);
    plat_exit(code);
}
