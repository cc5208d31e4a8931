#include "vdc/vdc_ifc.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"

void vdc_ifc_reset(vdc_ifc_state_t *s)
{
    int k, j;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (j = 0; j < VDC_TASK_MAX; ++j) {
            s->z[k][j] = VDC_R(0.0);
            s->u[k][j] = VDC_R(0.0);
        }
    }
    s->clamped = 0u;
}

vdc_status_t vdc_ifc_init(const vdc_ifc_params_t *p, vdc_ifc_state_t *s)
{
    vdc_param_dims_t d = {{0u, 0u}, 0u, 0u, 0u};
    vdc_status_t st;
    if (p == NULL || s == NULL) {
        return VDC_ERR_NULL;
    }
    s->initialised = 0u;
    d.m = p->m;
    st = vdc_param_check(VDC_PB_IFC, p, &d, NULL); /* the ranges: vdc_params.def */
    if (st != VDC_OK) {
        return st;
    }
    if (VDC_FIXED_DIMS && ((int)p->m != VDC_TASK_MAX)) {
        return VDC_ERR_PRESET; /* the preset's loops run over its fixed dimensions (vdc_config.h) */
    }
    vdc_ifc_reset(s);
    s->initialised = 1u;
    return VDC_OK;
}

vdc_status_t vdc_ifc_step(const vdc_ifc_params_t *p, vdc_ifc_state_t *s, const vdc_real FI[VDC_NARMS][VDC_TASK_MAX],
                          const vdc_real FId[VDC_NARMS][VDC_TASK_MAX], vdc_real dt, vdc_real u[VDC_NARMS][VDC_TASK_MAX])
{
    if (p == NULL || s == NULL || FI == NULL || FId == NULL || u == NULL) {
        return VDC_ERR_NULL;
    }
    if (s->initialised == 0u) {
        return VDC_ERR_NOT_INITIALISED;
    }
    if (!vdc_isfinite(dt) || dt < VDC_R(0.0)) {
        return VDC_ERR_DT;
    }
    vdc_ifc_update(p, s, FI, FId, dt, u);
    return VDC_OK;
}

void vdc_ifc_update(const vdc_ifc_params_t *p, vdc_ifc_state_t *s, const vdc_real (*FI)[VDC_TASK_MAX],
                    const vdc_real (*FId)[VDC_TASK_MAX], vdc_real dt, vdc_real (*u)[VDC_TASK_MAX])
{
    int k, j;
    uint32_t clamped = 0u;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (j = 0; j < VDC_N_TASK(p->m); ++j) {
            const vdc_real err = FId[k][j] - FI[k][j];
            vdc_real z = s->z[k][j] + dt * p->Ki[k][j] * err;
            if (z > p->z_max[k][j] || z < -p->z_max[k][j]) {
                z = vdc_clamp(z, -p->z_max[k][j], p->z_max[k][j]);
                clamped = 1u;
            }
            s->z[k][j] = z;
            s->u[k][j] = FId[k][j] + p->Kp[k][j] * err + z; /* Eq. (28) */
            u[k][j] = s->u[k][j];
        }
    }
    s->clamped = clamped;
}
