/* STM32F405xG (RM0090 2.3, DS8626): 1 MB flash at 0x08000000 (aliased at 0 when booting from flash),
 * 128 KB SRAM at 0x20000000 (SRAM1 112 KB + SRAM2 16 KB, on the bus matrix: the DMA reaches it),
 * 64 KB CCM RAM at 0x10000000 (on the core's D-bus only: zero wait states, no DMA).
 *
 * Placement, by choice (docs/targets.md): the controller's static state (the app with vdc_ctrl_t and
 * its parameters, the CAN frame-set assembly) and the stack in CCM RAM, where the core reaches them
 * without contention and no DMA needs them; everything else (the parameter transfer buffer, the
 * link's line buffers, the DIAG buffer, anything a DMA may later serve) in SRAM. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  SRAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
  CCM   (rw)  : ORIGIN = 0x10000000, LENGTH = 64K
}
INCLUDE stm32f405_sections.ld
