#include "vdc/vdc_link.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"

#define PLANAR_TOL VDC_R(1e-6)

int vdc_link_nparam(uint8_t form)
{
    return (form == (uint8_t)VDC_FORM_PLANAR) ? VDC_LINK_NP_PLANAR : VDC_LINK_NP_SPATIAL;
}

static int rot_is_z(const vdc_real R[9])
{
    return (vdc_fabs(R[8] - VDC_R(1.0)) < PLANAR_TOL) && (vdc_fabs(R[2]) < PLANAR_TOL) &&
           (vdc_fabs(R[5]) < PLANAR_TOL) && (vdc_fabs(R[6]) < PLANAR_TOL) && (vdc_fabs(R[7]) < PLANAR_TOL);
}

static int arm_is_planar(const vdc_arm_params_t *arm)
{
    int i;
    if (!rot_is_z(arm->base_R) || !rot_is_z(arm->tool_R) || vdc_fabs(arm->tool_p[2]) > PLANAR_TOL) {
        return 0;
    }
    for (i = 0; i < (int)arm->n_dof; ++i) {
        if (!rot_is_z(arm->joint_R[i]) || vdc_fabs(arm->joint_p[i][2]) > PLANAR_TOL) {
            return 0;
        }
    }
    return 1;
}

void vdc_link_reset(const vdc_link_params_t *p, const vdc_arm_params_t *arm, vdc_link_state_t *s)
{
    int i, j;
    for (i = 0; i < VDC_MAX_DOF; ++i) {
        for (j = 0; j < VDC_LINK_NP_MAX; ++j) {
            s->theta[i][j] = (i < (int)arm->n_dof) ? p->theta0[i][j] : VDC_R(0.0);
        }
        for (j = 0; j < VDC_TWIST_DIM; ++j) {
            s->V[i][j] = VDC_R(0.0);
            s->Vr[i][j] = VDC_R(0.0);
            s->Vrd[i][j] = VDC_R(0.0);
            s->Fr[i][j] = VDC_R(0.0);
        }
    }
    s->clamped = 0u;
}

vdc_status_t vdc_link_init(const vdc_link_params_t *p, const vdc_arm_params_t *arm, vdc_link_state_t *s)
{
    vdc_param_dims_t d = {{0u, 0u}, 0u, 0u, 0u};
    vdc_status_t st;
    if (p == NULL || arm == NULL || s == NULL) {
        return VDC_ERR_NULL;
    }
    s->initialised = 0u;
    if (p->form != (uint8_t)VDC_FORM_PLANAR && p->form != (uint8_t)VDC_FORM_SPATIAL) {
        return VDC_ERR_DIM;
    }
#if !VDC_SPATIAL
    if (p->form == (uint8_t)VDC_FORM_SPATIAL) {
        return VDC_ERR_PRESET; /* the planar preset holds 4 parameters per link */
    }
#endif
    if (arm->n_dof < 1u || arm->n_dof > VDC_MAX_DOF) {
        return VDC_ERR_DIM;
    }
    d.n[0] = arm->n_dof;
    d.np = (uint8_t)vdc_link_nparam(p->form);
    st = vdc_param_check(VDC_PB_LINK, p, &d, NULL); /* the ranges: vdc_params.def */
    if (st != VDC_OK) {
        return st;
    }
    if (p->form == (uint8_t)VDC_FORM_PLANAR) {
        if (!arm_is_planar(arm) || vdc_fabs(p->gravity[2]) > PLANAR_TOL) {
            return VDC_ERR_NOT_PLANAR;
        }
    }
    vdc_link_reset(p, arm, s);
    s->initialised = 1u;
    return VDC_OK;
}

/* ---------------------------------------------------------------- regressors */

#if VDC_SPATIAL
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

#endif /* VDC_SPATIAL */

void vdc_link_regressor_planar(const vdc_real Vrd[3], const vdc_real Vr[3], vdc_real w, vdc_real Y[12])
{
    const vdc_real ux = Vrd[0] - w * Vr[1]; /* a + w x v_r */
    const vdc_real uy = Vrd[1] + w * Vr[0];
    const vdc_real al = Vrd[2];
    const vdc_real ww = w * Vr[2];
    Y[0] = ux;          Y[1] = -ww;  Y[2] = -al;  Y[3] = VDC_R(0.0);
    Y[4] = uy;          Y[5] = al;   Y[6] = -ww;  Y[7] = VDC_R(0.0);
    Y[8] = VDC_R(0.0);  Y[9] = uy;   Y[10] = -ux; Y[11] = al;
}

