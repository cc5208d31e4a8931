/* Vector table and reset for the Cortex-M targets: .data copy, .bss zero,
 * the FPU enabled through CPACR, then main(). */
#include <stdint.h>

#include "platform.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);

void Reset_Handler(void);
void Default_Handler(void);
void HardFault_Handler(void);

__attribute__((section(".isr_vector"), used)) static const void *const vectors[16 + 8] = {
    &_estack, (const void *)Reset_Handler, (const void *)Default_Handler, (const void *)HardFault_Handler,
    (const void *)Default_Handler, (const void *)Default_Handler, (const void *)Default_Handler, 0, 0, 0, 0,
    (const void *)Default_Handler, (const void *)Default_Handler, 0, (const void *)Default_Handler,
    (const void *)Default_Handler,
};

void Reset_Handler(void)
{
    uint32_t *src = &_sidata, *dst = &_sdata;
    while (dst < &_edata) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss; ++dst) {
        *dst = 0u;
    }
    /* CPACR: full access to CP10 and CP11 (the FPU) */
    *(volatile uint32_t *)0xE000ED88u |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    plat_exit(main());
}

void HardFault_Handler(void)
{
    plat_puts("HARDFAULT\n");
    plat_exit(3);
}

void Default_Handler(void)
{
    plat_puts("UNEXPECTED EXCEPTION\n");
    plat_exit(4);
}
