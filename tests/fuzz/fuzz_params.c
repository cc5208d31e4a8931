/* Bytes as a controller parameter file: the parser, then the controller's
 * init, which must validate whatever passes the CRC (the fuzzer can forge one). */
#include "fuzz_common.h"
#include "params_file.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static vdc_ctrl_params_t p;
    static vdc_ctrl_t c;
    char err[200];
    if (params_parse(data, size, &p, sizeof p, (uint32_t)sizeof(vdc_real), err, sizeof err) == 0) {
        const vdc_status_t st = vdc_ctrl_init(&p, &c, NULL);
        if (strncmp(vdc_status_str(st), "unknown", 7) == 0) abort();
    }
    /* the other way round: any bytes as the payload of a well-formed file */
    if (size >= 4) {
        static uint8_t buf[24 + sizeof(vdc_ctrl_params_t)];
        const size_t n = size < sizeof(vdc_ctrl_params_t) ? size : sizeof(vdc_ctrl_params_t);
        uint32_t v;
        vdc_paper_defaults(&p);
        memcpy(&p, data, n); /* arbitrary bytes over the front of a valid configuration */
        memcpy(buf, "VDCP", 4);
        v = 1u; memcpy(buf + 4, &v, 4);
        v = (uint32_t)sizeof p; memcpy(buf + 8, &v, 4);
        v = (uint32_t)sizeof(vdc_real); memcpy(buf + 12, &v, 4);
        memcpy(buf + 24, &p, sizeof p);
        v = params_crc32(buf + 24, sizeof p); memcpy(buf + 16, &v, 4);
        if (params_parse(buf, sizeof buf, &p, sizeof p, (uint32_t)sizeof(vdc_real), err, sizeof err) != 0) abort();
        {
            const vdc_status_t st = vdc_ctrl_init(&p, &c, NULL);
            if (strncmp(vdc_status_str(st), "unknown", 7) == 0) abort();
            if (st == VDC_OK) {
                vdc_meas_t m;
                vdc_output_t o;
                memset(&m, 0, sizeof m);
                (void)vdc_ctrl_step(&p, &c, &m, NULL, VDC_R(0.001), &o, NULL);
                if (!(o.tau[0][0] == o.tau[0][0])) abort();
            }
        }
    }
    return 0;
}
