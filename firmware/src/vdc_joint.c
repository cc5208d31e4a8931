#include "vdc/vdc_joint.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"

void vdc_joint_reset(const vdc_joint_params_t *p, vdc_joint_state_t *s)
{
    int i, j;
    for (i = 0; i < VDC_MAX_DOF; ++i) {
        for (j = 0; j < VDC_JOINT_NP; ++j) {
            s->theta[i][j] = (i < (int)p->n_dof) ? p->theta0[i][j] : VDC_R(0.0);
        }
    }
    s->clamped = 0u;
}

vdc_status_t vdc_joint_init(const vdc_joint_params_t *p, vdc_joint_state_t *s)
{
    vdc_param_dims_t d = {{0u, 0u}, 0u, 0u, 0u};
    vdc_status_t st;
    if (p == NULL || s == NULL) {
        return VDC_ERR_NULL;
    }
    s->initialised = 0u;
    d.n[0] = p->n_dof;
    st = vdc_param_check(VDC_PB_JOINT, p, &d, NULL); /* the ranges: vdc_params.def */
    if (st != VDC_OK) {
        return st;
    }
    if (VDC_FIXED_DIMS && ((int)p->n_dof != VDC_MAX_DOF)) {
        return VDC_ERR_PRESET; /* the preset's loops run over its fixed dimensions (vdc_config.h) */
    }
    vdc_joint_reset(p, s);
    s->initialised = 1u;
    return VDC_OK;
}


vdc_status_t vdc_joint_step(const vdc_joint_params_t *p, vdc_joint_state_t *s, const vdc_real *qd,
                            const vdc_real *qd_r, const vdc_real *qdd_r, vdc_real dt, vdc_real *tau_star)
{
    if (p == NULL || s == NULL || qd == NULL || qd_r == NULL || qdd_r == NULL || tau_star == NULL) {
        return VDC_ERR_NULL;
    }
    if (s->initialised == 0u) {
        return VDC_ERR_NOT_INITIALISED;
    }
    if (!vdc_isfinite(dt) || dt < VDC_R(0.0)) {
        return VDC_ERR_DT;
    }
    vdc_joint_update(p, s, qd, qd_r, qdd_r, dt, tau_star);
    return VDC_OK;
}

void vdc_joint_update(const vdc_joint_params_t *p, vdc_joint_state_t *s, const vdc_real *qd,
                      const vdc_real *qd_r, const vdc_real *qdd_r, vdc_real dt, vdc_real *tau_star)
{
    int i;
    uint32_t clamped = 0u;
    for (i = 0; i < VDC_N_DOF(p->n_dof); ++i) {
        /* (14): Y = [qdd_r, sgn(qd_r), qd_r, 1], theta = [B, k_c, k_v, c] */
        const vdc_real y0 = qdd_r[i], y1 = vdc_sign_sat(qd_r[i], p->sgn_eps), y2 = qd_r[i];
        const vdc_real e = qd_r[i] - qd[i];
        vdc_real *th = s->theta[i];
        tau_star[i] = p->kd[i] * e + y0 * th[0] + y1 * th[1] + y2 * th[2] + th[3]; /* (20) */
        if (p->adapt != 0u) { /* (21), projected onto [theta_min, theta_max] */
            const vdc_real *P = p->P[i], *lo = p->theta_min[i], *hi = p->theta_max[i];
            th[0] = vdc_project(th[0] + dt * P[0] * y0 * e, lo[0], hi[0], &clamped);
            th[1] = vdc_project(th[1] + dt * P[1] * y1 * e, lo[1], hi[1], &clamped);
            th[2] = vdc_project(th[2] + dt * P[2] * y2 * e, lo[2], hi[2], &clamped);
            th[3] = vdc_project(th[3] + dt * P[3] * e, lo[3], hi[3], &clamped);
        }
    }
    s->clamped = clamped;
}
