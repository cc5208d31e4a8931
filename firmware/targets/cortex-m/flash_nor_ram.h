/**
 * @file flash_nor_ram.h
 * @brief A NOR flash made of RAM for the MPS2 images in QEMU (which model no
 *        flash controller): the record store's backend (flash_store.h).
 *
 * Two sectors of FNR_SECTOR bytes at FNR_BASE (ZBT SSRAM1, the code memory,
 * below the device key at 0x003F0000; mps2-an386.ld reserves them, NOLOAD).
 * NOR semantics: an erase sets every word of a sector to 0xFFFFFFFF, a
 * program ANDs the word into the cell (bits only clear) and reads it back.
 * The operations take the STM32F405's datasheet times (DS8626, x32
 * parallelism, typical): FNR_ERASE_NS for a 64 kB sector, spread over its
 * words, and FNR_PROG_NS a word, in virtual time (QEMU -icount: one
 * instruction per ns). So a save is seconds of wall time in QEMU, and
 * stopping QEMU at a random moment of it (a power cut) leaves the sector
 * partly erased or partly programmed, as on the part.
 * QEMU zeroes RAM it does not load: a sector never written reads as no record.
 */
#ifndef FLASH_NOR_RAM_H
#define FLASH_NOR_RAM_H
#include "flash_store.h"

#define FNR_BASE 0x003D0000u
#define FNR_SECTOR 0x10000u        /* 64 kB a sector */
#define FNR_ERASE_NS 550000000LL   /* tERASE64KB typ. [ns] */
#define FNR_PROG_NS 16000LL        /* tWORD x32 typ. [ns] */

typedef struct {
    int unlocked;
    uint32_t erases, programs; /**< operations done */
    int64_t wait_ns;           /**< virtual time spent in the flash's operation times [ns] */
} fnr_dev_t;

extern const fs_flash_ops_t FNR_OPS;
/** The store on the two RAM sectors (dev's counts start at 0). */
void flash_store_nor_ram(flash_store_t *s, fnr_dev_t *dev);
#endif
