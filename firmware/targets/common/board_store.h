/**
 * @file board_store.h
 * @brief The board's record store (flash_store.h) on its own flash: each
 *        target implements board_store_open (cortex-m: flash_nor_ram.c;
 *        stm32f405: flash_store_f4.c).
 *
 * What the PIL image keeps in it (main_pil.c), one record, little-endian:
 *   set length u32, the signed parameter set as accepted (param_rx.h),
 *   state length u32 (0, or sizeof(vdc_persist_slot_t)), the learnt state.
 */
#ifndef BOARD_STORE_H
#define BOARD_STORE_H
#include "flash_store.h"

/** The store on this board's two sectors. */
void board_store_open(flash_store_t *s);
/** Virtual or real time the backend spent waiting for the flash since the last call [ns] (0 if unknown). */
int64_t board_store_wait_ns(void);
#endif
