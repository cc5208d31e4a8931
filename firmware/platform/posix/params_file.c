#include "params_file.h"

#include <stdio.h>
#include <string.h>

#include "le32.h"
#include "vdc/vdc_persist.h"

uint32_t params_crc32(const void *data, size_t n)
{
    return vdc_crc32(data, (uint32_t)n); /* CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320), as zlib.crc32 */
}

/* the message of a refusal without stdio (a board's image formats it too): text with %u replaced by
 * the values in turn */
static void msg(char *err, size_t errlen, const char *fmt, const uint32_t *v, int nv)
{
    size_t o = 0;
    int k = 0;
    if (errlen == 0u) {
        return;
    }
    for (; *fmt != '\0' && o + 1u < errlen; ++fmt) {
        if (fmt[0] == '%' && fmt[1] == 'u' && k < nv) {
            char t[12];
            int n = 0;
            uint32_t x = v[k++];
            do {
                t[n++] = (char)('0' + x % 10u);
                x /= 10u;
            } while (x != 0u);
            while (n > 0 && o + 1u < errlen) {
                err[o++] = t[--n];
            }
            ++fmt;
        } else {
            err[o++] = *fmt;
        }
    }
    err[o] = '\0';
}

int params_parse(const uint8_t *buf, size_t n, void *dst, size_t size, uint32_t real_size, char *err, size_t errlen)
{
    if (n < 24u || memcmp(buf, "VDCP", 4) != 0 || le32_get(buf + 4) != 1u) {
        msg(err, errlen, "not a version-1 controller parameter file", NULL, 0);
        return -1;
    }
    if (le32_get(buf + 8) != (uint32_t)size || le32_get(buf + 12) != real_size) {
        const uint32_t v[4] = {le32_get(buf + 8), le32_get(buf + 12), (uint32_t)size, real_size};
        msg(err, errlen, "holds %u bytes of scalar %u; this build needs %u bytes of scalar %u "
                         "(4 float, 8 double, 264 Q31.32)", v, 4);
        return -1;
    }
    if (n != 24u + size) {
        const uint32_t v[2] = {(uint32_t)n, (uint32_t)(24u + size)};
        msg(err, errlen, "is truncated or too long (%u bytes, expected %u)", v, 2);
        return -1;
    }
    if (params_crc32(buf + 24, size) != le32_get(buf + 16)) {
        msg(err, errlen, "fails its CRC-32 (corrupted)", NULL, 0);
        return -1;
    }
    memcpy(dst, buf + 24, size);
    return 0;
}

int params_file_read(const char *path, void *dst, size_t size, uint32_t real_size)
{
    static uint8_t buf[1u << 20];
    char err[200];
    size_t n;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "vdc_ctrl_app: cannot open the parameter file %s\n", path);
        return -1;
    }
    n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    if (params_parse(buf, n, dst, size, real_size, err, sizeof err) != 0) {
        fprintf(stderr, "vdc_ctrl_app: %s %s\n", path, err);
        return -1;
    }
    return 0;
}
