#include "vdc/vdc_kin.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"

#define ROT_TOL VDC_R(1e-4)

vdc_status_t vdc_kin_init(const vdc_arm_params_t *p)
{
    int i;
    vdc_param_dims_t d = {{0u, 0u}, 0u, 0u, 0u};
    vdc_status_t st;
    if (p == NULL) {
        return VDC_ERR_NULL;
    }
    d.n[0] = p->n_dof;
    d.m = p->m;
    st = vdc_param_check(VDC_PB_ARM, p, &d, NULL); /* the ranges: vdc_params.def */
    if (st != VDC_OK) {
        return st;
    }
    if (VDC_FIXED_DIMS && (((int)p->n_dof != VDC_MAX_DOF) || ((int)p->m != VDC_TASK_MAX))) {
        return VDC_ERR_PRESET; /* the preset's loops run over its fixed dimensions (vdc_config.h) */
    }
    if (p->m > p->n_dof) {
        return VDC_ERR_TASK_ROWS;
    }
    for (i = 0; i < (int)p->m; ++i) {
        if (p->task_rows[i] > 5u || (i > 0 && p->task_rows[i] <= p->task_rows[i - 1])) {
            return VDC_ERR_TASK_ROWS;
        }
    }
    for (i = 0; i < (int)p->n_dof; ++i) {
        if (!vdc_m3_is_rotation(p->joint_R[i], ROT_TOL)) {
            return VDC_ERR_ROTATION;
        }
    }
    if (!vdc_m3_is_rotation(p->base_R, ROT_TOL) || !vdc_m3_is_rotation(p->tool_R, ROT_TOL)) {
        return VDC_ERR_ROTATION;
    }
    return VDC_OK;
}

/* out = A RotZ(c, s): only the first two columns of A change */
static void mul_rotz(const vdc_real A[9], vdc_real c, vdc_real s, vdc_real out[9])
{
    int r;
    for (r = 0; r < 3; ++r) {
        const vdc_real a0 = A[3 * r], a1 = A[3 * r + 1];
        out[3 * r] = c * a0 + s * a1;
        out[3 * r + 1] = c * a1 - s * a0;
        out[3 * r + 2] = A[3 * r + 2];
    }
}

static int is_identity(const vdc_real R[9])
{
    return R[0] == VDC_R(1.0) && R[4] == VDC_R(1.0) && R[8] == VDC_R(1.0) && R[1] == VDC_R(0.0) &&
           R[2] == VDC_R(0.0) && R[3] == VDC_R(0.0) && R[5] == VDC_R(0.0) && R[6] == VDC_R(0.0) && R[7] == VDC_R(0.0);
}

/* manipulability of the task rows: sqrt(det(J_t J_t^T)); for a square J_t that is |det J_t| */
static void manipulability(const vdc_arm_params_t *p, vdc_kin_state_t *s)
{
    const int n = (int)p->n_dof;
    int k;
    if ((int)p->m == 3 && n == 3) {
        const vdc_real *a = s->J[p->task_rows[0]], *b = s->J[p->task_rows[1]], *c = s->J[p->task_rows[2]];
        const vdc_real d = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
                           a[2] * (b[0] * c[1] - b[1] * c[0]);
        s->w = vdc_fabs(d);
    } else {
        vdc_real A_[VDC_TASK_MAX * VDC_TASK_MAX];
        const int m = (int)p->m;
        int r, c;
#if VDC_SPATIAL
        vdc_real *A = ((int)p->m < n) ? s->L : A_; /* a redundant arm keeps the factor for the solves */
#else
        vdc_real *A = A_;
#endif
        for (r = 0; r < m; ++r) {
            for (c = r; c < m; ++c) { /* symmetric: the lower triangle is the mirror (the same products, bit for bit) */
                vdc_real acc = VDC_R(0.0);
                for (k = 0; k < n; ++k) {
                    acc += s->J[p->task_rows[r]][k] * s->J[p->task_rows[c]][k];
                }
                A[r * m + c] = acc;
                A[c * m + r] = acc;
            }
        }
        if (vdc_chol(A, m) == 0) {
            vdc_real d = VDC_R(1.0);
            for (r = 0; r < m; ++r) {
                d *= A[r * m + r];
            }
            s->w = d;
#if VDC_SPATIAL
            s->L_ok = (A == s->L) ? 1u : 0u;
#endif
        } else {
            s->w = VDC_R(0.0);
#if VDC_SPATIAL
            s->L_ok = 0u;
#endif
        }
    }
}

