/* The spatial form of the VDC link block (vdc_link.h): the 10-parameter regressor and the forward and
 * backward recursions over 6-D twists and wrenches. A file of its own so that the target builds can compile
 * it with -O3 and the planar form (vdc_link.c) with the library's -O2 or -Os (firmware/targets/common/opt.mk:
 * each is measured better so). Not in the planar preset. */
#include "vdc/vdc_link.h"
#include "vdc_linalg.h"
#include "vdc_link_spatial.h"

#if VDC_SPATIAL

/* ---------------------------------------------------------------- regressor */

/* The spatial regressor's nonzero blocks, the same values as vdc_link_regressor_spatial:
 *   Y = [u, A, 0; 0, -S(u), N]  (rows f then n; columns m | h | Ixx Iyy Izz Ixy Ixz Iyz)
 * u = a + w x v_r (3), A = S(al) + S(w) S(wr) (3 x 3, row-major), N = L(al) + S(wr) L(w) (3 x 6) */
static void regressor_blocks(const vdc_real Vrd[6], const vdc_real Vr[6], const vdc_real w[3], vdc_real u[3],
                             vdc_real A[9], vdc_real N[18])
{
    const vdc_real *a = &Vrd[0], *al = &Vrd[3], *v = &Vr[0], *wr = &Vr[3];
    vdc_real wxv[3];
    int k, r, c;
    vdc_v3_cross(w, v, wxv); /* regressor_blocks */
    for (k = 0; k < 3; ++k) {
        u[k] = a[k] + wxv[k];
    }
    {
        const vdc_real d = vdc_v3_dot(w, wr);
        for (r = 0; r < 3; ++r) {
            for (c = 0; c < 3; ++c) {
                A[3 * r + c] = wr[r] * w[c] - ((r == c) ? d : VDC_R(0.0));
            }
        }
        A[1] -= al[2];
        A[2] += al[1];
        A[3] += al[2];
        A[5] -= al[0];
        A[6] -= al[1];
        A[7] += al[0];
    }
    {
        /* N = L(al) + S(wr) L(w), column by column (L(x) columns: (x0,0,0) (0,x1,0) (0,0,x2) (x1,x0,0) (x2,0,x0)
         * (0,x2,x1)); the terms the full form multiplies by zero are left out */
        N[0] = al[0];
        N[6] = wr[2] * w[0];
        N[12] = -(wr[1] * w[0]);
        N[1] = -(wr[2] * w[1]);
        N[7] = al[1];
        N[13] = wr[0] * w[1];
        N[2] = wr[1] * w[2];
        N[8] = -(wr[0] * w[2]);
        N[14] = al[2];
        N[3] = al[1] - wr[2] * w[0];
        N[9] = al[0] + wr[2] * w[1];
        N[15] = wr[0] * w[0] - wr[1] * w[1];
        N[4] = al[2] + wr[1] * w[0];
        N[10] = wr[2] * w[2] - wr[0] * w[0];
        N[16] = al[0] - wr[1] * w[2];
        N[5] = wr[1] * w[1] - wr[2] * w[2];
        N[11] = al[2] - wr[0] * w[1];
        N[17] = al[1] + wr[0] * w[2];
    }
}

void vdc_link_regressor_spatial(const vdc_real Vrd[6], const vdc_real Vr[6], const vdc_real w[3], vdc_real Y[60])
{
    vdc_real u[3], A[9], N[18];
    int k, r, c;
    for (k = 0; k < 60; ++k) {
        Y[k] = VDC_R(0.0);
    }
    regressor_blocks(Vrd, Vr, w, u, A, N);
    for (r = 0; r < 3; ++r) {
        Y[r * 10] = u[r];                         /* column 0 (m): f = a + w x v_r */
        for (c = 0; c < 3; ++c) {
            Y[r * 10 + 1 + c] = A[3 * r + c];     /* columns 1..3 (h): f = (S(al) + S(w) S(wr)) h */
        }
        for (c = 0; c < 6; ++c) {
            Y[(3 + r) * 10 + 4 + c] = N[6 * r + c]; /* columns 4..9 (I): n = L(al) + S(wr) L(w) */
        }
    }
    /* n = -S(u) h: [0 u2 -u1; -u2 0 u0; u1 -u0 0] */
    Y[3 * 10 + 2] = u[2];
    Y[3 * 10 + 3] = -u[1];
    Y[4 * 10 + 1] = -u[2];
    Y[4 * 10 + 3] = u[0];
    Y[5 * 10 + 1] = u[1];
    Y[5 * 10 + 2] = -u[0];
}


