/* prx_tag KEYFILE < DATA: the HMAC-SHA256 tag of stdin under the key, as hex (param_rx_tag), for the
 * comparison with Python's hmac on random inputs (tests/python/test_param_path.py). */
#include <stdio.h>
#include <stdlib.h>

#include "param_rx.h"

int main(int argc, char **argv)
{
    static uint8_t key[4096], data[1 << 20];
    uint8_t tag[PRX_TAG];
    size_t kn, n;
    unsigned i;
    FILE *f;
    if (argc != 2 || (f = fopen(argv[1], "rb")) == NULL) {
        fprintf(stderr, "usage: prx_tag KEYFILE < DATA\n");
        return 2;
    }
    kn = fread(key, 1, sizeof key, f);
    fclose(f);
    n = fread(data, 1, sizeof data, stdin);
    param_rx_tag(key, (uint32_t)kn, data, (uint32_t)n, tag);
    for (i = 0; i < PRX_TAG; ++i) {
        printf("%02x", tag[i]);
    }
    printf("\n");
    return 0;
}
