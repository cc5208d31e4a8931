/* A consumer of the controller library: the paper's parameters, one cycle at rest, the torques printed.
 * Exit 0 only if the library's version is the header's, init and the cycle return VDC_OK and every torque
 * is finite and within its limit. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "vdc/vdc.h"

int main(void)
{
    static vdc_ctrl_params_t p;
    static vdc_ctrl_t c;
    vdc_meas_t m;
    vdc_output_t o;
    vdc_status_t st;
    int k, i;

    if (strcmp(vdc_version(), VDC_VERSION_STRING) != 0) {
        fprintf(stderr, "library %s, header %s\n", vdc_version(), VDC_VERSION_STRING);
        return 1;
    }
    vdc_paper_defaults(&p);
    st = vdc_ctrl_init(&p, &c, NULL);
    if (st != VDC_OK) {
        fprintf(stderr, "init: %s\n", vdc_status_str(st));
        return 1;
    }
    /* at rest in the paper's start posture, holding the object with 25 N of squeeze */
    memset(&m, 0, sizeof m);
    vdc_paper_q0(0, m.q[0]);
    vdc_paper_q0(1, m.q[1]);
    m.q[0][0] -= VDC_R(0.1);
    m.wrench[0][0] = VDC_R(25.0);
    m.wrench[1][0] = VDC_R(-25.0);
    st = vdc_ctrl_step(&p, &c, &m, NULL, VDC_R(0.001), &o, NULL);
    printf("dualarm_vdc %s (%s, %d-byte scalar): %s", vdc_version(), vdc_preset_name(), vdc_real_size(),
           vdc_status_str(st));
    for (k = 0; k < 2; ++k) {
        for (i = 0; i < 3; ++i) {
            printf(" %.6g", (double)o.tau[k][i]);
            if (!isfinite((double)o.tau[k][i]) || fabs((double)o.tau[k][i]) > (double)p.tau_max[k][i]) {
                printf("\n");
                return 1;
            }
        }
    }
    printf("\n");
    return st == VDC_OK ? 0 : 1;
}
