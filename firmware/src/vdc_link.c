#include "vdc/vdc_link.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"
#include "vdc_link_spatial.h"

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
    if (VDC_FIXED_DIMS && ((int)arm->n_dof != VDC_MAX_DOF)) {
        return VDC_ERR_PRESET; /* the preset's loops run over its fixed dimensions (vdc_config.h) */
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

/* ---------------------------------------------------------------- regressor (the spatial form's, and its
 * recursion: vdc_link_spatial.c) */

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

/* ------------------------------------------------------------- recursions */


typedef struct {
    vdc_real ux, uy, al, ww;
} planar_y_t;


static void step_planar(const vdc_link_params_t *p, const vdc_arm_params_t *arm, const vdc_kin_state_t *ks,
                        const vdc_real *qd, const vdc_real *qd_r, const vdc_real *qdd_r, const vdc_real *F_tip,
                        vdc_real dt, vdc_link_state_t *s, vdc_real *tau)
{
    /* 3-D twists (v_x, v_y, w_z); R_rel = RotZ(phi): c = R[0], s = R[3]. The products by the regressor's
     * known zeros are not formed (Eq. (13) and line 11 on its nonzero entries only). */
    const int n = VDC_N_DOF(arm->n_dof);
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
    VDC_UNROLL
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
        vdc_link_update_spatial(p, arm, ks, qd, qd_r, qdd_r, F_tip, dt, s, tau);
        return;
    }
#endif
    step_planar(p, arm, ks, qd, qd_r, qdd_r, F_tip, dt, s, tau);
}
