#include "vdc/vdc_inner.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"

void vdc_inner_reset(vdc_inner_state_t *s)
{
    int k, j;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (j = 0; j < VDC_TASK_MAX; ++j) {
            s->e[k][j] = VDC_R(0.0);
            s->e_dot[k][j] = VDC_R(0.0);
            s->e_ddot[k][j] = VDC_R(0.0);
        }
    }
    s->clamped = 0u;
}

vdc_status_t vdc_inner_init(const vdc_inner_params_t *p, vdc_inner_state_t *s)
{
    vdc_param_dims_t d = {{0u, 0u}, 0u, 0u, 0u};
    vdc_status_t st;
    if (p == NULL || s == NULL) {
        return VDC_ERR_NULL;
    }
    s->initialised = 0u;
    d.m = p->m;
    st = vdc_param_check(VDC_PB_INNER, p, &d, NULL); /* the ranges: vdc_params.def */
    if (st != VDC_OK) {
        return st;
    }
    if (VDC_FIXED_DIMS && ((int)p->m != VDC_TASK_MAX)) {
        return VDC_ERR_PRESET; /* the preset's loops run over its fixed dimensions (vdc_config.h) */
    }
    vdc_inner_reset(s);
    s->initialised = 1u;
    return VDC_OK;
}

vdc_status_t vdc_inner_step(const vdc_inner_params_t *p, vdc_inner_state_t *s, const vdc_real FI[VDC_NARMS][VDC_TASK_MAX],
                            const vdc_real FId[VDC_NARMS][VDC_TASK_MAX], vdc_real dt)
{
    if (p == NULL || s == NULL || FI == NULL || FId == NULL) {
        return VDC_ERR_NULL;
    }
    if (s->initialised == 0u) {
        return VDC_ERR_NOT_INITIALISED;
    }
    if (!vdc_isfinite(dt) || dt < VDC_R(0.0)) {
        return VDC_ERR_DT;
    }
    vdc_inner_update(p, s, FI, FId, dt);
    return VDC_OK;
}

void vdc_inner_update(const vdc_inner_params_t *p, vdc_inner_state_t *s, const vdc_real (*FI)[VDC_TASK_MAX],
                      const vdc_real (*FId)[VDC_TASK_MAX], vdc_real dt)
{
    int k, j;
    uint32_t clamped = 0u;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (j = 0; j < VDC_N_TASK(p->m); ++j) {
            /* Eq. (23)/(24): edd = H^-1 (F_Id - F_I - D e_dot - K e) */
            const vdc_real edd =
                (FId[k][j] - FI[k][j] - p->D[k][j] * s->e_dot[k][j] - p->K[k][j] * s->e[k][j]) / p->H[k][j];
            vdc_real ed = s->e_dot[k][j] + dt * edd; /* Eq. (25) */
            vdc_real e = s->e[k][j] + dt * ed;
            if (e > p->e_max[k][j] || e < -p->e_max[k][j]) {
                e = vdc_clamp(e, -p->e_max[k][j], p->e_max[k][j]);
                ed = VDC_R(0.0);
                clamped = 1u;
            }
            s->e_ddot[k][j] = edd;
            s->e_dot[k][j] = ed;
            s->e[k][j] = e;
        }
    }
    s->clamped = clamped;
}
