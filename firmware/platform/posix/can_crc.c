#include "can_crc.h"

static uint8_t crc8_step(uint8_t crc, uint8_t byte)
{
    int b;
    crc ^= byte;
    for (b = 0; b < 8; ++b) {
        const unsigned int shifted = (unsigned int)crc << 1;
        crc = (uint8_t)((crc & 0x80u) ? (shifted ^ 0x1Du) : shifted);
    }
    return crc;
}

uint8_t can_crc8(uint32_t id, const uint8_t d[8])
{
    uint8_t crc = 0xFFu;
    int i;
    crc = crc8_step(crc, (uint8_t)(id & 0xFFu));
    crc = crc8_step(crc, (uint8_t)((id >> 8) & 0xFFu));
    for (i = 0; i < 7; ++i) {
        crc = crc8_step(crc, d[i]);
    }
    return (uint8_t)(crc ^ 0xFFu);
}
