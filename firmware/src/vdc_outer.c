#include "vdc/vdc_outer.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"

#if VDC_ALG5
/* algorithm 5's estimate: the covariance's start and ceiling (K_env in N/mm: up to 100 N/mm is 1e4 of variance;
 * F_0 in N), and the samples it takes before its K^ is used */
#define VDC_ENV_P0_K VDC_R(1.0e4)
#define VDC_ENV_P0_F VDC_R(1.0e2)
#define VDC_ENV_WARMUP 50u
#endif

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
#if VDC_ALG5
    /* until the estimate has learnt, the design point: the paper's gains */
    s->k_hat = (p->env_stiffness_max > VDC_R(0.0)) ? p->env_stiffness_max : p->env_k_max;
    s->alpha_hat = p->alpha;
    s->d0_hat = p->d0;
    s->fd_lim = VDC_R(0.0);
    s->th[0] = s->k_hat / VDC_R(1000.0);
    s->th[1] = VDC_R(0.0);
    s->P[0] = VDC_ENV_P0_K;
    s->P[1] = VDC_R(0.0);
    s->P[2] = VDC_ENV_P0_F;
    s->x0 = VDC_R(0.0);
    s->in_contact = 0u;
    s->learnt = 0u;
#endif
}

#if VDC_ALG5
void vdc_outer_observe(const vdc_outer_params_t *p, vdc_outer_state_t *s, vdc_real F, vdc_real F_d, vdc_real x_n,
                       vdc_real dt)
{
    const vdc_real k_ref = p->env_stiffness_max;
    vdc_real k;
    /* the demand through its rate limit */
    if (p->env_fd_rate > VDC_R(0.0)) {
        const vdc_real step = p->env_fd_rate * dt;
        s->fd_lim += vdc_clamp(F_d - s->fd_lim, -step, step);
    } else {
        s->fd_lim = F_d;
    }
    /* the estimate: F = K (x_n - x0) + F_0, the regressor phi = [1000 (x_n - x0) (mm), 1] (so that both
     * parameters are of order 1 to 100 and the covariance stays well scaled in float) */
    if (F > p->env_f_min && F_d > VDC_R(0.0)) {
        vdc_real phi0;
        vdc_real g0;
        vdc_real g1;
        vdc_real Pp0;
        vdc_real Pp1;
        vdc_real den;
        vdc_real err;
        vdc_real lam;
        if (s->in_contact == 0u) {
            s->x0 = x_n; /* a new contact: its own surface; the stiffness learnt before stays */
            s->th[1] = F;
            s->in_contact = 1u;
        }
        lam = VDC_R(1.0) - dt / p->env_forget;
        lam = vdc_clamp(lam, VDC_R(0.5), VDC_R(1.0));
        phi0 = VDC_R(1000.0) * (x_n - s->x0);
        Pp0 = s->P[0] * phi0 + s->P[1];
        Pp1 = s->P[1] * phi0 + s->P[2];
        den = lam + phi0 * Pp0 + Pp1;
        g0 = Pp0 / den;
        g1 = Pp1 / den;
        err = F - (s->th[0] * phi0 + s->th[1]);
        s->th[0] += g0 * err;
        s->th[1] += g1 * err;
        s->P[0] = vdc_clamp((s->P[0] - g0 * Pp0) / lam, VDC_R(0.0), VDC_ENV_P0_K); /* bounded: no wind-up at rest */
        s->P[2] = vdc_clamp((s->P[2] - g1 * Pp1) / lam, VDC_R(0.0), VDC_ENV_P0_F);
        s->P[1] = vdc_clamp((s->P[1] - g0 * Pp1) / lam, -vdc_sqrt(s->P[0] * s->P[2]), vdc_sqrt(s->P[0] * s->P[2]));
        if (s->learnt < UINT32_MAX) {
            s->learnt++;
        }
        if (s->learnt > VDC_ENV_WARMUP) {
            s->k_hat = vdc_clamp(VDC_R(1000.0) * s->th[0], p->env_k_min, p->env_k_max);
        }
    } else if (F_d <= VDC_R(0.0) && F < p->free_threshold) {
        s->in_contact = 0u; /* free motion: the next contact starts its own x0 */
    } else {
        /* a force below env_f_min, or a contact with no demand: the estimate holds */
    }
    k = s->k_hat;
    /* (66) at K^ relative to (66) at K_ref: alpha keeps the paper's margin */
    s->alpha_hat = (k_ref > VDC_R(0.0)) ? p->alpha * ((p->K + k) * k_ref) / ((p->K + k_ref) * k) : p->alpha;
    /* the contact mode's damping ratio at K^ that of K_ref (d0 >= 1: at least the paper's d(t) floor) */
    if (k_ref > VDC_R(0.0)) {
        const vdc_real d0 = p->d0 * vdc_sqrt((p->K + k) / (p->K + k_ref));
        s->d0_hat = (d0 > VDC_R(1.0)) ? d0 : VDC_R(1.0);
    } else {
        s->d0_hat = p->d0;
    }
}
#endif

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

vdc_status_t vdc_outer_step(const vdc_outer_params_t *p, vdc_outer_state_t *s, vdc_real F, vdc_real F_d_in, vdc_real dt)
{
    vdc_real F_d = F_d_in; /* the demand (30)-(31) act on: algorithm 5's rate-limited one */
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
#if VDC_ALG5
    if (p->env_adapt != 0u) {
        F_d = s->fd_lim; /* algorithm 5: the rate-limited demand (vdc_outer_observe) */
    }
#endif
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
#if VDC_ALG5
            if (p->env_adapt != 0u) {
                /* (31) with the scheduled alpha; without contact at most env_approach */
                vdc_real dpsi = s->alpha_hat * (s->Fd_prev - s->F_prev) / p->K;
                if (p->env_approach > VDC_R(0.0) && s->F_prev < p->free_threshold) {
                    dpsi = vdc_clamp(dpsi, -p->env_approach * dt, p->env_approach * dt);
                }
                psi += dpsi;
            } else
#endif
            {
                psi += p->alpha * (s->Fd_prev - s->F_prev) / p->K; /* (31), error of the previous sample */
            }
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
#if VDC_ALG5
            const vdc_real d0 = (p->env_adapt != 0u) ? s->d0_hat : p->d0; /* algorithm 5: scheduled */
#else
            const vdc_real d0 = p->d0;
#endif
            d = d0 - (d0 - VDC_R(1.0)) * vdc_exp(-p->beta * vdc_fabs(F - s->F_prev)); /* (32) */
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
