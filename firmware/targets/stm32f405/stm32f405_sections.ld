/* The STM32F405 images' sections, included by stm32f405.ld (a board) and stm32f405_qemu.ld. */
ENTRY(Reset_Handler)
_estack = ORIGIN(CCM) + LENGTH(CCM);
_stack_size = 0x4000;       /* 16 KB of stack at the top of CCM (painted and measured by the programs) */
SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
  .text : { *(.text*) *(.rodata*) KEEP(*(.init)) KEEP(*(.fini)) . = ALIGN(4); } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH
  _sidata = LOADADDR(.data);
  .data : { _sdata = .; *(.data*) . = ALIGN(4); _edata = .; } > SRAM AT > FLASH
  /* the device key in flash sector 9 (0x080A0000, 128 kB) of its own, so that no erase of the code or of the
     store (sectors 10 and 11) touches it; written at provisioning (docs/targets.md) */
  .device_key 0x080A0000 : { KEEP(*(.device_key)) } > FLASH
  ASSERT(LOADADDR(.data) + SIZEOF(.data) <= ADDR(.device_key), "the code reaches the device key's sector")
  /* the controller's state, by symbol (-fdata-sections puts each in .bss.NAME) */
  .ccm_bss (NOLOAD) : { _sccm = .; *(.bss.APP) *(.bss.RX) *(.bss.PARAMS) . = ALIGN(4); _eccm = .; } > CCM
  .bss (NOLOAD) : { _sbss = .; *(.bss*) *(COMMON) . = ALIGN(4); _ebss = .; } > SRAM
  _stack_bottom = _estack - _stack_size;
  ASSERT(_eccm <= _stack_bottom, "the controller's state in CCM overflows into the stack")
  ASSERT(_eccm > _sccm, "the controller's state is not in CCM (a symbol was renamed?)")
}
