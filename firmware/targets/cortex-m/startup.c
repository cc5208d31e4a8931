/* Vector table and reset for the Cortex-M targets: .data copy, .bss zero,
 * the FPU enabled through CPACR, then main(). */
#include <stdint.h>

#include "crt0.h"
#include "platform.h"

extern uint32_t _estack;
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
    crt_init();
    plat_exit(main());
}

void HardFault_Handler(void)
{
    crt_fault("HARDFAULT\n", 3);
}

void Default_Handler(void)
{
    crt_fault("UNEXPECTED EXCEPTION\n", 4);
}
