/**
 * @file flash_store_f4.h
 * @brief The A/B record store (flash_store.h) on the STM32F405's embedded
 *        flash (flash_f4.h): sectors 10 and 11.
 */
#ifndef STM32_FLASH_STORE_F4_H
#define STM32_FLASH_STORE_F4_H
#include "flash_f4.h"
#include "flash_store.h"

/** flash_f4.c as the store's backend (dev: the stm32_flash_t) */
extern const fs_flash_ops_t FLASH_F4_OPS;
/** The store on the part's sectors 10 and 11 (0x080C0000, 0x080E0000, 128 kB each). */
void flash_store_f4(flash_store_t *s, stm32_flash_t *f);
#endif
