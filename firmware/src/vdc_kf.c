#include "vdc/vdc_kf.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"

void vdc_kf_reset(vdc_kf_state_t *s)
{
    int c;
    for (c = 0; c < VDC_KF_MAX_CH; ++c) {
        s->x[c][0] = VDC_R(0.0);
        s->x[c][1] = VDC_R(0.0);
        s->P[c][0] = VDC_R(0.0);
        s->P[c][1] = VDC_R(0.0);
        s->P[c][2] = VDC_R(0.0);
    }
    s->started = 0u;
}

vdc_status_t vdc_kf_init(const vdc_kf_params_t *p, vdc_kf_state_t *s)
{
    vdc_param_dims_t d = {{0u, 0u}, 0u, 0u, 0u};
    vdc_status_t st;
    if (p == NULL || s == NULL) {
        return VDC_ERR_NULL;
    }
    s->initialised = 0u;
    d.nch = p->n_ch;
    st = vdc_param_check(VDC_PB_KF, p, &d, NULL); /* the ranges: vdc_params.def */
    if (st != VDC_OK) {
        return st;
    }
    if (VDC_FIXED_DIMS && ((int)p->n_ch != VDC_KF_MAX_CH)) {
        return VDC_ERR_PRESET; /* the preset's loops run over its fixed dimensions (vdc_config.h) */
    }
    vdc_kf_reset(s);
    s->initialised = 1u;
    return VDC_OK;
}

vdc_status_t vdc_kf_step(const vdc_kf_params_t *p, vdc_kf_state_t *s, const vdc_real *z, vdc_real dt, vdc_real *out)
{
    int c;
    if (p == NULL || s == NULL || z == NULL || out == NULL) {
        return VDC_ERR_NULL;
    }
    if (s->initialised == 0u) {
        return VDC_ERR_NOT_INITIALISED;
    }
    if (!vdc_isfinite(dt) || dt < VDC_R(0.0)) {
        return VDC_ERR_DT;
    }
    for (c = 0; c < (int)p->n_ch; ++c) {
        if (!vdc_isfinite(z[c])) {
            return VDC_ERR_INPUT_NONFINITE;
        }
    }
    vdc_kf_update(p, s, z, dt, out);
    return VDC_OK;
}

void vdc_kf_update(const vdc_kf_params_t *p, vdc_kf_state_t *s, const vdc_real *z, vdc_real dt, vdc_real *out)
{
    int c;
    if (s->started == 0u) {
        for (c = 0; c < VDC_N_CH(p->n_ch); ++c) {
            s->x[c][0] = z[c];
            s->x[c][1] = VDC_R(0.0);
            s->P[c][0] = p->r[c];
            s->P[c][1] = VDC_R(0.0);
            s->P[c][2] = p->p0_rate;
            out[c] = z[c];
        }
        s->started = 1u;
        return;
    }
    for (c = 0; c < VDC_N_CH(p->n_ch); ++c) {
        const vdc_real q = p->q[c];
        const vdc_real dt2 = dt * dt;
        vdc_real P00 = s->P[c][0], P01 = s->P[c][1], P11 = s->P[c][2];
        vdc_real x0 = s->x[c][0] + dt * s->x[c][1], x1 = s->x[c][1];
        vdc_real S, K0, K1, y;
        /* predict */
        P00 = P00 + VDC_R(2.0) * dt * P01 + dt2 * P11 + q * dt2 * dt / VDC_R(3.0);
        P01 = P01 + dt * P11 + q * dt2 / VDC_R(2.0);
        P11 = P11 + q * dt;
        /* update */
        S = P00 + p->r[c];
        K0 = P00 / S;
        K1 = P01 / S;
        y = z[c] - x0;
        x0 += K0 * y;
        x1 += K1 * y;
        P11 = P11 - K1 * P01;
        P01 = (VDC_R(1.0) - K0) * P01;
        P00 = (VDC_R(1.0) - K0) * P00;
        s->x[c][0] = x0;
        s->x[c][1] = x1;
        s->P[c][0] = P00;
        s->P[c][1] = P01;
        s->P[c][2] = P11;
        out[c] = x0;
    }
}
