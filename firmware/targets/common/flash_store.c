/* The A/B record store in two flash sectors (flash_store.h). */
#include "flash_store.h"

#include <string.h>

#include "vdc/vdc_persist.h" /* vdc_crc32 */

#define FS_CHUNK 16u /* words programmed per flash_program call */


static uint32_t words_of(uint32_t len)
{
    return (len + 3u) / 4u;
}

/* the CRC-32 (vdc_crc32's) of the payload as it reads from flash, word by word (the bytes little-endian) */
static uint32_t payload_crc(const volatile uint32_t *w, uint32_t len)
{
    uint32_t c = 0xFFFFFFFFu, k;
    for (k = 0; k < len; ++k) {
        int b;
        c ^= (uint8_t)(w[k / 4u] >> (8u * (k % 4u)));
        for (b = 0; b < 8; ++b) {
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
        }
    }
    return c ^ 0xFFFFFFFFu;
}

/* 1 when sector i holds a valid record; its seq and length */
static int valid(const flash_store_t *s, int i, uint32_t *seq, uint32_t *len)
{
    const volatile uint32_t *w = s->base[i];
    const uint32_t n = w[2];
    if (w[0] != FS_MAGIC || n > s->size - FS_HEAD - 4u) {
        return 0;
    }
    if (w[(FS_HEAD / 4u) + words_of(n)] != FS_DONE || payload_crc(w + FS_HEAD / 4u, n) != w[3]) {
        return 0;
    }
    *seq = w[1];
    *len = n;
    return 1;
}

int flash_store_newest(const flash_store_t *s, uint32_t *seq)
{
    uint32_t sq[2] = {0u, 0u}, n;
    const int a = valid(s, 0, &sq[0], &n), b = valid(s, 1, &sq[1], &n);
    int i = -1;
    if (a && b) {
        i = ((int32_t)(sq[1] - sq[0]) > 0) ? 1 : 0; /* serial number arithmetic: seq may wrap */
    } else if (a) {
        i = 0;
    } else if (b) {
        i = 1;
    }
    if (i >= 0 && seq != NULL) {
        *seq = sq[i];
    }
    return i;
}

int flash_store_load(const flash_store_t *s, uint8_t *out, uint32_t max, uint32_t *len, uint32_t *seq)
{
    uint32_t sq = 0u, n = 0u, k;
    const int i = flash_store_newest(s, &sq);
    const volatile uint32_t *w;
    if (i < 0) {
        return FS_NONE;
    }
    (void)valid(s, i, &sq, &n);
    if (n > max) {
        return FS_ERR_SIZE;
    }
    w = s->base[i] + FS_HEAD / 4u;
    for (k = 0; k < n; ++k) {
        out[k] = (uint8_t)(w[k / 4u] >> (8u * (k % 4u)));
    }
    *len = n;
    if (seq != NULL) {
        *seq = sq;
    }
    return FS_OK;
}

int flash_store_save(const flash_store_t *s, const uint8_t *data, uint32_t len)
{
    uint32_t seq = 0u, head[4], k;
    const int newest = flash_store_newest(s, &seq);
    const int t = newest == 0 ? 1 : 0; /* the sector not holding the newest record */
    volatile uint32_t *w = (volatile uint32_t *)s->base[t];
    const uint32_t done = FS_DONE;
    int st;
    if (len > s->size - FS_HEAD - 4u) {
        return FS_ERR_SIZE;
    }
    if (s->ops->unlock(s->dev) != 0) {
        return FS_ERR_FLASH;
    }
    st = s->ops->erase(s->dev, s->sector[t]);
    /* the payload, FS_CHUNK words at a time from the bytes (little-endian, the last word padded with 0xFF) */
    for (k = 0; st == 0 && k < words_of(len); k += FS_CHUNK) {
        uint32_t buf[FS_CHUNK], j, n = words_of(len) - k < FS_CHUNK ? words_of(len) - k : FS_CHUNK;
        for (j = 0; j < n; ++j) {
            uint32_t v = 0xFFFFFFFFu, b;
            for (b = 0; b < 4u; ++b) {
                const uint32_t at = 4u * (k + j) + b;
                if (at < len) {
                    v = (v & ~(0xFFu << (8u * b))) | ((uint32_t)data[at] << (8u * b));
                }
            }
            buf[j] = v;
        }
        st = s->ops->program(s->dev, w + FS_HEAD / 4u + k, buf, n);
    }
    head[0] = FS_MAGIC;
    head[1] = newest < 0 ? 1u : seq + 1u;
    head[2] = len;
    head[3] = 0u;
    if (st == 0) {
        head[3] = vdc_crc32(data, len); /* of the data given: a byte that did not land makes the record invalid */
        st = s->ops->program(s->dev, w, head, 4u);
    }
    if (st == 0) {
        st = s->ops->program(s->dev, w + FS_HEAD / 4u + words_of(len), &done, 1u); /* the commit, last */
    }
    s->ops->lock(s->dev);
    if (st != 0) {
        return FS_ERR_FLASH;
    }
    {
        uint32_t sq = 0u;
        return flash_store_newest(s, &sq) == t && sq == head[1] ? FS_OK : FS_ERR_FLASH;
    }
}