void vdc_kin_step(const vdc_arm_params_t *p, const vdc_real *q, const vdc_real *qd, vdc_kin_state_t *s)
{
    const int n = (int)p->n_dof;
    vdc_real Rprev[9], pprev[3];
    vdc_real w_i[3] = {VDC_R(0.0), VDC_R(0.0), VDC_R(0.0)}; /* angular velocity of link i [rad/s] */
    vdc_real pd[VDC_MAX_DOF][3];                             /* velocity of origin of frame i [m/s] */
    vdc_real wl[VDC_MAX_DOF][3];                             /* angular velocity of link i [rad/s] */
    vdc_real vprev[3] = {VDC_R(0.0), VDC_R(0.0), VDC_R(0.0)};
    vdc_real ped[3];
    int i, k;

    for (k = 0; k < 9; ++k) {
        Rprev[k] = p->base_R[k];
    }
    for (k = 0; k < 3; ++k) {
        pprev[k] = p->base_p[k];
    }
    /* forward pass: poses, origin velocities, angular velocities */
    for (i = 0; i < n; ++i) {
        vdc_real dp[3], wxr[3];
        const vdc_real cq = vdc_cos(q[i]), sq = vdc_sin(q[i]);
        mul_rotz(p->joint_R[i], cq, sq, s->R_rel[i]); /* ^{i-1}R_i = joint_R RotZ(q_i) */
        vdc_m3_vec(Rprev, p->joint_p[i], dp); /* world offset of joint i from frame i-1 */
        vdc_v3_cross(w_i, dp, wxr);
        for (k = 0; k < 3; ++k) {
            s->p[i][k] = pprev[k] + dp[k];
            pd[i][k] = vprev[k] + wxr[k];
        }
        if (is_identity(p->joint_R[i])) {
            mul_rotz(Rprev, cq, sq, s->R[i]); /* planar and most serial arms: two columns change */
        } else {
            vdc_m3_mul(Rprev, s->R_rel[i], s->R[i]);
        }
        /* joint axis z_i = third column of R_i; w_i += z_i qd_i */
        for (k = 0; k < 3; ++k) {
            w_i[k] += s->R[i][3 * k + 2] * qd[i];
            wl[i][k] = w_i[k];
        }
        for (k = 0; k < 9; ++k) {
            Rprev[k] = s->R[i][k];
        }
        for (k = 0; k < 3; ++k) {
            pprev[k] = s->p[i][k];
            vprev[k] = pd[i][k];
        }
    }
    /* end effector */
    {
        vdc_real dp[3], wxr[3];
        vdc_m3_vec(Rprev, p->tool_p, dp);
        vdc_v3_cross(w_i, dp, wxr);
        for (k = 0; k < 3; ++k) {
            s->pe[k] = pprev[k] + dp[k];
            ped[k] = vprev[k] + wxr[k];
        }
        vdc_m3_mul(Rprev, p->tool_R, s->Re);
    }
    /* Jacobian columns J_i = [z_i x (pe - p_i); z_i] and their derivatives
     * Jdot_i = [zd_i x (pe - p_i) + z_i x (ped - pd_i); zd_i], zd_i = w_i x z_i */
    {
        for (i = 0; i < n; ++i) {
            vdc_real z[3], zd[3], r[3], rd[3], a[3], b[3];
            for (k = 0; k < 3; ++k) {
                z[k] = s->R[i][3 * k + 2];
                r[k] = s->pe[k] - s->p[i][k];
                rd[k] = ped[k] - pd[i][k];
            }
            vdc_v3_cross(wl[i], z, zd);
            vdc_v3_cross(z, r, a);
            for (k = 0; k < 3; ++k) {
                s->J[k][i] = a[k];
                s->J[3 + k][i] = z[k];
            }
            vdc_v3_cross(zd, r, a);
            vdc_v3_cross(z, rd, b);
            for (k = 0; k < 3; ++k) {
                s->Jdot[k][i] = a[k] + b[k];
                s->Jdot[3 + k][i] = zd[k];
            }
        }
        for (i = n; i < VDC_MAX_DOF; ++i) {
            for (k = 0; k < VDC_TWIST_DIM; ++k) {
                s->J[k][i] = VDC_R(0.0);
                s->Jdot[k][i] = VDC_R(0.0);
            }
        }
    }
    for (k = 0; k < 3; ++k) {
        s->ve[k] = ped[k];
        s->ve[3 + k] = w_i[k];
    }
    manipulability(p, s);
}

