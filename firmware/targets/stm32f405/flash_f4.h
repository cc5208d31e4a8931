/**
 * @file flash_f4.h
 * @brief The STM32F405's embedded flash (RM0090 section 3): unlock, sector
 *        erase, word programming, lock, with the busy and error bits checked
 *        after every operation. Polled; every wait is bounded (hw.h).
 *
 * Programming is by 32-bit words (PSIZE x32: a supply of 2.7 to 3.6 V, RM0090
 * 3.6.2). A single-bank part stalls every flash read (code fetch included)
 * while an erase or a program runs, so callers erase and program at safe
 * points only (flash_store.h).
 *
 * QEMU's netduinoplus2 models no flash controller: this driver is tested
 * against a register-level fake of it (tests/c/stm32/test_flash_store.c:
 * keys, lock, BSY for the operation's time, PGSERR / PGPERR / PGAERR /
 * WRPERR, bits that programming can only clear, and power cuts in the middle
 * of an erase or a program) and has not yet run on silicon.
 */
#ifndef STM32_FLASH_F4_H
#define STM32_FLASH_F4_H
#include <stdint.h>

#include "hw.h"

#define FLASH_KEY1 0x45670123u /* RM0090 3.5.1 */
#define FLASH_KEY2 0xCDEF89ABu
/* the polls a wait may take: a 128 kB sector's erase takes seconds (the datasheet's sector erase time);
 * a poll is a register read of a few cycles at 168 MHz, so this bound is well above that */
#define FLASH_WAIT_POLLS 200000000u
#define FLASH_SR_ERRORS (FLASH_SR_OPERR_Msk | FLASH_SR_WRPERR_Msk | FLASH_SR_PGAERR_Msk | FLASH_SR_PGPERR_Msk | \
                         FLASH_SR_PGSERR_Msk)

typedef enum {
    FLASH_OK = 0,
    FLASH_ERR_LOCKED = -1,   /**< the keys did not unlock FLASH_CR (a wrong sequence locks it until reset) */
    FLASH_ERR_TIMEOUT = -2,  /**< BSY did not clear within FLASH_WAIT_POLLS */
    FLASH_ERR_HW = -3,       /**< an error bit after the operation (the bits in *sr of flash_last_sr) */
    FLASH_ERR_ARG = -4,      /**< a sector outside 0..11, or an address not word-aligned */
    FLASH_ERR_VERIFY = -5    /**< the word read back is not the one programmed */
} flash_status_t;

/** The sector's first address and size (RM0090 table 5: 4 x 16 kB, 64 kB, 7 x 128 kB from 0x08000000). */
uint32_t flash_sector_addr(int sector);
uint32_t flash_sector_size(int sector);
int flash_unlock(stm32_flash_t *f);
void flash_lock(stm32_flash_t *f);
/** Erase one sector; the part must be unlocked. */
int flash_erase_sector(stm32_flash_t *f, int sector);
/** Program n words at dst (word-aligned, erased or with bits only to clear), each read back. */
int flash_program(stm32_flash_t *f, volatile uint32_t *dst, const uint32_t *src, uint32_t n);
/** SR as the last failed operation left it (its error bits are cleared by the next operation). */
uint32_t flash_last_sr(void);
#endif
