/* The controller core's POSIX side: the clock, the parameter file, the messages. */
#include <stdio.h>
#include <time.h>

#include "app.h"
#include "params_file.h"

int64_t app_clock_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

int app_init(app_t *a, const char *params_path, double dt)
{
    static vdc_ctrl_params_t p;
    if (params_file_read(params_path, &p, sizeof(p), VDC_SCALAR_CODE) != 0) {
        return -1;
    }
    if (app_init_params(a, &p, (app_seconds_t)dt) == 0) {
        return 0;
    }
    if (a->init_status == (int32_t)VDC_ERR_DT && a->c.initialised != 0u) {
        fprintf(stderr, "vdc_ctrl_app: --dt %g outside (0, dt_max = %g] s\n", dt, (double)a->p.dt_max);
        return -1;
    }
    fprintf(stderr, "vdc_ctrl_app: the configuration is rejected: %s (%d)", vdc_status_str((vdc_status_t)a->init_status),
            (int)a->init_status);
    if (a->init_status == (int32_t)VDC_ERR_ALPHA_BOUND) {
        fprintf(stderr, "; alpha must be below %g (Eq. (66))", (double)a->init_bound);
    }
    if (a->c.param_error != NULL) {
        fprintf(stderr, "; %s must lie in [%g, %g]", a->c.param_error, (double)a->c.param_lo, (double)a->c.param_hi);
    }
    fprintf(stderr, "\n");
    return -1;
}
