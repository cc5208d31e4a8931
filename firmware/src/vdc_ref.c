#include "vdc/vdc_ref.h"
#include "vdc_linalg.h"

vdc_status_t vdc_cycloid_init(const vdc_cycloid_params_t *p)
{
    int j, k;
    if (p == NULL) {
        return VDC_ERR_NULL;
    }
    if (p->n_wp < 2u || p->n_wp > VDC_REF_MAX_WP) {
        return VDC_ERR_DIM;
    }
    if (!vdc_isfinite(p->t0)) {
        return VDC_ERR_PARAM_NONFINITE;
    }
    for (j = 0; j < (int)p->n_wp; ++j) {
        for (k = 0; k < VDC_REF_DIM; ++k) {
            if (!vdc_isfinite(p->wp[j][k])) {
                return VDC_ERR_PARAM_NONFINITE;
            }
        }
        if (j + 1 < (int)p->n_wp) {
            if (!vdc_isfinite(p->T[j])) {
                return VDC_ERR_PARAM_NONFINITE;
            }
            if (!(p->T[j] > VDC_R(0.0))) {
                return VDC_ERR_SCHEDULE;
            }
        }
    }
    return VDC_OK;
}

void vdc_cycloid_eval(const vdc_cycloid_params_t *p, vdc_real t, vdc_real x[VDC_REF_DIM], vdc_real xd[VDC_REF_DIM],
                      vdc_real xdd[VDC_REF_DIM])
{
    vdc_real ts = p->t0;
    int j, k;
    int seg = -1;
    vdc_real tau = VDC_R(0.0);
    for (j = 0; j + 1 < (int)p->n_wp; ++j) {
        if (t < ts + p->T[j]) {
            seg = j;
            tau = t - ts;
            break;
        }
        ts += p->T[j];
    }
    if (t < p->t0 || seg < 0) { /* hold an end point */
        const int w = (t < p->t0) ? 0 : ((int)p->n_wp - 1);
        for (k = 0; k < VDC_REF_DIM; ++k) {
            if (x != NULL) {
                x[k] = p->wp[w][k];
            }
            if (xd != NULL) {
                xd[k] = VDC_R(0.0);
            }
            if (xdd != NULL) {
                xdd[k] = VDC_R(0.0);
            }
        }
        return;
    }
    {
        const vdc_real T = p->T[seg];
        const vdc_real om = VDC_R(2.0) * VDC_PI / T;
        vdc_real sn, cs;
        vdc_sincos(om * tau, &sn, &cs);
        for (k = 0; k < VDC_REF_DIM; ++k) {
            const vdc_real r = (p->wp[seg + 1][k] - p->wp[seg][k]) / T;
            if (x != NULL) {
                x[k] = p->wp[seg][k] + r * (tau - sn / om);
            }
            if (xd != NULL) {
                xd[k] = r * (VDC_R(1.0) - cs);
            }
            if (xdd != NULL) {
                xdd[k] = r * om * sn;
            }
        }
    }
}

vdc_status_t vdc_schedule_init(const vdc_schedule_params_t *p)
{
    int k;
    if (p == NULL) {
        return VDC_ERR_NULL;
    }
    if (p->n < 1u || p->n > VDC_REF_MAX_STEPS) {
        return VDC_ERR_DIM;
    }
    for (k = 0; k < (int)p->n; ++k) {
        if (!vdc_isfinite(p->t[k]) || !vdc_isfinite(p->value[k])) {
            return VDC_ERR_PARAM_NONFINITE;
        }
        if (k > 0 && !(p->t[k] > p->t[k - 1])) {
            return VDC_ERR_SCHEDULE;
        }
    }
#if VDC_SHAPING
    if (!vdc_isfinite(p->ramp)) {
        return VDC_ERR_PARAM_NONFINITE;
    }
    if (p->ramp < VDC_R(0.0)) {
        return VDC_ERR_SCHEDULE;
    }
    for (k = 1; k < (int)p->n; ++k) { /* a blend ends before the next step */
        if (p->ramp > p->t[k] - p->t[k - 1]) {
            return VDC_ERR_SCHEDULE;
        }
    }
#else
    if (p->ramp != VDC_R(0.0)) {
        return VDC_ERR_PRESET; /* the blend is compiled out of this preset (vdc_config.h) */
    }
#endif
    return VDC_OK;
}

vdc_real vdc_schedule_eval(const vdc_schedule_params_t *p, vdc_real t)
{
    vdc_real v = p->value[0];
    int k, last = 0;
    for (k = 1; k < (int)p->n; ++k) { /* the times increase (vdc_schedule_init): the first later one ends it */
        if (!(t >= p->t[k])) {
            break;
        }
        v = p->value[k];
        last = k;
    }
#if VDC_SHAPING
    if (last > 0 && p->ramp > VDC_R(0.0)) {
        const vdc_real u = (t - p->t[last]) / p->ramp;
        if (u < VDC_R(1.0)) {
            const vdc_real two_pi = VDC_R(2.0) * VDC_PI;
            const vdc_real prev = p->value[last - 1];
            v = prev + (v - prev) * (u - vdc_sin(two_pi * u) / two_pi);
        }
    }
#else
    (void)last;
#endif
    return v;
}
