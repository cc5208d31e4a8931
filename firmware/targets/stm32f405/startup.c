/* Vector table and reset of the STM32F405. The interrupt vectors come from
 * the part's SVD (STM32_IRQ_LIST of the generated header), each a weak alias
 * of Default_Handler that a driver may override by defining NAME_IRQHandler.
 * Reset: crt_init (../common/crt0.c: .data copied from flash, .bss zeroed, the
 * FPU on), .ccm_bss (CCM RAM) zeroed, then main(). plat_init sets up the clocks. */
#include <stdint.h>

#include "crt0.h"
#include "hw.h"
#include "platform.h"

extern uint32_t _sccm, _eccm, _estack;
int main(void);

void Reset_Handler(void);
void Default_Handler(void);
void HardFault_Handler(void);
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler(void) __attribute__((weak, alias("Default_Handler")));
void BusFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void UsageFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void DebugMon_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));

#define IRQ_HANDLER(name, n) void name##_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
STM32_IRQ_LIST(IRQ_HANDLER)
#undef IRQ_HANDLER

/* RM0090 table 61 has 82 positions (0..81); the SVD of cmsis-svd 0.4 names them up to
 * STM32_SVD_IRQ_MAX (78, DCMI): CRYP, HASH_RNG (not on the F405) and FPU are past its end */
#define IRQ_POSITIONS 82
typedef char check_irqs[(STM32_SVD_IRQ_MAX < IRQ_POSITIONS) ? 1 : -1];

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Woverride-init"
__attribute__((section(".isr_vector"), used)) static const void *const vectors[16 + IRQ_POSITIONS] = {
    [0] = &_estack,
    [1] = (const void *)Reset_Handler,
    [2] = (const void *)NMI_Handler,
    [3] = (const void *)HardFault_Handler,
    [4] = (const void *)MemManage_Handler,
    [5] = (const void *)BusFault_Handler,
    [6] = (const void *)UsageFault_Handler,
    [11] = (const void *)SVC_Handler,
    [12] = (const void *)DebugMon_Handler,
    [14] = (const void *)PendSV_Handler,
    [15] = (const void *)SysTick_Handler,
    [16 ... 16 + IRQ_POSITIONS - 1] = (const void *)Default_Handler, /* positions the SVD does not name */
#define IRQ_VECTOR(name, n) [16 + (n)] = (const void *)name##_IRQHandler,
    STM32_IRQ_LIST(IRQ_VECTOR)
#undef IRQ_VECTOR
};
#pragma GCC diagnostic pop

void Reset_Handler(void)
{
    uint32_t *w;
    crt_init();
    for (w = &_sccm; w < &_eccm; ++w) { /* the controller's state in CCM RAM */
        *w = 0u;
    }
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