/* a rotation about z only: [c -s 0; s c 0; 0 0 1] */
static int kin_rot_is_z(const vdc_real R[9])
{
    return R[2] == VDC_R(0.0) && R[5] == VDC_R(0.0) && R[6] == VDC_R(0.0) && R[7] == VDC_R(0.0) && R[8] == VDC_R(1.0);
}

int vdc_kin_is_planar(const vdc_arm_params_t *p)
{
    int i;
    if (p->m != 3u || p->task_rows[0] != 0u || p->task_rows[1] != 1u || p->task_rows[2] != 5u ||
        !kin_rot_is_z(p->base_R) || !kin_rot_is_z(p->tool_R) || p->tool_p[2] != VDC_R(0.0)) {
        return 0;
    }
    for (i = 0; i < (int)p->n_dof; ++i) {
        if (!is_identity(p->joint_R[i]) || p->joint_p[i][2] != VDC_R(0.0)) {
            return 0;
        }
    }
    return 1;
}

/* RotZ(c, s) into a 3 x 3 */
static void set_rotz(vdc_real R[9], vdc_real c, vdc_real s)
{
    R[0] = c;
    R[1] = -s;
    R[2] = VDC_R(0.0);
    R[3] = s;
    R[4] = c;
    R[5] = VDC_R(0.0);
    R[6] = VDC_R(0.0);
    R[7] = VDC_R(0.0);
    R[8] = VDC_R(1.0);
}

void vdc_kin_reset(vdc_kin_state_t *s)
{
    int i, k;
    for (i = 0; i < VDC_MAX_DOF; ++i) {
        set_rotz(s->R[i], VDC_R(1.0), VDC_R(0.0));
        set_rotz(s->R_rel[i], VDC_R(1.0), VDC_R(0.0));
        for (k = 0; k < 3; ++k) {
            s->p[i][k] = VDC_R(0.0);
        }
        for (k = 0; k < VDC_TWIST_DIM; ++k) {
            s->J[k][i] = VDC_R(0.0);
            s->Jdot[k][i] = VDC_R(0.0);
        }
    }
    set_rotz(s->Re, VDC_R(1.0), VDC_R(0.0));
    for (k = 0; k < 3; ++k) {
        s->pe[k] = VDC_R(0.0);
    }
    for (k = 0; k < VDC_TWIST_DIM; ++k) {
        s->ve[k] = VDC_R(0.0);
    }
    s->w = VDC_R(0.0);
#if VDC_SPATIAL
    s->L_ok = 0u;
#endif
}

