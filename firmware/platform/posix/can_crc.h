/**
 * @file can_crc.h
 * @brief CRC-8 of the DBC's frames: SAE J1850 (poly 0x1D, init 0xFF,
 *        xor-out 0xFF) over the 11-bit identifier (2 bytes, little-endian)
 *        and data bytes 0-6; byte 7 holds it. Mixing the identifier in
 *        catches a frame delivered under the wrong ID (as AUTOSAR E2E's Data ID).
 */
#ifndef VDC_CAN_CRC_H
#define VDC_CAN_CRC_H
#include <stdint.h>

uint8_t can_crc8(uint32_t id, const uint8_t d[8]);
/** The same over the identifier and the first len - 1 bytes of a frame of len bytes (a CAN FD frame's CRC in its last byte). */
uint8_t can_crc8_len(uint32_t id, const uint8_t *d, int len);
/** The byte table can_crc8 uses (for its test). */
const uint8_t *can_crc8_table(void);
#endif
