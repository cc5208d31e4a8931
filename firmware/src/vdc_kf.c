#include "vdc/vdc_kf.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"

#if VDC_SHAPING
/* The steady-state covariance of one channel for the period dt (the filter's discrete Riccati equation),
 * by the structure-preserving doubling algorithm (Chu, Fan, Lin 2005) on the dual (control) form:
 *   A_0 = F^T, G_0 = H^T H / r, H_0 = Q;  W = I + G_k H_k;
 *   A_{k+1} = A_k W^-1 A_k,  G_{k+1} = G_k + A_k W^-1 G_k A_k^T,  H_{k+1} = H_k + A_k^T H_k W^-1 A_k,
 * H_k -> the a-priori covariance X, quadratically (about 10 steps for section 5's q, r at 1 ms; the plain
 * recursion needs some 1,000 samples). P = the a-posteriori (I - K H) X, as vdc_kf_update leaves it. */
static void kf_steady(vdc_real q, vdc_real r, vdc_real dt, vdc_real P[3])
{
    /* the 2 x 2 matrices row-major, [a0 a1; a2 a3]; G and H stay symmetric (g1 = g2, h1 = h2) */
    vdc_real a0 = VDC_R(1.0), a1 = VDC_R(0.0), a2 = dt, a3 = VDC_R(1.0);
    vdc_real g0 = VDC_R(1.0) / r, g1 = VDC_R(0.0), g3 = VDC_R(0.0);
    vdc_real h0 = (q * dt) * (dt * dt) / VDC_R(3.0), h1 = (q * dt) * dt / VDC_R(2.0), h3 = q * dt;
    int it;
    for (it = 0; it < VDC_KF_SDA_ITER; ++it) {
        /* W = I + G H, its inverse */
        const vdc_real w0 = VDC_R(1.0) + (g0 * h0 + g1 * h1);
        const vdc_real w1 = g0 * h1 + g1 * h3;
        const vdc_real w2 = g1 * h0 + g3 * h1;
        const vdc_real w3 = VDC_R(1.0) + (g1 * h1 + g3 * h3);
        const vdc_real det = w0 * w3 - w1 * w2;
        const vdc_real i0 = w3 / det, i1 = -w1 / det, i2 = -w2 / det, i3 = w0 / det;
        /* M = A W^-1 */
        const vdc_real m0 = a0 * i0 + a1 * i2, m1 = a0 * i1 + a1 * i3;
        const vdc_real m2 = a2 * i0 + a3 * i2, m3 = a2 * i1 + a3 * i3;
        /* T = M G; N = H W^-1 A */
        const vdc_real t0 = m0 * g0 + m1 * g1, t1 = m0 * g1 + m1 * g3;
        const vdc_real t2 = m2 * g0 + m3 * g1, t3 = m2 * g1 + m3 * g3;
        const vdc_real u0 = h0 * i0 + h1 * i2, u1 = h0 * i1 + h1 * i3;
        const vdc_real u2 = h1 * i0 + h3 * i2, u3 = h1 * i1 + h3 * i3;
        const vdc_real n0 = u0 * a0 + u1 * a2, n1 = u0 * a1 + u1 * a3;
        const vdc_real n2 = u2 * a0 + u3 * a2, n3 = u2 * a1 + u3 * a3;
        const vdc_real h0_before = h0;
        /* A <- M A; G <- G + T A^T; H <- H + A^T N (symmetric: the upper triangle) */
        const vdc_real b0 = m0 * a0 + m1 * a2, b1 = m0 * a1 + m1 * a3;
        const vdc_real b2 = m2 * a0 + m3 * a2, b3 = m2 * a1 + m3 * a3;
        g0 += t0 * a0 + t1 * a1;
        g1 += t0 * a2 + t1 * a3;
        g3 += t2 * a2 + t3 * a3;
        h0 += a0 * n0 + a2 * n2;
        h1 += a0 * n1 + a2 * n3;
        h3 += a1 * n1 + a3 * n3;
        a0 = b0;
        a1 = b1;
        a2 = b2;
        a3 = b3;
        if (h0 == h0_before) {                  /* converged to the last bit of vdc_real */
            break;
        }
    }
    {
        const vdc_real S = h0 + r, K0 = h0 / S, K1 = h1 / S;
        P[0] = (VDC_R(1.0) - K0) * h0;
        P[1] = (VDC_R(1.0) - K0) * h1;
        P[2] = h3 - K1 * h1;
    }
}

#endif /* VDC_SHAPING */

void vdc_kf_reset(const vdc_kf_params_t *p, vdc_kf_state_t *s)
{
    int c;
    for (c = 0; c < VDC_KF_MAX_CH; ++c) {
        s->x[c][0] = VDC_R(0.0);
        s->x[c][1] = VDC_R(0.0);
        s->P[c][0] = VDC_R(0.0);
        s->P[c][1] = VDC_R(0.0);
        s->P[c][2] = VDC_R(0.0);
        s->rejected[c] = 0u;
    }
    s->gated = 0u;
    s->warm_start = 0u;
#if VDC_SHAPING
    if (p->dt_steady > VDC_R(0.0)) {
        for (c = 0; c < VDC_N_CH(p->n_ch); ++c) {
            kf_steady(p->q[c], p->r[c], p->dt_steady, s->P[c]);
        }
    }
#else
    (void)p;
#endif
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
    if (!VDC_SHAPING && (p->dt_steady != VDC_R(0.0) || p->gate != VDC_R(0.0))) {
        return VDC_ERR_PRESET; /* the steady start and the gate are compiled out of this preset (vdc_config.h) */
    }
    vdc_kf_reset(p, s);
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
            if (s->warm_start != 0u) {
                s->P[c][0] = p->r[c]; /* a force already under way: its rate is not known to differ from 0 */
                s->P[c][1] = VDC_R(0.0);
                s->P[c][2] = VDC_R(0.0);
            } else if (!VDC_SHAPING || !(p->dt_steady > VDC_R(0.0))) {
                s->P[c][0] = p->r[c];
                s->P[c][1] = VDC_R(0.0);
                s->P[c][2] = p->p0_rate;
            } else {
                /* P is the steady state, from vdc_kf_reset */
            }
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
        y = z[c] - x0;
#if VDC_SHAPING
        /* the innovation gate: a sample beyond gate standard deviations of y is not taken; the channel keeps its
         * prediction and its predicted covariance. The gate then stays open: the samples after it are taken
         * until one lies within the gate again, so a spike costs one sample and a lasting change is followed */
        if (p->gate > VDC_R(0.0) && s->started > VDC_KF_GATE_WARMUP) {
            const int beyond = (y * y > (p->gate * p->gate) * S) ? 1 : 0;
            if (beyond && s->rejected[c] == 0u) {
                s->rejected[c] = 1u;
                s->gated++;
                s->x[c][0] = x0;
                s->P[c][0] = P00;
                s->P[c][1] = P01;
                s->P[c][2] = P11;
                out[c] = x0;
                continue;
            }
            if (!beyond) {
                s->rejected[c] = 0u;
            }
        }
#endif
        K0 = P00 / S;
        K1 = P01 / S;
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
    if (s->started < UINT32_MAX) {
        s->started++;
    }
}