void vdc_kin_step_planar(const vdc_arm_params_t *p, const vdc_real *q, const vdc_real *qd, vdc_kin_state_t *s)
{
    const int n = VDC_N_DOF(p->n_dof);
    /* the frame angle phi_i = phi_base + q_1 + ... + q_i as (cos, sin), by the angle-sum identities */
    vdc_real cf = p->base_R[0], sf = p->base_R[3];
    vdc_real px = p->base_p[0], py = p->base_p[1];  /* origin of frame i-1, world [m] */
    vdc_real vx = VDC_R(0.0), vy = VDC_R(0.0);      /* its velocity [m/s] */
    vdc_real wz = VDC_R(0.0);                        /* angular velocity of link i-1 [rad/s] */
    vdc_real pdx[VDC_MAX_DOF], pdy[VDC_MAX_DOF];     /* velocity of the origin of frame i */
    vdc_real pex, pey, vex, vey;
    int i;
    VDC_UNROLL
    for (i = 0; i < n; ++i) {
        vdc_real cq, sq;
        vdc_sincos(q[i], &sq, &cq);
        {
            /* world offset of joint i from frame i-1: RotZ(phi_{i-1}) joint_p; its velocity w x dp */
            const vdc_real dx = cf * p->joint_p[i][0] - sf * p->joint_p[i][1];
            const vdc_real dy = sf * p->joint_p[i][0] + cf * p->joint_p[i][1];
            const vdc_real c2 = cf * cq - sf * sq, s2 = sf * cq + cf * sq; /* phi_i = phi_{i-1} + q_i */
            px += dx;
            py += dy;
            vx -= wz * dy;
            vy += wz * dx;
            cf = c2;
            sf = s2;
        }
        wz += qd[i];
        /* the rotations' changing entries; the others are vdc_kin_reset's (0, 0, 0, 0, 1) */
        s->R_rel[i][0] = cq;
        s->R_rel[i][1] = -sq;
        s->R_rel[i][3] = sq;
        s->R_rel[i][4] = cq;
        s->R[i][0] = cf;
        s->R[i][1] = -sf;
        s->R[i][3] = sf;
        s->R[i][4] = cf;
        s->p[i][0] = px;
        s->p[i][1] = py;
        s->p[i][2] = p->base_p[2];
        pdx[i] = vx;
        pdy[i] = vy;
    }
    {
        /* end effector: pe = p_n + RotZ(phi_n) tool_p; Re = RotZ(phi_n) tool_R */
        const vdc_real dx = cf * p->tool_p[0] - sf * p->tool_p[1];
        const vdc_real dy = sf * p->tool_p[0] + cf * p->tool_p[1];
        const vdc_real ct = p->tool_R[0], st = p->tool_R[3];
        const vdc_real ce = cf * ct - sf * st, se = sf * ct + cf * st;
        pex = px + dx;
        pey = py + dy;
        vex = vx - wz * dy;
        vey = vy + wz * dx;
        s->Re[0] = ce;
        s->Re[1] = -se;
        s->Re[3] = se;
        s->Re[4] = ce;
        s->pe[0] = pex;
        s->pe[1] = pey;
        s->pe[2] = p->base_p[2];
    }
    /* J_i = [z x (pe - p_i); z], Jdot_i = [z x (ped - pd_i); 0] (z_i = e_z for every joint: zd_i = 0); rows 2-4
     * and the columns past n stay vdc_kin_reset's zeros */
    VDC_UNROLL
    for (i = 0; i < n; ++i) {
        s->J[0][i] = -(pey - s->p[i][1]);
        s->J[1][i] = pex - s->p[i][0];
        s->J[5][i] = VDC_R(1.0);
        s->Jdot[0][i] = -(vey - pdy[i]);
        s->Jdot[1][i] = vex - pdx[i];
    }
    s->ve[0] = vex;
    s->ve[1] = vey;
    s->ve[5] = wz;
    /* manipulability: |det J_t| of the square task Jacobian, or sqrt(det(J_t J_t^T)) */
    if (n == 3) {
        const vdc_real *a = s->J[0], *b = s->J[1];
        /* the third row is (1, 1, 1) */
        const vdc_real d = a[0] * (b[1] - b[2]) - a[1] * (b[0] - b[2]) + a[2] * (b[0] - b[1]);
        s->w = vdc_fabs(d);
    } else {
        manipulability(p, s);
    }
}

