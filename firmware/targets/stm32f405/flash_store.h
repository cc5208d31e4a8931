/**
 * @file flash_store.h
 * @brief An A/B record store in two flash sectors: the newest valid record
 *        survives a power cut at any step of an erase or a program.
 *
 * A record fills the start of its sector:
 *   header (16 bytes): magic "VDCF", seq u32, length u32, CRC-32 of the payload
 *   payload (length bytes, padded with 0xFF to a word)
 *   commit word "DONE", programmed last
 * A sector holds a valid record when its magic, length, CRC and commit word
 * are right; the load takes the valid one with the higher seq (serial number
 * arithmetic). A save erases the sector that does not hold the newest valid
 * record, programs the header and payload, reads them back, and programs the
 * commit word last: until that word is whole, the other sector's record is the
 * newest, and an erase or program cut short leaves no sector that passes for
 * valid with other bytes (the CRC and the commit word).
 *
 * On the STM32F405 the store is sectors 10 and 11 (0x080C0000, 0x080E0000,
 * 128 kB each; the device key is in sector 9). A single-bank part stalls code
 * fetch while it erases, so saves happen at safe points only: in maintenance,
 * or in a stop with the arms at rest.
 */
#ifndef STM32_FLASH_STORE_H
#define STM32_FLASH_STORE_H
#include <stdint.h>

#include "flash_f4.h"

#define FS_MAGIC 0x46434456u /* "VDCF" */
#define FS_DONE 0x454E4F44u  /* "DONE" */
#define FS_HEAD 16u

typedef struct {
    stm32_flash_t *f;
    int sector[2];
    const volatile uint32_t *base[2]; /**< where each sector reads (on the part: flash_sector_addr) */
    uint32_t size;                     /**< bytes of each sector */
} flash_store_t;

typedef enum {
    FS_OK = 0,
    FS_NONE = 1,        /**< load: no valid record in either sector */
    FS_ERR_SIZE = -10,  /**< save: the record does not fit the sector; load: the out buffer is too small */
    FS_ERR_FLASH = -11  /**< save: the flash driver failed (flash_f4.h; the other sector's record stands) */
} fs_status_t;

/** The store on the part's sectors (10 and 11). */
void flash_store_default(flash_store_t *s, stm32_flash_t *f);
/** Which sector (0 or 1) holds the newest valid record, or -1; its seq in *seq. */
int flash_store_newest(const flash_store_t *s, uint32_t *seq);
/** The newest valid record's payload into out (max bytes): FS_OK, FS_NONE or FS_ERR_SIZE. */
int flash_store_load(const flash_store_t *s, uint8_t *out, uint32_t max, uint32_t *len, uint32_t *seq);
/** A new record (seq one above the newest) into the other sector. */
int flash_store_save(const flash_store_t *s, const uint8_t *data, uint32_t len);
#endif
