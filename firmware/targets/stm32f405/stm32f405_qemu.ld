/* The STM32F405 in QEMU 7.2 (netduinoplus2): its model maps 192 KB of SRAM at 0x20000000 and no CCM RAM
 * at 0x10000000 (an access there faults: measured). The QEMU images put the CCM region in the model's
 * SRAM past the part's 128 KB, at 0x20020000; sizes, sections and code are those of stm32f405.ld, so
 * the instructions counted are the board image's. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  SRAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
  CCM   (rw)  : ORIGIN = 0x20020000, LENGTH = 64K
}
INCLUDE stm32f405_sections.ld