vdc_status_t vdc_kin_solve(const vdc_arm_params_t *p, const vdc_kin_state_t *s, const vdc_real *x,
                           vdc_real *qd, int *used_dls)
{
    const int n = (int)p->n_dof;
    const int m = (int)p->m;
    int r, c, k;
    int dls = (s->w < p->w_min) ? 1 : 0;
    if (used_dls != NULL) {
        *used_dls = dls;
    }
    if (!dls && m == n) {
        vdc_real A[VDC_TASK_MAX * VDC_TASK_MAX];
        vdc_real b[VDC_TASK_MAX];
        for (r = 0; r < m; ++r) {
            for (c = 0; c < n; ++c) {
                A[r * n + c] = s->J[p->task_rows[r]][c];
            }
            b[r] = x[r];
        }
        if (vdc_lu_solve(A, n, b, VDC_R(1e-12)) == 0) {
            for (c = 0; c < n; ++c) {
                qd[c] = b[c];
            }
            return VDC_OK;
        }
        dls = 1; /* numerically singular despite w: fall back to DLS */
        if (used_dls != NULL) {
            *used_dls = 1;
        }
    }
    {
        /* qd = J_t^T (J_t J_t^T + lambda^2 I)^{-1} x */
        vdc_real A[VDC_TASK_MAX * VDC_TASK_MAX];
        vdc_real y[VDC_TASK_MAX];
        vdc_real lam2 = VDC_R(0.0);
        if (dls) {
            vdc_real ratio = (p->w_min > VDC_R(0.0)) ? (s->w / p->w_min) : VDC_R(0.0);
            lam2 = p->lambda_max * p->lambda_max * (VDC_R(1.0) - ratio * ratio);
            if (lam2 < VDC_R(1e-12)) {
                lam2 = VDC_R(1e-12);
            }
        }
        const vdc_real *L = A;
        for (r = 0; r < m; ++r) {
            y[r] = x[r];
        }
#if VDC_SPATIAL
        if (!dls && s->L_ok != 0u && m < n) {
            L = s->L; /* lam2 = 0: J_t J_t^T, factored by the manipulability of this state (the same bits) */
        } else
#endif
        {
            for (r = 0; r < m; ++r) {
                for (c = r; c < m; ++c) { /* symmetric: the mirror has the same products, bit for bit */
                    vdc_real acc = (r == c) ? lam2 : VDC_R(0.0);
                    for (k = 0; k < n; ++k) {
                        acc += s->J[p->task_rows[r]][k] * s->J[p->task_rows[c]][k];
                    }
                    A[r * m + c] = acc;
                    A[c * m + r] = acc;
                }
            }
            if (vdc_chol(A, m) != 0) {
                for (c = 0; c < n; ++c) {
                    qd[c] = VDC_R(0.0);
                }
                return VDC_ERR_SINGULAR;
            }
        }
        vdc_chol_solve(L, m, y);
        for (c = 0; c < n; ++c) {
            vdc_real acc = VDC_R(0.0);
            for (r = 0; r < m; ++r) {
                acc += s->J[p->task_rows[r]][c] * y[r];
            }
            qd[c] = acc;
        }
    }
    return VDC_OK;
}

void vdc_kin_jt_mul(const vdc_arm_params_t *p, const vdc_kin_state_t *s, const vdc_real *f, vdc_real *tau)
{
    int r, c;
    for (c = 0; c < (int)p->n_dof; ++c) {
        vdc_real acc = VDC_R(0.0);
        for (r = 0; r < (int)p->m; ++r) {
            acc += s->J[p->task_rows[r]][c] * f[r];
        }
        tau[c] = acc;
    }
}

void vdc_object_jacobian(const uint8_t *rows, uint8_t m, const vdc_real R_obj[9], const vdc_real r_k[3],
                         vdc_real *Jo)
{
    vdc_real full[6][6];
    vdc_real rw[3];
    int r, c;
    vdc_m3_vec(R_obj, r_k, rw);
    for (r = 0; r < 6; ++r) {
        for (c = 0; c < 6; ++c) {
            full[r][c] = (r == c) ? VDC_R(1.0) : VDC_R(0.0);
        }
    }
    /* upper-right block -S(rw) */
    full[0][4] = rw[2];
    full[0][5] = -rw[1];
    full[1][3] = -rw[2];
    full[1][5] = rw[0];
    full[2][3] = rw[1];
    full[2][4] = -rw[0];
    for (r = 0; r < (int)m; ++r) {
        for (c = 0; c < (int)m; ++c) {
            Jo[r * (int)m + c] = full[rows[r]][rows[c]];
        }
    }
}

/* each side by vdc_kin_solve, where the cofactors of a square task Jacobian do not apply */
static vdc_status_t solve_each(const vdc_arm_params_t *p, const vdc_kin_state_t *s, const vdc_real *x1, vdc_real *qd1,
                               const vdc_real *x2, vdc_real *qd2, int *used_dls)
{
    const vdc_status_t st = vdc_kin_solve(p, s, x1, qd1, used_dls);
    return (st == VDC_OK) ? vdc_kin_solve(p, s, x2, qd2, NULL) : st;
}