/* ------------------------------------------------------------- recursions */

/* out = T in, T = [R^T, -R^T S(p); 0, R^T] */
static void twist_transform(const vdc_real R[9], const vdc_real p[3], const vdc_real in[6], vdc_real out[6])
{
    vdc_real t[3];
    vdc_v3_cross(&in[3], p, t); /* w x p */
    t[0] += in[0];
    t[1] += in[1];
    t[2] += in[2];
    vdc_m3_tvec(R, t, &out[0]);
    vdc_m3_tvec(R, &in[3], &out[3]);
}

/* out = T^T in: f' = R f, n' = R n + p x (R f) */
static void wrench_transform(const vdc_real R[9], const vdc_real p[3], const vdc_real in[6], vdc_real out[6])
{
    vdc_real f[3], n[3], pxf[3];
    vdc_m3_vec(R, &in[0], f);
    vdc_m3_vec(R, &in[3], n);
    vdc_v3_cross(p, f, pxf);
    out[0] = f[0];
    out[1] = f[1];
    out[2] = f[2];
    out[3] = n[0] + pxf[0];
    out[4] = n[1] + pxf[1];
    out[5] = n[2] + pxf[2];
}


void vdc_link_update_spatial(const vdc_link_params_t *p, const vdc_arm_params_t *arm, const vdc_kin_state_t *ks,
                             const vdc_real *qd, const vdc_real *qd_r, const vdc_real *qdd_r, const vdc_real *F_tip,
                             vdc_real dt, vdc_link_state_t *s, vdc_real *tau)
{
    const int n = (int)arm->n_dof;
    vdc_real V[6] = {0}, Vr[6] = {0}, Vrd[6];
    vdc_real Fnext[6];
    int i, k;
    uint32_t clamped = 0u;
    /* line 3: base at rest, gravity as base acceleration */
    {
        vdc_real g0[3];
        vdc_m3_tvec(arm->base_R, p->gravity, g0);
        Vrd[0] = -g0[0];
        Vrd[1] = -g0[1];
        Vrd[2] = -g0[2];
        Vrd[3] = VDC_R(0.0);
        Vrd[4] = VDC_R(0.0);
        Vrd[5] = VDC_R(0.0);
    }
    /* lines 4-8: forward recursion */
    for (i = 0; i < n; ++i) {
        const vdc_real *R = ks->R_rel[i];
        const vdc_real *pp = arm->joint_p[i];
        vdc_real TVr[6], TVrd[6];
        twist_transform(R, pp, V, s->V[i]);
        s->V[i][5] += qd[i];                                   /* line 5 */
        twist_transform(R, pp, Vr, TVr);
        twist_transform(R, pp, Vrd, TVrd);
        for (k = 0; k < 6; ++k) {
            s->Vr[i][k] = TVr[k];
        }
        s->Vr[i][5] += qd_r[i];                                /* line 6 */
        /* line 7: Td V_r = -qd_i [e_z x (T V_r)_lin; e_z x (T V_r)_ang] */
        s->Vrd[i][0] = TVrd[0] + qd[i] * TVr[1];
        s->Vrd[i][1] = TVrd[1] - qd[i] * TVr[0];
        s->Vrd[i][2] = TVrd[2];
        s->Vrd[i][3] = TVrd[3] + qd[i] * TVr[4];
        s->Vrd[i][4] = TVrd[4] - qd[i] * TVr[3];
        s->Vrd[i][5] = TVrd[5] + qdd_r[i];
        for (k = 0; k < 6; ++k) {
            V[k] = s->V[i][k];
            Vr[k] = s->Vr[i][k];
            Vrd[k] = s->Vrd[i][k];
        }
    }
    /* line 3: F_{n+1,r}: tip wrench from world axes to the tool frame, then to frame n */
    {
        vdc_real Fe[6];
        for (k = 0; k < 6; ++k) {
            Fe[k] = VDC_R(0.0);
        }
        if (F_tip != NULL) {
            vdc_m3_tvec(ks->Re, &F_tip[0], &Fe[0]);
            vdc_m3_tvec(ks->Re, &F_tip[3], &Fe[3]);
        }
        wrench_transform(arm->tool_R, arm->tool_p, Fe, Fnext);
    }
    /* lines 9-14: backward recursion */
    for (i = n - 1; i >= 0; --i) {
        vdc_real u[3], A[9], N[18], e[6], Fstar[6];
        const vdc_real *w = &s->V[i][3];
        const vdc_real *th = s->theta[i];
        int c;
        /* the regressor's 36 nonzero entries of 60: the products by its known zeros are not formed */
        regressor_blocks(s->Vrd[i], s->Vr[i], w, u, A, N);
        for (k = 0; k < 6; ++k) {
            e[k] = s->Vr[i][k] - s->V[i][k];
        }
        /* line 10: F* = Y theta + K_D (V_r - V), column by column as the full product adds them */
        for (k = 0; k < 3; ++k) {
            Fstar[k] = p->KD[i][k] * e[k] + u[k] * th[0] + A[3 * k] * th[1] + A[3 * k + 1] * th[2] + A[3 * k + 2] * th[3];
        }
        Fstar[3] = p->KD[i][3] * e[3] + u[2] * th[2] - u[1] * th[3];
        Fstar[4] = p->KD[i][4] * e[4] - u[2] * th[1] + u[0] * th[3];
        Fstar[5] = p->KD[i][5] * e[5] + u[1] * th[1] - u[0] * th[2];
        for (k = 0; k < 3; ++k) {
            for (c = 0; c < 6; ++c) {
                Fstar[3 + k] += N[6 * k + c] * th[4 + c];
            }
        }
        if (p->adapt != 0u) {                                   /* line 11: theta += dt P Y^T e, projected */
            vdc_real g[VDC_LINK_NP_SPATIAL];
            vdc_real *t = s->theta[i];
            const vdc_real *P = p->P[i], *lo = p->theta_min[i], *hi = p->theta_max[i];
            int j;
            g[0] = u[0] * e[0] + u[1] * e[1] + u[2] * e[2];
            g[1] = A[0] * e[0] + A[3] * e[1] + A[6] * e[2] - u[2] * e[4] + u[1] * e[5];
            g[2] = A[1] * e[0] + A[4] * e[1] + A[7] * e[2] + u[2] * e[3] - u[0] * e[5];
            g[3] = A[2] * e[0] + A[5] * e[1] + A[8] * e[2] - u[1] * e[3] + u[0] * e[4];
            for (c = 0; c < 6; ++c) {
                g[4 + c] = N[c] * e[3] + N[6 + c] * e[4] + N[12 + c] * e[5];
            }
            for (j = 0; j < VDC_LINK_NP_SPATIAL; ++j) {
                t[j] = vdc_project(t[j] + dt * P[j] * g[j], lo[j], hi[j], &clamped);
            }
        }
        for (k = 0; k < 6; ++k) {                               /* line 12 */
            s->Fr[i][k] = Fnext[k] + Fstar[k];
        }
        tau[i] = s->Fr[i][5];                                   /* line 13 */
        wrench_transform(ks->R_rel[i], arm->joint_p[i], s->Fr[i], Fnext);
    }
    s->clamped = clamped;
}

/* the planar regressor's nonzero entries (vdc_link_regressor_planar: Y[3] = Y[7] = Y[8] = 0) */

#endif /* VDC_SPATIAL */
