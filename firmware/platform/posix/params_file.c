#include "params_file.h"

#include <stdio.h>
#include <string.h>

uint32_t params_crc32(const void *data, size_t n)
{
    /* CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320), as zlib.crc32 */
    const uint8_t *p = (const uint8_t *)data;
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    int b;
    for (i = 0; i < n; ++i) {
        c ^= p[i];
        for (b = 0; b < 8; ++b) {
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
        }
    }
    return c ^ 0xFFFFFFFFu;
}

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

int params_file_read(const char *path, void *dst, size_t size, uint32_t real_size)
{
    uint8_t h[24];
    FILE *f = fopen(path, "rb");
    size_t n;
    int extra;
    if (f == NULL) {
        fprintf(stderr, "vdc_ctrl_app: cannot open the parameter file %s\n", path);
        return -1;
    }
    n = fread(h, 1, sizeof h, f);
    if (n != sizeof h || memcmp(h, "VDCP", 4) != 0 || rd32(h + 4) != 1u) {
        fprintf(stderr, "vdc_ctrl_app: %s is not a version-1 controller parameter file\n", path);
        fclose(f);
        return -1;
    }
    if (rd32(h + 8) != (uint32_t)size || rd32(h + 12) != real_size) {
        fprintf(stderr, "vdc_ctrl_app: %s holds %u bytes of %u-byte scalars; this build needs %u bytes of %u-byte scalars\n",
                path, rd32(h + 8), rd32(h + 12), (unsigned)size, real_size);
        fclose(f);
        return -1;
    }
    n = fread(dst, 1, size, f);
    extra = fgetc(f);
    fclose(f);
    if (n != size || extra != EOF) {
        fprintf(stderr, "vdc_ctrl_app: %s is truncated or too long\n", path);
        return -1;
    }
    if (params_crc32(dst, size) != rd32(h + 16)) {
        fprintf(stderr, "vdc_ctrl_app: %s fails its CRC-32 (corrupted)\n", path);
        return -1;
    }
    return 0;
}
