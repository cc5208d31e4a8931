/**
 * @file le32.h
 * @brief Little-endian 32-bit words in byte buffers (the parameter file, the signed set, the board's record):
 *        byte by byte, so any alignment and either host byte order read the same.
 */
#ifndef VDC_LE32_H
#define VDC_LE32_H
#include <stdint.h>

static inline uint32_t le32_get(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static inline void le32_put(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

#endif
