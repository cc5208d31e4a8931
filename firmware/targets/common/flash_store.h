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
 * The flash itself is a backend (fs_flash_ops_t) with NOR semantics: an erase
 * sets a sector to all ones, programming only clears bits.
 *  - STM32F405 (flash_store_f4.c): the embedded flash through flash_f4.c,
 *    sectors 10 and 11 (0x080C0000, 0x080E0000, 128 kB each; the device key
 *    is in sector 9).
 *  - MPS2 in QEMU (flash_nor_ram.c): two 64 kB sectors of the code memory
 *    (ZBT SSRAM1, 0x003D0000 and 0x003E0000, below the device key), erased and
 *    programmed word by word at the STM32F405's datasheet times, so that a
 *    power cut (QEMU stopped, its memory saved, the process killed) finds a
 *    save part done.
 * A single-bank part stalls code fetch while it erases, so saves happen at
 * safe points only: in maintenance, or in a stop with the arms at rest.
 */
#ifndef VDC_FLASH_STORE_H
#define VDC_FLASH_STORE_H
#include <stdint.h>

#define FS_MAGIC 0x46434456u /* "VDCF" */
#define FS_DONE 0x454E4F44u  /* "DONE" */
#define FS_HEAD 16u

/** The flash under the store; each returns 0 when done, non-zero when it failed. */
typedef struct {
    int (*unlock)(void *dev);
    void (*lock)(void *dev);
    int (*erase)(void *dev, int sector); /**< the sector to all ones */
    /** n words at dst (word-aligned; erased, or with bits only to clear), each read back */
    int (*program)(void *dev, volatile uint32_t *dst, const uint32_t *src, uint32_t n);
} fs_flash_ops_t;

typedef struct {
    const fs_flash_ops_t *ops;
    void *dev;
    int sector[2];                     /**< the backend's numbers of the two sectors */
    const volatile uint32_t *base[2]; /**< where each sector reads (on the part: flash_sector_addr) */
    uint32_t size;                     /**< bytes of each sector */
} flash_store_t;

typedef enum {
    FS_OK = 0,
    FS_NONE = 1,        /**< load: no valid record in either sector */
    FS_ERR_SIZE = -10,  /**< save: the record does not fit the sector; load: the out buffer is too small */
    FS_ERR_FLASH = -11  /**< save: the flash driver failed (the backend; the other sector's record stands) */
} fs_status_t;

/** Which sector (0 or 1) holds the newest valid record, or -1; its seq in *seq. */
int flash_store_newest(const flash_store_t *s, uint32_t *seq);
/** The newest valid record's payload into out (max bytes): FS_OK, FS_NONE or FS_ERR_SIZE. */
int flash_store_load(const flash_store_t *s, uint8_t *out, uint32_t max, uint32_t *len, uint32_t *seq);
/** A new record (seq one above the newest) into the other sector. */
int flash_store_save(const flash_store_t *s, const uint8_t *data, uint32_t len);
#endif /* VDC_FLASH_STORE_H */
