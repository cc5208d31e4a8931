/* The control cycle with arbitrary measurements (and dt): every scalar of
 * vdc_meas_t from the input bytes, cycle after cycle: NaN, Inf and huge values
 * in the float build; every raw integer, the format's extremes included, in the
 * fixed-point build (fuzz_ctrl_step_fixed: this file as C++, tools/fuzz.sh).
 * Property: no crash, outputs finite and inside the torque limits, a status
 * that names the problem, a saturation count that only grows. */
#include <stdlib.h>
#include <string.h>

#include "vdc/vdc.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static vdc_ctrl_params_t p;
    static vdc_ctrl_t c;
    static int init;
    const size_t per = sizeof(vdc_meas_t) + sizeof(vdc_real);
    size_t off = 0;
    uint32_t sat = 0u;
    if (!init) {
        vdc_paper_defaults(&p);
        if (vdc_ctrl_init(&p, &c, NULL) != VDC_OK) abort();
        init = 1;
    }
    vdc_ctrl_reset(&p, &c);
    while (off + per <= size) {
        vdc_meas_t m;
        vdc_real dt;
        vdc_output_t o;
        vdc_diag_t d;
        int k, i;
        vdc_status_t st;
        memcpy(&m, data + off, sizeof m);
        memcpy(&dt, data + off + sizeof m, sizeof dt);
        off += per;
        st = vdc_ctrl_step(&p, &c, &m, NULL, dt, &o, &d);
        if (strncmp(vdc_status_str(st), "unknown", 7) == 0 || o.status != (int32_t)st) abort();
        for (k = 0; k < VDC_NARMS; ++k) {
            for (i = 0; i < VDC_MAX_DOF; ++i) {
                const vdc_real t = o.tau[k][i];
                if (!(t == t) || t > p.tau_max[k][i] || t < -p.tau_max[k][i]) abort();
            }
        }
        if (st != VDC_OK && (st == VDC_ERR_INPUT_NONFINITE || st == VDC_ERR_INPUT_RANGE) && o.bad_index < 0) abort();
        if (d.q_sat < sat) abort();
        sat = d.q_sat;
    }
    return 0;
}