/* ------------------------------------------------------------ adaptation */


/* ------------------------------------------------------------- recursions */

#if VDC_SPATIAL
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


static void step_spatial(const vdc_link_params_t *p, const vdc_arm_params_t *arm, const vdc_kin_state_t *ks,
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

typedef struct {
    vdc_real ux, uy, al, ww;
} planar_y_t;


static void step_planar(const vdc_link_params_t *p, const vdc_arm_params_t *arm, const vdc_kin_state_t *ks,
                        const vdc_real *qd, const vdc_real *qd_r, const vdc_real *qdd_r, const vdc_real *F_tip,
                        vdc_real dt, vdc_link_state_t *s, vdc_real *tau)
{
    /* 3-D twists (v_x, v_y, w_z); R_rel = RotZ(phi): c = R[0], s = R[3]. The products by the regressor's
     * known zeros are not formed (Eq. (13) and line 11 on its nonzero entries only). */
    const int n = (int)arm->n_dof;
    vdc_real V0 = VDC_R(0.0), V1 = VDC_R(0.0), V2 = VDC_R(0.0);   /* ^{i-1}V_{i-1} */
    vdc_real R0 = VDC_R(0.0), R1 = VDC_R(0.0), R2 = VDC_R(0.0);   /* ^{i-1}V_{i-1,r} */
    vdc_real A0, A1, A2;                                          /* ^{i-1}Vd_{i-1,r} */
    vdc_real F0, F1, F2; /* (f_x, f_y, n_z) transmitted from the child, in the current frame */
    int i;
    uint32_t clamped = 0u;
    {
        const vdc_real c = arm->base_R[0], sn = arm->base_R[3];
        const vdc_real gx = p->gravity[0], gy = p->gravity[1];
        A0 = -(c * gx + sn * gy);
        A1 = -(-sn * gx + c * gy);
        A2 = VDC_R(0.0);
    }
    for (i = 0; i < n; ++i) {
        const vdc_real c = ks->R_rel[i][0], sn = ks->R_rel[i][3];
        const vdc_real px = arm->joint_p[i][0], py = arm->joint_p[i][1];
        vdc_real tx, ty, TVr0, TVr1;
        /* T V: v' = R^T (v + w x p), w' = w */
        tx = V0 - V2 * py;
        ty = V1 + V2 * px;
        V0 = c * tx + sn * ty;
        V1 = -sn * tx + c * ty;
        V2 = V2 + qd[i];                                          /* line 5 */
        tx = R0 - R2 * py;
        ty = R1 + R2 * px;
        TVr0 = c * tx + sn * ty;
        TVr1 = -sn * tx + c * ty;
        tx = A0 - A2 * py;
        ty = A1 + A2 * px;
        A0 = c * tx + sn * ty + qd[i] * TVr1;                     /* line 7 */
        A1 = -sn * tx + c * ty - qd[i] * TVr0;
        A2 = A2 + qdd_r[i];
        R0 = TVr0;
        R1 = TVr1;
        R2 = R2 + qd_r[i];                                        /* line 6 */
        s->V[i][0] = V0;
        s->V[i][1] = V1;
        s->V[i][5] = V2;
        s->Vr[i][0] = R0;
        s->Vr[i][1] = R1;
        s->Vr[i][5] = R2;
        s->Vrd[i][0] = A0;
        s->Vrd[i][1] = A1;
        s->Vrd[i][5] = A2;
    }
    /* tip wrench: world (f_x, f_y, n_z) -> tool frame -> frame n */
    {
        vdc_real fx = VDC_R(0.0), fy = VDC_R(0.0), nz = VDC_R(0.0);
        if (F_tip != NULL) {
            const vdc_real c = ks->Re[0], sn = ks->Re[3];
            fx = c * F_tip[0] + sn * F_tip[1];
            fy = -sn * F_tip[0] + c * F_tip[1];
            nz = F_tip[5];
        }
        {
            const vdc_real c = arm->tool_R[0], sn = arm->tool_R[3];
            const vdc_real px = arm->tool_p[0], py = arm->tool_p[1];
            F0 = c * fx - sn * fy;
            F1 = sn * fx + c * fy;
            F2 = nz + px * F1 - py * F0;
        }
    }
    for (i = n - 1; i >= 0; --i) {
        const vdc_real *Vi = s->V[i], *Vri = s->Vr[i], *Vrdi = s->Vrd[i];
        vdc_real *th = s->theta[i];
        planar_y_t y;
        vdc_real e0, e1, e2;
        /* Y_{i,r} (vdc_link_regressor_planar): rows [ux -ww -al 0; uy al -ww 0; 0 uy -ux al] */
        y.ux = Vrdi[0] - Vi[5] * Vri[1];
        y.uy = Vrdi[1] + Vi[5] * Vri[0];
        y.al = Vrdi[5];
        y.ww = Vi[5] * Vri[5];
        e0 = Vri[0] - Vi[0];
        e1 = Vri[1] - Vi[1];
        e2 = Vri[5] - Vi[5];
        /* line 10: F* = Y theta + K_D (V_r - V) */
        F0 += p->KD[i][0] * e0 + y.ux * th[0] - y.ww * th[1] - y.al * th[2];
        F1 += p->KD[i][1] * e1 + y.uy * th[0] + y.al * th[1] - y.ww * th[2];
        F2 += p->KD[i][5] * e2 + y.uy * th[1] - y.ux * th[2] + y.al * th[3]; /* line 12 */
        if (p->adapt != 0u) {                                     /* line 11: theta += dt P Y^T e, projected */
            const vdc_real *P = p->P[i];
            const vdc_real g0 = y.ux * e0 + y.uy * e1;
            const vdc_real g1 = -y.ww * e0 + y.al * e1 + y.uy * e2;
            const vdc_real g2 = -y.al * e0 - y.ww * e1 - y.ux * e2;
            const vdc_real g3 = y.al * e2;
            th[0] = vdc_project(th[0] + dt * P[0] * g0, p->theta_min[i][0], p->theta_max[i][0], &clamped);
            th[1] = vdc_project(th[1] + dt * P[1] * g1, p->theta_min[i][1], p->theta_max[i][1], &clamped);
            th[2] = vdc_project(th[2] + dt * P[2] * g2, p->theta_min[i][2], p->theta_max[i][2], &clamped);
            th[3] = vdc_project(th[3] + dt * P[3] * g3, p->theta_min[i][3], p->theta_max[i][3], &clamped);
        }
        tau[i] = F2;                                              /* line 13 */
        s->Fr[i][0] = F0;
        s->Fr[i][1] = F1;
        s->Fr[i][5] = F2;
        /* to the parent frame: f' = R f, n' = n + p x (R f) */
        {
            const vdc_real c = ks->R_rel[i][0], sn = ks->R_rel[i][3];
            const vdc_real px = arm->joint_p[i][0], py = arm->joint_p[i][1];
            const vdc_real fx = c * F0 - sn * F1;
            const vdc_real fy = sn * F0 + c * F1;
            F0 = fx;
            F1 = fy;
            F2 = F2 + px * fy - py * fx;
        }
    }
    s->clamped = clamped;
}

vdc_status_t vdc_link_step(const vdc_link_params_t *p, const vdc_arm_params_t *arm, const vdc_kin_state_t *ks,
                           const vdc_real *qd, const vdc_real *qd_r, const vdc_real *qdd_r,
                           const vdc_real *F_tip, vdc_real dt, vdc_link_state_t *s, vdc_real *tau)
{
    if (p == NULL || arm == NULL || ks == NULL || qd == NULL || qd_r == NULL || qdd_r == NULL || s == NULL ||
        tau == NULL) {
        return VDC_ERR_NULL;
    }
    if (s->initialised == 0u) {
        return VDC_ERR_NOT_INITIALISED;
    }
    if (!vdc_isfinite(dt) || dt < VDC_R(0.0)) {
        return VDC_ERR_DT;
    }
    vdc_link_update(p, arm, ks, qd, qd_r, qdd_r, F_tip, dt, s, tau);
    return VDC_OK;
}

void vdc_link_update(const vdc_link_params_t *p, const vdc_arm_params_t *arm, const vdc_kin_state_t *ks,
                     const vdc_real *qd, const vdc_real *qd_r, const vdc_real *qdd_r,
                     const vdc_real *F_tip, vdc_real dt, vdc_link_state_t *s, vdc_real *tau)
{
#if VDC_SPATIAL
    if (p->form != (uint8_t)VDC_FORM_PLANAR) {
        step_spatial(p, arm, ks, qd, qd_r, qdd_r, F_tip, dt, s, tau);
        return;
    }
#endif
    step_planar(p, arm, ks, qd, qd_r, qdd_r, F_tip, dt, s, tau);
}
