/* Shared by the fuzz targets: a controller with the paper's configuration
 * and the property every output must have. */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "app.h"
#include "vdc/vdc.h"

static app_t g_app;
static int g_ready;

static void fuzz_app_init(void)
{
    static vdc_ctrl_params_t p;
    if (g_ready) return;
    vdc_paper_defaults(&p);
    if (app_init_params(&g_app, &p, APP_SECONDS(0.001)) != 0) abort();
    g_ready = 1;
}

/* the next line of data from *i up to its CR (at most cap characters kept; the CR is skipped): its length */
static int fuzz_next_line(const uint8_t *data, size_t size, size_t *i, char *line, int cap)
{
    int n = 0;
    while (*i < size && data[*i] != '\r' && n < cap) {
        line[n++] = (char)data[(*i)++];
    }
    ++*i;
    return n;
}

/* outputs finite, inside the torque limits; the status a known code */
static void check_cmd(const app_cmd_t *c)
{
    int k, i;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            const vdc_real t = c->tau[k][i];
            if (!(t == t) || t > g_app.p.tau_max[k][i] + (vdc_real)1e-3 || t < -g_app.p.tau_max[k][i] - (vdc_real)1e-3) {
                fprintf(stderr, "torque [%d][%d] = %g outside the limits\n", k, i, (double)t);
                abort();
            }
        }
    }
    if (c->status != 0 && c->status != APP_ERR_TIMEOUT && strncmp(vdc_status_str((vdc_status_t)c->status), "unknown", 7) == 0) {
        fprintf(stderr, "status %d has no name\n", (int)c->status);
        abort();
    }
}
#endif
