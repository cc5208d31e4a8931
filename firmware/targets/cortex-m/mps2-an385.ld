/* QEMU mps2-an385 (Cortex-M3): the memory map of the AN386 (its Cortex-M4 twin). */
INCLUDE mps2-an386.ld
