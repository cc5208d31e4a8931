#include "vdc/vdc_outer.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"

vdc_real vdc_outer_alpha_bound(const vdc_outer_params_t *p)
{
    const vdc_real c = VDC_R(2.0) * p->dt_nominal * vdc_sqrt(p->K * p->H); /* 2 dt sqrt(K_o H_o) = dt D_o,min */
    if (p->env_stiffness_max > VDC_R(0.0)) {
        return c * (p->K + p->env_stiffness_max) / ((p->H + c) * p->env_stiffness_max); /* (66) */
    }
    return c / (p->H + c); /* K_env -> infinity */
}

void vdc_outer_reset(const vdc_outer_params_t *p, vdc_outer_state_t *s)
{
    s->e = VDC_R(0.0);
    s->e_dot = VDC_R(0.0);
    s->e_ddot = VDC_R(0.0);
    s->psi = VDC_R(0.0);
    s->d = VDC_R(1.0);
    s->D = VDC_R(2.0) * vdc_sqrt(p->K * p->H);
    s->F_prev = VDC_R(0.0);
    s->Fd_prev = VDC_R(0.0);
    s->have_prev = 0u;
    s->clamped = 0u;
}

vdc_status_t vdc_outer_init(const vdc_outer_params_t *p, vdc_outer_state_t *s, vdc_real *bound)
{
    const vdc_param_dims_t d = {{0u, 0u}, 0u, 0u, 0u};
    vdc_status_t st;
    if (p == NULL || s == NULL) {
        return VDC_ERR_NULL;
    }
    s->initialised = 0u;
    if (!vdc_isfinite(p->alpha)) {
        return VDC_ERR_PARAM_NONFINITE; /* also when psi is not adapted */
    }
    st = vdc_param_check(VDC_PB_OUTER, p, &d, NULL); /* the ranges, alpha's Eq. (66): vdc_params.def */
    if (bound != NULL && (st == VDC_OK || st == VDC_ERR_ALPHA_BOUND)) {
        *bound = vdc_outer_alpha_bound(p); /* the other parameters are in range: the bound means something */
    }
    if (st != VDC_OK) {
        return st;
    }
#if !VDC_LAW_FILTERS
    if (p->d_tau > VDC_R(0.0)) {
        return VDC_ERR_PRESET; /* the planar preset has no low-pass on d(t) */
    }
#endif
    vdc_outer_reset(p, s);
    s->initialised = 1u;
    return VDC_OK;
}

vdc_status_t vdc_outer_step(const vdc_outer_params_t *p, vdc_outer_state_t *s, vdc_real F, vdc_real F_d, vdc_real dt)
{
    vdc_real edd, ed, e;
    uint32_t clamped = 0u;
    uint32_t free_motion;
    if (p == NULL || s == NULL) {
        return VDC_ERR_NULL;
    }
    if (s->initialised == 0u) {
        return VDC_ERR_NOT_INITIALISED;
    }
    if (!vdc_isfinite(dt) || dt < VDC_R(0.0)) {
        return VDC_ERR_DT;
    }
    if (!vdc_isfinite(F) || !vdc_isfinite(F_d)) {
        return VDC_ERR_INPUT_NONFINITE;
    }
    free_motion = (p->release_rate > VDC_R(0.0) && F_d <= VDC_R(0.0) && F < p->free_threshold) ? 1u : 0u;
    if (s->have_prev == 0u) {
        s->F_prev = F;
        s->Fd_prev = F_d;
        s->have_prev = 1u;
    }
    if (p->adapt_psi != 0u) {
        vdc_real psi = s->psi;
        if (p->release_rate > VDC_R(0.0) && F_d <= VDC_R(0.0)) {
            /* Release (ours, docs/conventions.md): with no force wanted there
             * is no environment position to learn; psi relaxes to 0, so the
             * offset learnt in contact does not shift the free-motion path
             * and a touch while F_d = 0 does not wind psi up. */
            const vdc_real k = VDC_R(1.0) - p->release_rate * dt;
            psi *= (k > VDC_R(0.0)) ? k : VDC_R(0.0);
        } else {
            psi += p->alpha * (s->Fd_prev - s->F_prev) / p->K; /* (31), error of the previous sample */
        }
        if (psi > p->psi_max || psi < -p->psi_max) {
            psi = vdc_clamp(psi, -p->psi_max, p->psi_max);
            clamped = 1u;
        }
        s->psi = psi;
    } else {
        s->psi = VDC_R(0.0);
    }
    {
        vdc_real d = VDC_R(1.0); /* in free motion (release on) d = 1, so e follows psi back quickly */
        if (p->dyn_damping != 0u && free_motion == 0u) {
            d = p->d0 - (p->d0 - VDC_R(1.0)) * vdc_exp(-p->beta * vdc_fabs(F - s->F_prev)); /* (32) */
        }
#if VDC_LAW_FILTERS
        if (p->d_tau > VDC_R(0.0)) {
            /* ours (docs/spatial.md): (32) of a noisy force's sample difference jumps between 1 and d0 from one
             * cycle to the next; the low-pass (backward Euler, time constant d_tau) keeps D_o from chattering */
            d = s->d + (vdc_lowpass_gain(p->d_tau, dt) * (d - s->d));
        }
#endif
        s->d = d;
    }
    s->D = VDC_R(2.0) * s->d * vdc_sqrt(p->K * p->H); /* (33) */
    edd = (F - F_d - s->D * s->e_dot - p->K * (s->e + s->psi)) / p->H; /* (30) */
    ed = s->e_dot + dt * edd;
    e = s->e + dt * ed;
    if (e > p->e_max || e < -p->e_max) {
        e = vdc_clamp(e, -p->e_max, p->e_max);
        ed = VDC_R(0.0);
        clamped = 1u;
    }
    s->e_ddot = edd;
    s->e_dot = ed;
    s->e = e;
    s->F_prev = F;
    s->Fd_prev = F_d;
    s->clamped = clamped;
    return VDC_OK;
}