vdc_status_t vdc_kin_solve2_planar(const vdc_arm_params_t *p, const vdc_kin_state_t *s, const vdc_real *x1,
                                   vdc_real *qd1, const vdc_real *x2, vdc_real *qd2, int *used_dls)
{
    if (p->n_dof == 3u && !(s->w < p->w_min)) {
        /* vdc_kin_solve2's cofactors with the third task row c = (1, 1, 1): the products by c are exact and left out,
         * the same bits */
        const vdc_real *a = s->J[0], *b = s->J[1];
        const vdc_real c00 = b[1] - b[2], c01 = b[2] - b[0], c02 = b[0] - b[1];
        const vdc_real det = a[0] * c00 + a[1] * c01 + a[2] * c02;
        if (vdc_fabs(det) > VDC_R(1e-12)) {
            const vdc_real c10 = a[2] - a[1], c11 = a[0] - a[2], c12 = a[1] - a[0];
            const vdc_real c20 = a[1] * b[2] - a[2] * b[1], c21 = a[2] * b[0] - a[0] * b[2];
            const vdc_real c22 = a[0] * b[1] - a[1] * b[0];
            const vdc_real inv = VDC_R(1.0) / det;
            qd1[0] = (c00 * x1[0] + c10 * x1[1] + c20 * x1[2]) * inv;
            qd1[1] = (c01 * x1[0] + c11 * x1[1] + c21 * x1[2]) * inv;
            qd1[2] = (c02 * x1[0] + c12 * x1[1] + c22 * x1[2]) * inv;
            qd2[0] = (c00 * x2[0] + c10 * x2[1] + c20 * x2[2]) * inv;
            qd2[1] = (c01 * x2[0] + c11 * x2[1] + c21 * x2[2]) * inv;
            qd2[2] = (c02 * x2[0] + c12 * x2[1] + c22 * x2[2]) * inv;
            *used_dls = 0;
            return VDC_OK;
        }
    }
    return solve_each(p, s, x1, qd1, x2, qd2, used_dls); /* vdc_kin_solve2 declines the cofactors the same way */
}

vdc_status_t vdc_kin_solve2(const vdc_arm_params_t *p, const vdc_kin_state_t *s, const vdc_real *x1, vdc_real *qd1,
                            const vdc_real *x2, vdc_real *qd2, int *used_dls)
{
    if (p->m == 3u && p->n_dof == 3u && !(s->w < p->w_min)) {
        /* square 3 x 3 task Jacobian away from singularity: its inverse as adj(J_t) / det(J_t), the cofactors
         * C_ij once for both right-hand sides; qd_i = sum_j C_ji x_j / det */
        const vdc_real *a = s->J[p->task_rows[0]], *b = s->J[p->task_rows[1]], *c = s->J[p->task_rows[2]];
        const vdc_real c00 = b[1] * c[2] - b[2] * c[1], c01 = b[2] * c[0] - b[0] * c[2], c02 = b[0] * c[1] - b[1] * c[0];
        const vdc_real det = a[0] * c00 + a[1] * c01 + a[2] * c02;
        if (vdc_fabs(det) > VDC_R(1e-12)) {
            const vdc_real c10 = a[2] * c[1] - a[1] * c[2], c11 = a[0] * c[2] - a[2] * c[0];
            const vdc_real c12 = a[1] * c[0] - a[0] * c[1], c20 = a[1] * b[2] - a[2] * b[1];
            const vdc_real c21 = a[2] * b[0] - a[0] * b[2], c22 = a[0] * b[1] - a[1] * b[0];
            const vdc_real inv = VDC_R(1.0) / det;
            qd1[0] = (c00 * x1[0] + c10 * x1[1] + c20 * x1[2]) * inv;
            qd1[1] = (c01 * x1[0] + c11 * x1[1] + c21 * x1[2]) * inv;
            qd1[2] = (c02 * x1[0] + c12 * x1[1] + c22 * x1[2]) * inv;
            qd2[0] = (c00 * x2[0] + c10 * x2[1] + c20 * x2[2]) * inv;
            qd2[1] = (c01 * x2[0] + c11 * x2[1] + c21 * x2[2]) * inv;
            qd2[2] = (c02 * x2[0] + c12 * x2[1] + c22 * x2[2]) * inv;
            if (used_dls != NULL) {
                *used_dls = 0;
            }
            return VDC_OK;
        }
    }
    return solve_each(p, s, x1, qd1, x2, qd2, used_dls);
}
