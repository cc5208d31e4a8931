/* QEMU mps2-an386: ZBT SSRAM1 (4 MB at 0x00000000) holds the code, SSRAM2/3 (4 MB at 0x20000000) the data. */
ENTRY(Reset_Handler)
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
_estack = ORIGIN(RAM) + LENGTH(RAM);
_stack_size = 0x10000;      /* 64 kB reserved for the stack (painted and measured by the programs) */
SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
  .text : { *(.text*) *(.rodata*) KEEP(*(.init)) KEEP(*(.fini)) . = ALIGN(4); } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH
  _sidata = LOADADDR(.data);
  .data : { _sdata = .; *(.data*) . = ALIGN(4); _edata = .; } > RAM AT > FLASH
  /* the record store's two 64 kB sectors (flash_nor_ram.h: FNR_BASE), below the device key; no section (so
     that nothing in the image covers them) */
  _store_start = 0x003D0000;
  ASSERT(LOADADDR(.data) + SIZEOF(.data) <= _store_start, "the code reaches the record store")
  /* the device key (the last 64 kB of the code memory; written at provisioning, docs/targets.md) */
  .device_key 0x003F0000 : { KEEP(*(.device_key)) } > FLASH
    .bss (NOLOAD) : { _sbss = .; *(.bss*) *(COMMON) . = ALIGN(4); _ebss = .; } > RAM
  _stack_bottom = _estack - _stack_size;
  ASSERT(_ebss <= _stack_bottom, "RAM overflows into the stack")
}
