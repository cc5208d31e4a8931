#include "vdc/vdc_ctrl.h"
#include "vdc/vdc_params.h"
#include "vdc/vdc_prof.h"
#include "vdc_bits.h"
#include "vdc_linalg.h"
#include "vdc_safety.h"

#include <string.h>

#define NORMAL_TOL VDC_R(1e-3)

/* ------------------------------------------------------------------ init */

void vdc_ctrl_reset(const vdc_ctrl_params_t *p, vdc_ctrl_t *c)
{
    int k, i;
    for (k = 0; k < VDC_NARMS; ++k) {
        vdc_kin_reset(&c->kin[k]); /* the planar path writes only what planar motion changes */
        vdc_link_reset(&c->link_p[k], &p->arm[k], &c->link[k]);
        vdc_joint_reset(&c->joint_p[k], &c->joint[k]);
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            c->tau_prev[k][i] = VDC_R(0.0);
        }
    }
    vdc_inner_reset(&c->inner);
    vdc_ifc_reset(&c->ifc);
    vdc_outer_reset(&c->outer_p, &c->outer);
    vdc_kf_reset(&p->kf, &c->kf);
#if VDC_LAW_FILTERS
    c->qd_f_ok = 0u;
#endif
    c->t = VDC_R(0.0);
    c->t_us = 0u;
    c->t_sec = 0u;
    c->t_frac_us = 0u;
    c->cycles = 0u;
    c->faults = 0u;
    c->safety_trips = 0u;
    vdc_ctrl_safety_reset(c);
    vdc_safety_state_reset(c);
    vdc_safety_set_adapt(p, c, 1); /* a stop froze the adaptation: the parameters' own switches again */
    vdc_ctrl_internal_setpoint(p, VDC_R(0.0), &c->w.sp_int); /* R, w, wd and f_int_d stay; the cycle moves the rest */
}

/* The whole configuration against the table of ranges (vdc_params.def), in one pass that names the first
 * parameter outside (param_error, param_lo, param_hi): the blocks' inits run the same entries on their own
 * structs, so the two can never disagree. The arms come first: their joints and task rows size the rest.
 * A block whose own extent or form is out of range stops at that entry; a link form the build does not
 * hold is left to vdc_link_init (VDC_ERR_DIM, VDC_ERR_PRESET). */
static vdc_status_t check_ranges(const vdc_ctrl_params_t *p, vdc_ctrl_t *c)
{
    vdc_param_err_t e = {NULL, VDC_R(0.0), VDC_R(0.0), -1};
    vdc_param_dims_t d = {{0u, 0u}, 0u, 0u, 0u};
    vdc_outer_params_t o = p->outer;
    vdc_status_t st = VDC_OK;
    int k;
    for (k = 0; k < VDC_NARMS && st == VDC_OK; ++k) {
        const uint8_t form = p->link[k].form;
        d.n[0] = p->arm[k].n_dof;
        d.m = p->arm[k].m;
        st = vdc_param_check(VDC_PB_ARM, &p->arm[k], &d, &e);
        if (st == VDC_OK && (form == (uint8_t)VDC_FORM_PLANAR || (VDC_SPATIAL && form == (uint8_t)VDC_FORM_SPATIAL))) {
            d.np = (uint8_t)vdc_link_nparam(form);
            st = vdc_param_check(VDC_PB_LINK, &p->link[k], &d, &e);
        }
        if (st == VDC_OK) {
            d.n[0] = p->joint[k].n_dof;
            st = vdc_param_check(VDC_PB_JOINT, &p->joint[k], &d, &e);
        }
    }
    if (st == VDC_OK) {
        d.m = p->inner.m;
        st = vdc_param_check(VDC_PB_INNER, &p->inner, &d, &e);
    }
    if (st == VDC_OK) {
        d.m = p->ifc.m;
        st = vdc_param_check(VDC_PB_IFC, &p->ifc, &d, &e);
    }
    if (st == VDC_OK) { /* as vdc_outer_init will see it: algorithms 2 and 3 switch a part off */
        if (p->algorithm == 2u) {
            o.dyn_damping = 0u;
        }
        if (p->algorithm == 3u) {
            o.adapt_psi = 0u;
        }
#if VDC_ALG5
        o.env_adapt = (p->algorithm == 5u) ? 1u : 0u;
#endif
        st = vdc_param_check(VDC_PB_OUTER, &o, &d, &e);
    }
    if (st == VDC_OK) {
        d.nch = p->kf.n_ch;
        st = vdc_param_check(VDC_PB_KF, &p->kf, &d, &e);
    }
    if (st == VDC_OK) {
        d.n[0] = p->arm[0].n_dof;
        d.n[1] = p->arm[1].n_dof;
        d.m = p->arm[0].m;
        st = vdc_param_check(VDC_PB_CTRL, p, &d, &e);
    }
    if (st != VDC_OK) {
        c->param_error = e.name;
        c->param_index = e.index;
        c->param_lo = e.lo;
        c->param_hi = e.hi;
    }
    return st;
}

void vdc_ctrl_safety_reset(vdc_ctrl_t *c)
{
    if (c != NULL) {
        c->safety_latched = 0;
        c->safety_bad_index = -1;
        c->safety_good = 0u;
    }
}

/* The controller clock, kept as integer microseconds so that the float build sees the same sample
 * times (and schedule edges) as the double build: t = whole seconds + fraction, each exact to 1 us. */
static inline void set_time_us(vdc_ctrl_t *c, uint64_t t_us)
{
    const uint64_t delta = t_us - c->t_us;
    if (t_us >= c->t_us && delta < 0x7FFFFFFFull) {
        /* forward by less than 35 minutes (every cycle): 32-bit steps, no 64-bit division (__aeabi_uldivmod) */
        const uint32_t frac = c->t_frac_us + (uint32_t)delta;
        c->t_sec += frac / 1000000u;
        c->t_frac_us = frac % 1000000u;
    } else {
        c->t_sec = (uint32_t)(t_us / 1000000u);
        c->t_frac_us = (uint32_t)(t_us % 1000000u);
    }
    c->t_us = t_us;
    c->t = (vdc_real)c->t_sec + (vdc_real)c->t_frac_us * VDC_R(1.0e-6);
}

/* the resync blend over len cycles (capped at resync_cycles), unless a longer one runs */
static void begin_resync(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, uint32_t len)
{
    const uint32_t n = (len > p->safety.resync_cycles) ? p->safety.resync_cycles : len;
    if (p->safety.enabled != 0u && n > c->resync_left) {
        c->resync_len = n;
        c->resync_left = n;
    }
}

void vdc_ctrl_applied(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_real tau[VDC_NARMS][VDC_MAX_DOF],
                      uint32_t held)
{
    int k, i;
    if (p == NULL || c == NULL || tau == NULL) {
        return;
    }
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            /* the start of the blend and of the rate limit is a torque the output could have had: a
             * readback beyond tau_max is taken at tau_max, a non-finite one leaves this controller's own
             * last output, so no output starts outside the limits from what a link says */
            const vdc_real t = tau[k][i];
            const vdc_real lim = p->tau_max[k][i];
            if (vdc_isfinite(t)) {
                c->tau_prev[k][i] = vdc_clamp(t, -lim, lim);
            }
        }
    }
    begin_resync(p, c, (held < 0xFFFFFFF0u) ? held + 1u : 0xFFFFFFF0u);
}

void vdc_ctrl_takeover(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_real tau[VDC_NARMS][VDC_MAX_DOF],
                       uint32_t held)
{
    if ((p != NULL) && (c != NULL) && (tau != NULL) && (c->cycles == 0u)) {
        vdc_ctrl_applied(p, c, tau, held);
        begin_resync(p, c, p->safety.resync_cycles); /* the law's own start is a transient too: the longest blend */
        c->gap_lost = held; /* VDC_HELD_UNKNOWN is above every gap_stop_cycles: the controlled stop */
        if (held > 0u) {
            c->gaps++;
            if (held > c->gap_lost_max) {
                c->gap_lost_max = held;
            }
        }
        c->kf.warm_start = 1u;
    }
}

void vdc_ctrl_sync(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, uint64_t t_us, vdc_real dt)
{
    const uint64_t dt_us = (uint64_t)(dt * VDC_R(1.0e6) + VDC_R(0.5));
    if (p == NULL || c == NULL) {
        return;
    }
    if (c->cycles > 0u && dt_us > 0u && t_us >= c->t_us + dt_us) {
        /* the coming cycle is later than the one expected (c->t_us): periods were lost */
        const uint64_t lost = (t_us - c->t_us + dt_us / 2u) / dt_us;
        const uint32_t l = (lost > 0xFFFFFFF0u) ? 0xFFFFFFF0u : (uint32_t)lost;
        c->gap_lost = l;
        c->gaps++;
        if (l > c->gap_lost_max) {
            c->gap_lost_max = l;
        }
        begin_resync(p, c, l + 1u);
    }
    set_time_us(c, t_us);
}

/* The monitor's limits; returns the violation (status, bad index) or VDC_OK. */
static vdc_status_t safety_violation(const vdc_ctrl_params_t *p, const vdc_meas_t *m, const vdc_real *FI, int mm,
                                     const uint8_t *rows, vdc_real f_env, uint32_t joints_ok, int32_t *bad)
{
    const vdc_safety_params_t *s = &p->safety;
    int k, i, j;
    VDC_UNROLL
    for (k = 0; k < VDC_NARMS; ++k) {
        vdc_real f2 = VDC_R(0.0);
        /* the joints were compared with these limits in check_meas: looked at one by one only if one is out */
        for (i = 0; joints_ok == 0u && i < VDC_N_DOF(p->arm[k].n_dof); ++i) {
            if (m->q[k][i] < s->q_min[k][i] || m->q[k][i] > s->q_max[k][i]) {
                *bad = (int32_t)VDC_IDX_Q + k * VDC_MAX_DOF + i;
                return VDC_ERR_SAFETY_Q;
            }
            if (vdc_fabs(m->qd[k][i]) > s->qd_limit[k][i]) {
                *bad = (int32_t)VDC_IDX_QD + k * VDC_MAX_DOF + i;
                return VDC_ERR_SAFETY_QD;
            }
        }
        VDC_UNROLL
        for (j = 0; j < mm; ++j) {
            if (rows[j] < 3u) {
                f2 += FI[k * mm + j] * FI[k * mm + j];
            }
        }
        if (f2 > s->f_int_max * s->f_int_max) {
            *bad = k;
            return VDC_ERR_SAFETY_F_INT;
        }
    }
    if (f_env > s->f_contact_limit) {
        *bad = (int32_t)VDC_IDX_CONTACT;
        return VDC_ERR_SAFETY_F_CONTACT;
    }
    return VDC_OK;
}

static vdc_status_t init_blocks(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, vdc_real *alpha_bound);

vdc_status_t vdc_ctrl_init(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, vdc_real *alpha_bound)
{
    vdc_status_t st;
    if (p == NULL || c == NULL) {
        return VDC_ERR_NULL;
    }
    c->param_error = NULL; /* stays NULL for a structural error (rotation, rows, schedule): the status names it */
    c->param_index = -1;
    c->initialised = 0u;
    c->q_sat0 = vdc_saturations();
    st = check_ranges(p, c);
    if (st == VDC_ERR_ALPHA_BOUND && alpha_bound != NULL) {
        *alpha_bound = c->param_hi; /* Eq. (66), as vdc_outer_init gives it */
    }
    return st != VDC_OK ? st : init_blocks(p, c, alpha_bound);
}

/* The internal reference, once: everything check_setpoint would find in any of its cycles. Its force demands
 * lie in the measurement ranges, and its motion is bounded by finite numbers: on segment j of length T_j
 * between waypoints d_j apart, |x| <= max |wp| + |d_j|, |xd| <= 2 |d_j| / T_j, |xdd| <= 2 pi |d_j| / T_j^2 (77);
 * the rotation is the constant ref_R (checked by the caller). */
static vdc_status_t check_internal_reference(const vdc_ctrl_params_t *p)
{
    const vdc_cycloid_params_t *tr = &p->traj;
    int k, j;
    for (k = 0; k < (int)p->f_env_schedule.n; ++k) {
        const vdc_real v = p->f_env_schedule.value[k];
        if (!(v >= VDC_R(0.0) && v <= p->f_contact_max)) {
            return VDC_ERR_BOUNDS;
        }
    }
    for (k = 0; k < VDC_NARMS; ++k) {
        for (j = 0; j < (int)p->arm[0].m; ++j) {
            const vdc_real v = p->ref_f_int_d[k][j];
            if (!vdc_isfinite(v)) {
                return VDC_ERR_PARAM_NONFINITE;
            }
            if (vdc_fabs(v) > p->wrench_max[p->arm[k].task_rows[j]]) {
                return VDC_ERR_BOUNDS;
            }
        }
    }
    for (j = 0; j + 1 < (int)tr->n_wp; ++j) {
        for (k = 0; k < VDC_REF_DIM; ++k) {
            const vdc_real d = vdc_fabs(tr->wp[j + 1][k] - tr->wp[j][k]);
            const vdc_real r = d / tr->T[j];
            const vdc_real bound_x = vdc_fabs(tr->wp[j][k]) + VDC_R(2.0) * d;
            const vdc_real bound_a = VDC_R(2.0) * VDC_PI * r / tr->T[j];
            if (!vdc_isfinite(bound_x) || !vdc_isfinite(VDC_R(2.0) * r) || !vdc_isfinite(bound_a)) {
                return VDC_ERR_SCHEDULE;
            }
        }
    }
    return VDC_OK;
}

/* the bit patterns of the fast input check (vdc_meas_limits_t): every bound is finite and q_min < q_max (the
 * table), so the spans do not wrap */
static void meas_limits(const vdc_ctrl_params_t *p, vdc_meas_limits_t *l)
{
    int k, i;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            const int in = (i < (int)p->arm[k].n_dof) ? 1 : 0;
            const vdc_real lo = in ? p->arm[k].q_min[i] : VDC_R(0.0), hi = in ? p->arm[k].q_max[i] : VDC_R(0.0);
            const vdc_real slo = in ? p->safety.q_min[k][i] : VDC_R(0.0), shi = in ? p->safety.q_max[k][i] : VDC_R(0.0);
            l->q_lo[k][i] = vdc_ordered(lo);
            l->q_span[k][i] = vdc_ordered(hi) - vdc_ordered(lo);
            l->qs_lo[k][i] = vdc_ordered(slo);
            l->qs_span[k][i] = vdc_ordered(shi) - vdc_ordered(slo);
            l->qd_max[k][i] = vdc_bits(in ? p->qd_max[k][i] : VDC_R(0.0));
            l->qd_lim[k][i] = vdc_bits(in ? p->safety.qd_limit[k][i] : VDC_R(0.0));
        }
        for (i = 0; i < VDC_TASK_MAX; ++i) {
            l->w_max[k][i] = vdc_bits((i < (int)p->arm[k].m) ? p->wrench_max[p->arm[k].task_rows[i]] : VDC_R(0.0));
        }
    }
    l->fc_max = vdc_bits(p->f_contact_max);
}

static vdc_status_t init_blocks(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, vdc_real *alpha_bound)
{
    vdc_status_t st;
    int k, i;
    uint8_t m;
    if (p == NULL || c == NULL) {
        return VDC_ERR_NULL;
    }
    c->param_error = NULL;
    c->param_index = -1;
    c->initialised = 0u;
    m = p->arm[0].m;
    for (k = 0; k < VDC_NARMS; ++k) {
        st = vdc_kin_init(&p->arm[k]);
        if (st != VDC_OK) {
            return st;
        }
        if (p->arm[k].m != m) {
            return VDC_ERR_TASK_ROWS;
        }
        for (i = 0; i < (int)m; ++i) {
            if (p->arm[k].task_rows[i] != p->arm[0].task_rows[i]) {
                return VDC_ERR_TASK_ROWS;
            }
        }
        c->kin_planar[k] = (uint8_t)vdc_kin_is_planar(&p->arm[k]); /* the kinematics' path, chosen once */
#if !VDC_SPATIAL
        if (c->kin_planar[k] == 0u) {
            return VDC_ERR_PRESET; /* the planar preset has no spatial kinematics */
        }
#endif
        /* the internal reference's orientation is the constant ref_R: its grasp offsets and the end-effector's
         * desired orientation, once (stage_reference computes them per cycle for any other setpoint) */
        vdc_m3_vec(p->ref_R, p->grasp_r[k], c->ref_rw[k]);
        vdc_m3_mul(p->ref_R, p->grasp_R[k], c->ref_Red[k]);
        c->link_p[k] = p->link[k];
        c->joint_p[k] = p->joint[k];
        if (p->algorithm == 4u) { /* algorithm 4: no VDC parameter adaptation */
            c->link_p[k].adapt = 0u;
            c->joint_p[k].adapt = 0u;
        }
        if (c->joint_p[k].n_dof != p->arm[k].n_dof) {
            return VDC_ERR_DIM;
        }
        st = vdc_link_init(&c->link_p[k], &p->arm[k], &c->link[k]);
        if (st != VDC_OK) {
            return st;
        }
        st = vdc_joint_init(&c->joint_p[k], &c->joint[k]);
        if (st != VDC_OK) {
            return st;
        }
        if (!vdc_m3_is_rotation(p->grasp_R[k], VDC_R(1e-4))) {
            return VDC_ERR_ROTATION;
        }
    }
    if (p->inner.m != m || p->ifc.m != m || p->kf.n_ch != (uint8_t)(2u * m + 1u)) {
        return VDC_ERR_DIM;
    }
#if !VDC_LAW_FILTERS
    if (p->qd_tau > VDC_R(0.0)) {
        return VDC_ERR_PRESET; /* the planar preset has no low-pass on the law's velocities */
    }
#endif
    st = vdc_inner_init(&p->inner, &c->inner);
    if (st != VDC_OK) {
        return st;
    }
    st = vdc_ifc_init(&p->ifc, &c->ifc);
    if (st != VDC_OK) {
        return st;
    }
    c->outer_p = p->outer;
    if (p->algorithm == 2u) {
        c->outer_p.dyn_damping = 0u;
    }
    if (p->algorithm == 3u) {
        c->outer_p.adapt_psi = 0u;
    }
#if VDC_ALG5
    c->outer_p.env_adapt = (p->algorithm == 5u) ? 1u : 0u; /* algorithm 5: algorithm 1, scheduled on K^ */
#endif
    st = vdc_outer_init(&c->outer_p, &c->outer, alpha_bound);
    if (st != VDC_OK) {
        return st;
    }
    st = vdc_kf_init(&p->kf, &c->kf);
    if (st != VDC_OK) {
        return st;
    }
    if (vdc_fabs(vdc_v3_dot(p->contact_n, p->contact_n) - VDC_R(1.0)) > NORMAL_TOL) {
        return VDC_ERR_BOUNDS;
    }
    if (p->reference_source == VDC_REF_INTERNAL) {
        st = vdc_cycloid_init(&p->traj);
        if (st != VDC_OK) {
            return st;
        }
        st = vdc_schedule_init(&p->f_env_schedule);
        if (st != VDC_OK) {
            return st;
        }
        if (!vdc_m3_is_rotation(p->ref_R, VDC_R(1e-4))) {
            return VDC_ERR_ROTATION;
        }
        st = check_internal_reference(p);
        if (st != VDC_OK) {
            return st;
        }
    }
    meas_limits(p, &c->lim);
    vdc_ctrl_reset(p, c);
    c->initialised = 1u;
    return VDC_OK;
}

/* the internal reference's fields that change with t: the cycloid (75) and the contact-force schedule (76) */
static void internal_setpoint_moving(const vdc_ctrl_params_t *p, vdc_real t, vdc_setpoint_t *sp)
{
    vdc_cycloid_eval(&p->traj, t, sp->p, sp->v, sp->a);
    sp->f_env_d = vdc_schedule_eval(&p->f_env_schedule, t);
}

void vdc_ctrl_internal_setpoint(const vdc_ctrl_params_t *p, vdc_real t, vdc_setpoint_t *sp)
{
    int k, j;
    internal_setpoint_moving(p, t, sp);
    for (k = 0; k < 9; ++k) {
        sp->R[k] = p->ref_R[k];
    }
    for (k = 0; k < 3; ++k) {
        sp->w[k] = VDC_R(0.0);
        sp->wd[k] = VDC_R(0.0);
    }
    for (k = 0; k < VDC_NARMS; ++k) {
        for (j = 0; j < VDC_TASK_MAX; ++j) {
            sp->f_int_d[k][j] = p->ref_f_int_d[k][j];
        }
    }
}

/* Advance the controller clock by dt (set_time_us). */
static void advance_time(vdc_ctrl_t *c, vdc_real dt)
{
    const uint32_t dt_us = (uint32_t)(dt * VDC_R(1.0e6) + VDC_R(0.5));
    set_time_us(c, c->t_us + (uint64_t)dt_us);
}

/* ------------------------------------------------------------ validation */

/* the measurements one by one, finite before in range, the first failure named (the slow path) */
static vdc_status_t check_meas_named(const vdc_ctrl_params_t *p, const vdc_meas_t *m, int32_t *bad)
{
    int k, i;
    const int mm = (int)p->arm[0].m;
    for (k = 0; k < VDC_NARMS; ++k) {
        const vdc_arm_params_t *a = &p->arm[k];
        for (i = 0; i < (int)a->n_dof; ++i) {
            const vdc_real q = m->q[k][i], qd = m->qd[k][i];
            if (!vdc_isfinite(q)) {
                *bad = VDC_IDX_Q + k * VDC_MAX_DOF + i;
                return VDC_ERR_INPUT_NONFINITE;
            }
            if (!vdc_isfinite(qd)) {
                *bad = VDC_IDX_QD + k * VDC_MAX_DOF + i;
                return VDC_ERR_INPUT_NONFINITE;
            }
            if (q < a->q_min[i] || q > a->q_max[i]) {
                *bad = VDC_IDX_Q + k * VDC_MAX_DOF + i;
                return VDC_ERR_INPUT_RANGE;
            }
            if (vdc_fabs(qd) > p->qd_max[k][i]) {
                *bad = VDC_IDX_QD + k * VDC_MAX_DOF + i;
                return VDC_ERR_INPUT_RANGE;
            }
        }
        for (i = 0; i < mm; ++i) {
            const int row = (int)a->task_rows[i];
            const vdc_real w = m->wrench[k][row];
            if (!vdc_isfinite(w)) {
                *bad = VDC_IDX_WRENCH + k * 6 + row;
                return VDC_ERR_INPUT_NONFINITE;
            }
            if (vdc_fabs(w) > p->wrench_max[row]) {
                *bad = VDC_IDX_WRENCH + k * 6 + row;
                return VDC_ERR_INPUT_RANGE;
            }
        }
    }
    if (!vdc_isfinite(m->f_contact)) {
        *bad = VDC_IDX_CONTACT;
        return VDC_ERR_INPUT_NONFINITE;
    }
    if (m->f_contact < -p->f_contact_max || m->f_contact > p->f_contact_max) { /* signed: a load cell reads noise around 0 */
        *bad = VDC_IDX_CONTACT;
        return VDC_ERR_INPUT_RANGE;
    }
    return VDC_OK;
}

/* the measurements: finite, in range. The fast pass compares bit patterns with the limits' (c->lim, from init):
 * every bound is finite (the table: vdc_params.def), so a NaN or an infinity fails its comparison too, and -0
 * against a bound of +0 fails where it passes. At a failure the slow pass names the first one in the documented
 * order (finite before in range, value by value), or finds none. The same pass compares the joints with the
 * monitor's limits (safety_violation, later in the cycle, looks at them again only if one is out). */
static vdc_status_t check_meas(const vdc_ctrl_params_t *p, const vdc_ctrl_t *c, const vdc_meas_t *m, int32_t *bad,
                               uint32_t *joints_ok)
{
    const vdc_meas_limits_t *l = &c->lim;
    int k, i;
    const int mm = VDC_N_TASK(p->arm[0].m);
    unsigned out = (vdc_abs_bits(m->f_contact) > l->fc_max) ? 1u : 0u; /* one bit: an input out of range */
    unsigned jout = 0u;                                                 /* one bit: a joint beyond the monitor's */
    VDC_UNROLL
    for (k = 0; k < VDC_NARMS; ++k) {
        const int n = VDC_N_DOF(p->arm[k].n_dof);
        const uint8_t *rows = p->arm[k].task_rows;
        for (i = 0; i < n; ++i) {
            const vdc_bits_t oq = vdc_ordered(m->q[k][i]), aqd = vdc_abs_bits(m->qd[k][i]);
            out |= ((vdc_bits_t)(oq - l->q_lo[k][i]) > l->q_span[k][i] || aqd > l->qd_max[k][i]) ? 1u : 0u;
            jout |= ((vdc_bits_t)(oq - l->qs_lo[k][i]) > l->qs_span[k][i] || aqd > l->qd_lim[k][i]) ? 1u : 0u;
        }
        VDC_UNROLL
        for (i = 0; i < mm; ++i) {
            out |= (vdc_abs_bits(m->wrench[k][rows[i]]) > l->w_max[k][i]) ? 1u : 0u;
        }
    }
    *joints_ok = (jout == 0u) ? 1u : 0u;
    if (out != 0u) {
        return check_meas_named(p, m, bad);
    }
    return VDC_OK;
}

/* a streamed setpoint: all fields finite; forces within the measurement ranges; R a rotation. (An internal
 * reference is checked once, at init: check_internal_reference.) */
static vdc_status_t check_setpoint(const vdc_ctrl_params_t *p, const vdc_setpoint_t *sp, int32_t *bad)
{
    int k, i;
    const int mm = (int)p->arm[0].m;
    const vdc_real *f = sp->p;
    vdc_real flat[25];
    for (i = 0; i < 3; ++i) {
        flat[i] = f[i];
        flat[3 + i] = sp->v[i];
        flat[6 + i] = sp->a[i];
        flat[18 + i] = sp->w[i];
        flat[21 + i] = sp->wd[i];
    }
    for (i = 0; i < 9; ++i) {
        flat[9 + i] = sp->R[i];
    }
    flat[24] = sp->f_env_d;
    for (i = 0; i < 25; ++i) {
        if (!vdc_isfinite(flat[i])) {
            *bad = VDC_IDX_SETPOINT + i;
            return VDC_ERR_INPUT_NONFINITE;
        }
    }
    if (!vdc_m3_is_rotation(sp->R, VDC_R(1e-3))) {
        *bad = VDC_IDX_SETPOINT + 9;
        return VDC_ERR_INPUT_RANGE;
    }
    if (sp->f_env_d < VDC_R(0.0) || sp->f_env_d > p->f_contact_max) {
        *bad = VDC_IDX_SETPOINT + 24;
        return VDC_ERR_INPUT_RANGE;
    }
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < mm; ++i) {
            const vdc_real v = sp->f_int_d[k][i];
            const int idx = VDC_IDX_SETPOINT + 25 + k * VDC_TASK_MAX + i;
            if (!vdc_isfinite(v)) {
                *bad = idx;
                return VDC_ERR_INPUT_NONFINITE;
            }
            if (vdc_fabs(v) > p->wrench_max[p->arm[k].task_rows[i]]) {
                *bad = idx;
                return VDC_ERR_INPUT_RANGE;
            }
        }
    }
    return VDC_OK;
}

/* ------------------------------------------------------------ safe output */

static void safe_output(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, vdc_real dt, vdc_output_t *out)
{
    int k, i;
    vdc_real step = p->safe_ramp_rate * ((vdc_isfinite(dt) && dt > VDC_R(0.0)) ? dt : VDC_R(0.0));
    if (step > p->safe_ramp_rate * p->dt_max) {
        step = p->safe_ramp_rate * p->dt_max;
    }
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            vdc_real t = c->tau_prev[k][i];
            if (!vdc_isfinite(t)) {
                t = VDC_R(0.0);
            }
            if (t > step) {
                t -= step;
            } else if (t < -step) {
                t += step;
            } else {
                t = VDC_R(0.0);
            }
            c->tau_prev[k][i] = t;
            out->tau[k][i] = t;
        }
    }
    out->flags |= VDC_FLAG_SAFE_STATE;
    c->faults++;
}

/* The estimates of the diagnostics, as they stand after this cycle (also in a failed one): the joints of the
 * arm and the parameters of its form; the entries past them are never written (vdc_diag_t) */
static void diag_estimates(const vdc_ctrl_params_t *p, const vdc_ctrl_t *c, vdc_diag_t *diag)
{
    const int mm = (int)p->arm[0].m;
    int k, i, j;
    diag->t = c->t;
    diag->q_sat = vdc_saturations_since(c->q_sat0);
    for (k = 0; k < VDC_NARMS; ++k) {
        const int n = (int)p->arm[k].n_dof, np = vdc_link_nparam(p->link[k].form);
        for (j = 0; j < mm; ++j) {
            diag->inner_e[k][j] = c->inner.e[k][j];
        }
        for (i = 0; i < n; ++i) {
            for (j = 0; j < np; ++j) {
                diag->theta_link[k][i][j] = c->link[k].theta[i][j];
            }
            for (j = 0; j < VDC_JOINT_NP; ++j) {
                diag->theta_joint[k][i][j] = c->joint[k].theta[i][j];
            }
        }
    }
    diag->psi = c->outer.psi;
    diag->d = c->outer.d;
    diag->D_o = c->outer.D;
    diag->dx_o = c->outer.e;
}

static vdc_status_t fail(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, vdc_real dt, vdc_output_t *out, vdc_diag_t *diag,
                         vdc_status_t st, int32_t bad)
{
    if (diag != NULL) { /* this cycle's time and estimates; the cycle's own values were not computed (fresh 0) */
        diag_estimates(p, c, diag);
        diag->fresh = 0u;
    }
    out->status = (int32_t)st;
    out->bad_index = bad;
    safe_output(p, c, dt, out);
    if (p->safety.enabled != 0u && p->safety.stop[VDC_FAULT_LAW] == (uint8_t)VDC_STOP_ZERO) {
        int k, i;
        for (k = 0; k < VDC_NARMS; ++k) {
            for (i = 0; i < VDC_MAX_DOF; ++i) {
                out->tau[k][i] = VDC_R(0.0);
                c->tau_prev[k][i] = VDC_R(0.0);
            }
        }
    }
    if (vdc_isfinite(dt) && dt > VDC_R(0.0) && dt <= p->dt_max) {
        advance_time(c, dt);
    }
    c->cycles++;
    return st;
}

/* ------------------------------------------------------------ the stages of one cycle (vdc_ctrl.h) */

/* 1. checks: the setpoint (streamed or internal), the inputs, the gap before this cycle, plausibility */
static vdc_status_t stage_checks(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_meas_t *m,
                                 const vdc_setpoint_t *sp_in, vdc_real dt)
{
    vdc_work_t *w = &c->w;
    vdc_status_t st;
    w->sp = sp_in;
    w->bad = -1;
    w->viol = (int32_t)VDC_OK;
    w->vbad = -1;
    w->flags = 0u;
    w->dt = dt;
    if (p->reference_source == VDC_REF_INTERNAL) {
        internal_setpoint_moving(p, c->t, &w->sp_int); /* its constant fields are vdc_ctrl_reset's */
        w->sp = &w->sp_int;
    } else if (w->sp == NULL) {
        w->bad = VDC_IDX_SETPOINT;
        return VDC_ERR_NULL;
    }
    st = check_meas(p, c, m, &w->bad, &w->joints_ok);
    if (st == VDC_OK && p->reference_source != VDC_REF_INTERNAL) {
        st = check_setpoint(p, w->sp, &w->bad);
    }
    if (st != VDC_OK) {
        return st;
    }
    w->sp_task = w->sp;
    {   /* the filter's input: the task rows of both wrenches, then the contact force */
        const int mm = VDC_N_TASK(p->arm[0].m);
        const uint8_t *rows = p->arm[0].task_rows;
        int k, j;
        for (k = 0; k < VDC_NARMS; ++k) {
            for (j = 0; j < mm; ++j) {
                w->z[k * mm + j] = m->wrench[k][rows[j]];
            }
        }
        w->z[2 * mm] = m->f_contact;
    }
    /* periods lost before this cycle (vdc_ctrl_sync): the filter predicts across them */
    w->lost = c->gap_lost;
    c->gap_lost = 0u;
    w->dt_kf = dt * (VDC_R(1.0) + (vdc_real)w->lost);
    if (w->dt_kf > p->dt_max) {
        w->dt_kf = p->dt_max;
    }
    if (c->safety_latched == 0 && c->stop != (uint8_t)VDC_STOP_NONE) {
        vdc_safety_begin_return(p, c); /* vdc_ctrl_safety_reset() cleared the latch */
    }
    if (p->safety.enabled != 0u) {
        w->viol = (int32_t)vdc_safety_plausible(p, c, m, w->z, w->lost, &w->vbad);
        if (w->viol == (int32_t)VDC_OK && w->lost > p->safety.gap_stop_cycles) {
            w->viol = (int32_t)VDC_ERR_SAFETY_GAP;
            w->vbad = (w->lost > 0x7FFFFFFFu) ? 0x7FFFFFFF : (int32_t)w->lost;
        }
    }
    return VDC_OK;
}

/* 2. kinematics of both arms: FK, J, Jdot (vdc_kin) */
static void stage_kinematics(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_meas_t *m)
{
    int k;
    for (k = 0; k < VDC_NARMS; ++k) {
#if VDC_SPATIAL
        if (c->kin_planar[k] == 0u) {
            vdc_kin_step(&p->arm[k], m->q[k], c->w.qd[k], &c->kin[k]);
            continue;
        }
#endif
        vdc_kin_step_planar(&p->arm[k], m->q[k], c->w.qd[k], &c->kin[k]);
    }
}

/* 3. Kalman filter: task rows of both wrenches, then the contact force (z, gathered by stage_checks) */
static void stage_filter(const vdc_ctrl_params_t *p, vdc_ctrl_t *c)
{
    vdc_work_t *w = &c->w;
    const int mm = VDC_N_TASK(p->arm[0].m);
    /* F: the filtered wrist rows, then the contact force. vdc_kf_step's checks are made: the z are measurements
     * check_meas found finite, dt_kf lies in (0, dt_max], the filter was initialised by vdc_ctrl_init */
#if VDC_SHAPING
    const uint32_t gated = c->kf.gated;
#endif
    vdc_kf_update(&p->kf, &c->kf, w->z, w->dt_kf, w->F);
#if VDC_SHAPING
    if (c->kf.gated != gated) {
        w->flags |= VDC_FLAG_GATED; /* a spike on a force channel, not taken */
    }
#endif
    w->f_env = w->F[2 * mm];
}

/* 4. the object pose from arm a's grasp, the object Jacobians and the force separation (16)-(19); the contact
 *    sensor's plausibility against the wrists; the controlled stop's setpoint */
static vdc_status_t stage_object(const vdc_ctrl_params_t *p, vdc_ctrl_t *c)
{
    vdc_work_t *w = &c->w;
    const int mm = VDC_N_TASK(p->arm[0].m);
#if VDC_SPATIAL
    const uint8_t *rows = p->arm[0].task_rows;
#endif
    vdc_status_t st;
    int k, i, j;
    {
        /* R_obj = R_e,a R_grasp,a^T, P_c = P_a - R_obj r_a (Eq. (1)) */
        vdc_real rw[3];
#if VDC_SPATIAL
        if (c->kin_planar[0] == 0u) {
            vdc_m3_mul_nt(c->kin[0].Re, p->grasp_R[0], w->R_obj);
        } else
#endif
        {
            vdc_m3_mul_nt_rotz(c->kin[0].Re, p->grasp_R[0], w->R_obj); /* a planar arm's R_e is a rotation about z */
        }
        vdc_m3_vec(w->R_obj, p->grasp_r[0], rw);
        for (i = 0; i < 3; ++i) {
            w->x_obj[i] = c->kin[0].pe[i] - rw[i];
        }
    }
#if VDC_SPATIAL
    if (c->kin_planar[0] == 0u || c->kin_planar[1] == 0u) {
        vdc_object_jacobian(rows, (uint8_t)mm, w->R_obj, p->grasp_r[0], w->Jo[0]);
        vdc_object_jacobian(rows, (uint8_t)mm, w->R_obj, p->grasp_r[1], w->Jo[1]);
        st = vdc_fsep_step((uint8_t)mm, w->Jo[0], w->Jo[1], w->F, w->FE, w->FI); /* Eqs. (16)-(19) */
    } else
#endif
    {   /* two planar grasps: Eqs. (16)-(19) in closed form */
        st = vdc_fsep_planar(w->R_obj, p->grasp_r[0], p->grasp_r[1], w->F, w->FE, w->FI);
    }
    if (st != VDC_OK) {
        return st;
    }
    for (k = 0; k < VDC_NARMS; ++k) { /* per arm, the task rows (the blocks read no more) */
        for (j = 0; j < mm; ++j) {
            w->FIk[k][j] = w->FI[k * mm + j];
        }
    }
    /* plausibility of the contact sensor against the wrists; a finding of this cycle latches now,
     * so that a controlled stop starts from this cycle's pose */
    w->f_used = w->f_env;
    if (p->safety.enabled != 0u) {
        int32_t cbad = -1;
        const vdc_status_t cv = vdc_safety_contact(p, c, w->F, w->f_env, w->sp_task->a, &w->f_used, &cbad);
        if (w->viol == (int32_t)VDC_OK && cv != VDC_OK) {
            w->viol = (int32_t)cv;
            w->vbad = cbad;
        }
        if (w->viol != (int32_t)VDC_OK) {
            vdc_safety_latch(p, c, (vdc_status_t)w->viol, w->vbad, w->x_obj, w->R_obj, w->sp_task);
        }
        if (c->degraded != 0u) {
            w->flags |= VDC_FLAG_DEGRADED;
        }
    }
    if (c->stop_phase != 0u) {
        vdc_safety_stop_setpoint(p, c, w->sp_task, &w->sp_stop); /* hold, or the return from it */
        w->sp = &w->sp_stop;
        w->flags |= VDC_FLAG_CONTROLLED_STOP;
    }
    return VDC_OK;
}

/* 5. outer loop (30)-(33): the modified object reference X_o,r = X_o,d - e n */
static vdc_status_t stage_outer(const vdc_ctrl_params_t *p, vdc_ctrl_t *c)
{
    vdc_work_t *w = &c->w;
    const vdc_setpoint_t *sp = w->sp;
    int i;
    vdc_status_t st;
#if VDC_ALG5
    if (c->outer_p.env_adapt != 0u) {
        vdc_outer_observe(&c->outer_p, &c->outer, w->f_used, sp->f_env_d, vdc_v3_dot(w->x_obj, p->contact_n), w->dt);
    }
#endif
    st = vdc_outer_step(&c->outer_p, &c->outer, w->f_used, sp->f_env_d, w->dt);
    if (st != VDC_OK) {
        return st;
    }
    for (i = 0; i < 3; ++i) {
        w->pd[i] = sp->p[i] - c->outer.e * p->contact_n[i];
        w->vd[i] = sp->v[i] - c->outer.e_dot * p->contact_n[i];
        w->ad[i] = sp->a[i] - c->outer.e_ddot * p->contact_n[i];
    }
    return VDC_OK;
}

/* 7. inner loop (23)-(25) on the internal force, against the task's F_Id (vdc_inner_step's checks are made) */
static void stage_inner(const vdc_ctrl_params_t *p, vdc_ctrl_t *c)
{
    vdc_work_t *w = &c->w;
    vdc_inner_update(&p->inner, &c->inner, (const vdc_real(*)[VDC_TASK_MAX])w->FIk, w->sp_task->f_int_d, w->dt);
}

/* 6. and 8. arm k: the end-effector's desired motion from the object's, Eqs. (1)-(4); the required task
 *    velocity and acceleration with the position-error term (Zhu 2010), and (26)-(27):
 *    x_r_dot  = X_d_dot + e_dot + Lambda (X_d + e - X)
 *    x_r_ddot = X_d_ddot + e_ddot + Lambda (X_d_dot + e_dot - X_dot)
 *    qd_r = J^-1 x_r_dot (26); qdd_r = J^-1 (x_r_ddot - Jdot qd) (27) */
#if VDC_SPATIAL
static vdc_status_t stage_reference(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_meas_t *m, int k)
{
    static const uint8_t NEXT1[3] = {1u, 2u, 0u}, NEXT2[3] = {2u, 0u, 1u}; /* the pairs of a cross product */
    vdc_work_t *w = &c->w;
    const vdc_setpoint_t *sp = w->sp;
    const vdc_arm_params_t *a = &p->arm[k];
    const vdc_kin_state_t *ks = &c->kin[k];
    const int mm = (int)p->arm[0].m; /* both arms have arm a's task rows */
    const uint8_t *rows = p->arm[0].task_rows;
    vdc_real rw_[3], wxr[3], Red_[9];
    const vdc_real *rw = rw_, *Red = Red_;
    vdc_real xr_dot[VDC_TASK_MAX], xr_ddot[VDC_TASK_MAX];
    vdc_status_t st;
    int dls = 0, i, j, rot = 0;
    /* the grasp point of arm k on the desired object pose, (1)-(4): X_d = P_d + R_d r_k, X_d_dot = v_d + w x R_d r_k,
     * X_d_ddot = a_d + wd x R_d r_k + w x (w x R_d r_k); only the task rows are formed */
    for (j = 0; j < mm; ++j) {
        rot |= (rows[j] >= 3u) ? 1 : 0;
    }
    if (sp == &w->sp_int) { /* the internal reference: R_d = ref_R, the products from init */
        rw = c->ref_rw[k];
        Red = c->ref_Red[k];
    } else {
        vdc_m3_vec(sp->R, p->grasp_r[k], rw_);
        if (rot != 0) {
            vdc_m3_mul(sp->R, p->grasp_R[k], Red_); /* the end-effector's desired orientation */
        }
    }
    vdc_v3_cross(sp->w, rw, wxr);
    for (j = 0; j < mm; ++j) {
        const int r = (int)rows[j];
        const vdc_real lam = p->lambda[j];
        const vdc_real e = c->inner.e[k][j], ed = c->inner.e_dot[k][j], edd = c->inner.e_ddot[k][j];
        vdc_real ep, Xdd, Xddd, xe, xr_d, jdqd = VDC_R(0.0);
        if (r < 3) {
            const int r1 = NEXT1[r], r2 = NEXT2[r];
            const vdc_real wdxr = sp->wd[r1] * rw[r2] - sp->wd[r2] * rw[r1];
            const vdc_real wxwxr = sp->w[r1] * wxr[r2] - sp->w[r2] * wxr[r1];
            ep = (w->pd[r] + rw[r]) - ks->pe[r]; /* position error X_d - X */
            Xdd = w->vd[r] + wxr[r];
            Xddd = w->ad[r] + wdxr + wxwxr;
        } else {
            /* orientation error (small angle): vee of R_ed R_e^T, the two entries row r1 . row r2 it needs */
            const int q = r - 3, r1 = NEXT1[q], r2 = NEXT2[q];
            const vdc_real e21 = Red[3 * r2] * ks->Re[3 * r1] + Red[3 * r2 + 1] * ks->Re[3 * r1 + 1] +
                                 Red[3 * r2 + 2] * ks->Re[3 * r1 + 2];
            const vdc_real e12 = Red[3 * r1] * ks->Re[3 * r2] + Red[3 * r1 + 1] * ks->Re[3 * r2 + 1] +
                                 Red[3 * r1 + 2] * ks->Re[3 * r2 + 2];
            ep = VDC_R(0.5) * (e21 - e12);
            Xdd = sp->w[q];
            Xddd = sp->wd[q];
        }
        xe = ep + e;
        xr_d = Xdd + ed;
        w->xerr[k][j] = xe;
        xr_dot[j] = xr_d + lam * xe;
        if (!(c->kin_planar[k] != 0u && r == 5)) { /* a planar arm's theta_z row of Jdot is zero */
            for (i = 0; i < (int)a->n_dof; ++i) {
                jdqd += ks->Jdot[r][i] * w->qd[k][i];
            }
        }
        xr_ddot[j] = Xddd + edd + lam * (xr_d - ks->ve[r]) - jdqd;
    }
    if (a->posture_gain > VDC_R(0.0) && (int)a->m < (int)a->n_dof) {
        /* redundancy: qd_r = J_t^+ x_r_dot + (I - J_t^+ J_t) z with z = k_0 (q_p - q), the posture
         * term in the null space of the task; qdd_r takes z_dot = -k_0 qd (the null-space projector's rate is
         * left out). J_t^+ (x - J_t z) + z is that projection with the solve's one inverse, so the task rows are
         * solved as before: x_r_dot - J_t z1 and x_r_ddot - J_t z2 go in, z1 and z2 are added after */
        vdc_real z1[VDC_MAX_DOF], z2[VDC_MAX_DOF];
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            z1[i] = VDC_R(0.0);
            z2[i] = VDC_R(0.0);
        }
        for (i = 0; i < (int)a->n_dof; ++i) {
            z1[i] = a->posture_gain * (a->q_posture[i] - m->q[k][i]);
            z2[i] = -a->posture_gain * w->qd[k][i];
        }
        for (j = 0; j < mm; ++j) {
            const vdc_real *Jr = ks->J[rows[j]];
            vdc_real j1 = VDC_R(0.0), j2 = VDC_R(0.0);
            for (i = 0; i < (int)a->n_dof; ++i) {
                j1 += Jr[i] * z1[i];
                j2 += Jr[i] * z2[i];
            }
            xr_dot[j] -= j1;
            xr_ddot[j] -= j2;
        }
        st = vdc_kin_solve2(a, ks, xr_dot, w->qd_r[k], xr_ddot, w->qdd_r[k], &dls);
        for (i = 0; i < (int)a->n_dof; ++i) {
            w->qd_r[k][i] += z1[i];
            w->qdd_r[k][i] += z2[i];
        }
    } else {
        st = vdc_kin_solve2(a, ks, xr_dot, w->qd_r[k], xr_ddot, w->qdd_r[k], &dls);
    }
    if (dls != 0) {
        w->flags |= (k == 0) ? VDC_FLAG_DLS_A : VDC_FLAG_DLS_B;
    }
    return st;
}
#endif

/* 6. and 8. for an arm on the planar path (vdc_kin_is_planar): stage_reference with the task rows x, y, theta_z
 *    written out. The same expressions in the same order (the same bits), but for the products by the zeros of a
 *    planar arm's R_e (its entries 2 and 5) in the orientation error and the theta_z row of Jdot (zero) */
static vdc_status_t stage_reference_planar(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, int k)
{
    vdc_work_t *w = &c->w;
    const vdc_setpoint_t *sp = w->sp;
    const vdc_arm_params_t *a = &p->arm[k];
    const vdc_kin_state_t *ks = &c->kin[k];
    const vdc_real *e = c->inner.e[k], *ed = c->inner.e_dot[k], *edd = c->inner.e_ddot[k];
    const vdc_real *qd = w->qd[k], *lam = p->lambda;
    const int n = VDC_N_DOF(a->n_dof);
    vdc_real rw_[3], wxr[3], Red_[9];
    const vdc_real *rw = rw_, *Red = Red_;
    vdc_real xr_dot[3], xr_ddot[3], xe, xr_d, jdqd;
    vdc_status_t st;
    int dls = 0, i;
    if (sp == &w->sp_int) { /* the internal reference: R_d = ref_R, the products from init */
        rw = c->ref_rw[k];
        Red = c->ref_Red[k];
    } else {
        vdc_m3_vec(sp->R, p->grasp_r[k], rw_);
        vdc_m3_mul(sp->R, p->grasp_R[k], Red_);
    }
    vdc_v3_cross(sp->w, rw, wxr);
    /* row x: X_d - X, X_d_dot, X_d_ddot = a_d + wd x R_d r + w x (w x R_d r) (1)-(4) */
    xe = ((w->pd[0] + rw[0]) - ks->pe[0]) + e[0];
    xr_d = (w->vd[0] + wxr[0]) + ed[0];
    w->xerr[k][0] = xe;
    xr_dot[0] = xr_d + lam[0] * xe;
    jdqd = VDC_R(0.0);
    for (i = 0; i < n; ++i) {
        jdqd += ks->Jdot[0][i] * qd[i];
    }
    xr_ddot[0] = ((w->ad[0] + (sp->wd[1] * rw[2] - sp->wd[2] * rw[1]) + (sp->w[1] * wxr[2] - sp->w[2] * wxr[1])) +
                  edd[0]) + lam[0] * (xr_d - ks->ve[0]) - jdqd;
    /* row y */
    xe = ((w->pd[1] + rw[1]) - ks->pe[1]) + e[1];
    xr_d = (w->vd[1] + wxr[1]) + ed[1];
    w->xerr[k][1] = xe;
    xr_dot[1] = xr_d + lam[1] * xe;
    jdqd = VDC_R(0.0);
    for (i = 0; i < n; ++i) {
        jdqd += ks->Jdot[1][i] * qd[i];
    }
    xr_ddot[1] = ((w->ad[1] + (sp->wd[2] * rw[0] - sp->wd[0] * rw[2]) + (sp->w[2] * wxr[0] - sp->w[0] * wxr[2])) +
                  edd[1]) + lam[1] * (xr_d - ks->ve[1]) - jdqd;
    /* row theta_z: the small-angle error, vee of R_ed R_e^T (entries (1,0) and (0,1)) */
    {
        const vdc_real e21 = Red[3] * ks->Re[0] + Red[4] * ks->Re[1];
        const vdc_real e12 = Red[0] * ks->Re[3] + Red[1] * ks->Re[4];
        xe = VDC_R(0.5) * (e21 - e12) + e[2];
    }
    xr_d = sp->w[2] + ed[2];
    w->xerr[k][2] = xe;
    xr_dot[2] = xr_d + lam[2] * xe;
    xr_ddot[2] = (sp->wd[2] + edd[2]) + lam[2] * (xr_d - ks->ve[5]) - VDC_R(0.0);
    st = vdc_kin_solve2_planar(a, ks, xr_dot, w->qd_r[k], xr_ddot, w->qdd_r[k], &dls);
    if (dls != 0) {
        w->flags |= (k == 0) ? VDC_FLAG_DLS_A : VDC_FLAG_DLS_B;
    }
    return st;
}

/* 9. arm k: the VDC link dynamics (lines 1-14) and the joint dynamics (20)-(22) */
static void stage_dynamics(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, int k)
{
    vdc_work_t *w = &c->w;
    const int mm = VDC_N_TASK(p->arm[0].m);
    const uint8_t *rows = p->arm[0].task_rows;
    vdc_real Ftip[6];
    const vdc_real *ftip = NULL;
    int j;
    if (p->tip_wrench_ff != 0u) {
        for (j = 0; j < VDC_TWIST_DIM; ++j) {
            Ftip[j] = VDC_R(0.0); /* (a loop: the compiler may make it a memset call, but only when fed forward) */
        }
        for (j = 0; j < mm; ++j) {
            Ftip[rows[j]] = w->FE[k * mm + j];
        }
        ftip = Ftip;
    }
    /* the blocks' step checks are made: their states are this controller's, initialised by vdc_ctrl_init, and
     * dt lies in (0, dt_max] */
    vdc_link_update(&c->link_p[k], &p->arm[k], &c->kin[k], w->qd[k], w->qd_r[k], w->qdd_r[k], ftip, w->dt,
                    &c->link[k], w->tl[k]);
    vdc_joint_update(&c->joint_p[k], &c->joint[k], w->qd[k], w->qd_r[k], w->qdd_r[k], w->dt, w->tj[k]);
    if ((c->link[k].clamped | c->joint[k].clamped) != 0u) {
        w->flags |= VDC_FLAG_THETA_CLAMP;
    }
}

/* 10. and 11. the internal-force PI (28) and tau_F = J^T u; the sum tau = tau_link + tau* + tau_F with its
 *     finiteness guard; the safety monitor's limits; the output: the law's torque (saturated, blended after a
 *     gap or a stop, rate-limited), or the stop in force */
static vdc_status_t stage_output(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_meas_t *m, vdc_output_t *out)
{
    vdc_work_t *w = &c->w;
    const int mm = VDC_N_TASK(p->arm[0].m);
    const uint8_t *rows = p->arm[0].task_rows;
    const vdc_real dt = w->dt;
    uint32_t flags = w->flags;
    int k, i;
    vdc_ifc_update(&p->ifc, &c->ifc, (const vdc_real(*)[VDC_TASK_MAX])w->FIk, w->sp_task->f_int_d, dt, w->u);
    {
        vdc_bits_t acc = 0u;
        for (k = 0; k < VDC_NARMS; ++k) {
            const int n = VDC_N_DOF(p->arm[k].n_dof);
            if (c->kin_planar[k] != 0u) {
                /* tau_F = J_t^T u with the planar task rows (x, y, theta_z): the theta_z row of J is all ones */
                const vdc_kin_state_t *ks = &c->kin[k];
                VDC_UNROLL
                for (i = 0; i < n; ++i) {
                    w->tf[k][i] = ks->J[0][i] * w->u[k][0] + ks->J[1][i] * w->u[k][1] + w->u[k][2];
                }
            } else {
                vdc_kin_jt_mul(&p->arm[k], &c->kin[k], w->u[k], w->tf[k]);
            }
            VDC_UNROLL
            for (i = 0; i < n; ++i) {
                w->tau[k][i] = w->tl[k][i] + w->tj[k][i] + w->tf[k][i]; /* (22) + (28) */
                acc |= vdc_nonfinite_bits(w->tau[k][i]);
            }
        }
        if ((acc >> VDC_BITS_SIGN_SHIFT) != 0u) {
            return VDC_ERR_NUMERIC;
        }
    }
    if (c->ifc.clamped != 0u) {
        flags |= VDC_FLAG_IFC_WINDUP;
    }
    if (c->inner.clamped != 0u) {
        flags |= VDC_FLAG_INNER_CLAMP;
    }
    if (c->outer.clamped != 0u) {
        flags |= VDC_FLAG_OUTER_CLAMP;
    }
    if (w->f_used > p->contact_threshold) {
        flags |= VDC_FLAG_IN_CONTACT;
    }
    /* the safety monitor: limits checked on this cycle's measurements and filtered forces */
    if (p->safety.enabled != 0u) {
        int32_t sbad = -1;
        const vdc_status_t v = safety_violation(p, m, w->FI, mm, rows, w->f_used, w->joints_ok, &sbad);
        if (v != VDC_OK) {
            vdc_safety_latch(p, c, v, sbad, w->x_obj, w->R_obj, w->sp_task);
            w->viol = (int32_t)v;
        } else if (w->viol == (int32_t)VDC_OK && c->safety_latched != 0) {
            c->safety_good++;
            if (p->safety.recover_cycles > 0u && c->safety_good >= p->safety.recover_cycles) {
                vdc_ctrl_safety_reset(c); /* the automatic way back */
                vdc_safety_begin_return(p, c);
            }
        }
    }
    out->status = (int32_t)VDC_OK;
    if (c->stop_phase != 0u) {
        flags |= VDC_FLAG_CONTROLLED_STOP; /* also in the cycle that latched it */
    }
    if (c->safety_latched != 0) {
        out->status = c->safety_latched;
        out->bad_index = c->safety_bad_index;
        flags |= VDC_FLAG_SAFETY;
    } else if (c->degraded != 0u) {
        out->bad_index = (int32_t)VDC_IDX_CONTACT; /* the sensor that is not believed */
    }
    if (c->safety_latched != 0 && c->stop == (uint8_t)VDC_STOP_RAMP) {
        /* the law keeps running (filters and estimates stay current); the output is the safe ramp */
        out->flags = flags;
        safe_output(p, c, dt, out);
    } else if (c->safety_latched != 0 && c->stop == (uint8_t)VDC_STOP_ZERO) {
        for (k = 0; k < VDC_NARMS; ++k) {
            for (i = 0; i < VDC_MAX_DOF; ++i) {
                out->tau[k][i] = VDC_R(0.0);
                c->tau_prev[k][i] = VDC_R(0.0);
            }
        }
        out->flags = flags | VDC_FLAG_SAFE_STATE;
        c->faults++;
    } else if (c->safety_latched != 0 &&
               (w->viol == (int32_t)VDC_ERR_SENSOR_STUCK || w->viol == (int32_t)VDC_ERR_SENSOR_ENCODER)) {
        /* the measurements are stale in this very cycle: the law would act on what is no longer so;
         * hold the torque (as through a gap) and blend to the law's once fresh data returns */
        for (k = 0; k < VDC_NARMS; ++k) {
            for (i = 0; i < VDC_MAX_DOF; ++i) {
                out->tau[k][i] = c->tau_prev[k][i];
            }
        }
        c->resync_len = p->safety.resync_cycles;
        c->resync_left = c->resync_len;
        out->flags = flags | VDC_FLAG_RESYNC;
    } else {
        /* the law's torque (also in a controlled stop): saturation, the blend from the held torque
         * after a gap or a stop (resync: each cycle covers 1/left of the remaining step), the rate limit */
        const vdc_real left = (vdc_real)c->resync_left;
        const int resync = (c->resync_left > 0u) ? 1 : 0, rate = (p->safety.enabled != 0u) ? 1 : 0;
        const vdc_real dmax = p->safety.tau_rate_max * dt;
        for (k = 0; k < VDC_NARMS; ++k) {
            const int n = VDC_N_DOF(p->arm[k].n_dof);
            for (i = 0; i < n; ++i) {
                const vdc_real lim = p->tau_max[k][i], prev = c->tau_prev[k][i];
                vdc_real t = w->tau[k][i];
                if (t > lim || t < -lim) {
                    t = vdc_clamp(t, -lim, lim);
                    flags |= VDC_FLAG_TORQUE_SAT;
                }
                if (resync != 0) {
                    t = prev + (t - prev) / left;
                }
                if (rate != 0) { /* torque-rate limit */
                    const vdc_real d = t - prev;
                    if (d > dmax || d < -dmax) {
                        t = prev + vdc_clamp(d, -dmax, dmax);
                        flags |= VDC_FLAG_RATE_LIMIT;
                    }
                }
                out->tau[k][i] = t;
                c->tau_prev[k][i] = t;
            }
            for (i = n; i < VDC_MAX_DOF; ++i) {
                out->tau[k][i] = VDC_R(0.0); /* (tau_prev past n_dof stays the reset's 0) */
            }
        }
        if (c->resync_left > 0u) {
            c->resync_left--;
            flags |= VDC_FLAG_RESYNC;
        }
        out->flags = flags;
    }
    if (c->stop_phase == 1u) {
        c->sp_last = *w->sp; /* the hold: a return (phase 2, only ever after it) starts from its last setpoint */
    }
    return VDC_OK;
}

/* 12. diagnostics: everything of this cycle (fresh); per arm the task rows and the joints it has */
static void stage_diag(const vdc_ctrl_params_t *p, const vdc_ctrl_t *c, vdc_diag_t *diag)
{
    const vdc_work_t *w = &c->w;
    const vdc_setpoint_t *sp = w->sp;
    const int mm = VDC_N_TASK(p->arm[0].m);
    int k, i, j;
    diag_estimates(p, c, diag);
    diag->fresh = 1u;
    for (i = 0; i < 3; ++i) {
        diag->x_obj[i] = w->x_obj[i];
        diag->x_obj_d[i] = sp->p[i];
        diag->x_obj_r[i] = w->pd[i];
    }
    for (k = 0; k < VDC_NARMS; ++k) {
        for (j = 0; j < mm; ++j) {
            diag->f_meas_filt[k][j] = w->F[k * mm + j];
            diag->f_int[k][j] = w->FI[k * mm + j];
            diag->f_ext[k][j] = w->FE[k * mm + j];
            diag->f_int_d[k][j] = sp->f_int_d[k][j];
            diag->x_err[k][j] = w->xerr[k][j];
        }
        for (i = 0; i < VDC_N_DOF(p->arm[k].n_dof); ++i) {
            diag->qd_r[k][i] = w->qd_r[k][i];
            diag->qdd_r[k][i] = w->qdd_r[k][i];
            diag->tau_link[k][i] = w->tl[k][i];
            diag->tau_joint[k][i] = w->tj[k][i];
            diag->tau_f[k][i] = w->tf[k][i];
        }
        diag->manipulability[k] = c->kin[k].w;
    }
    diag->f_env = w->f_used;
    diag->f_env_d = sp->f_env_d;
}

/* ------------------------------------------------------------ the cycle */

/* 1b. the law's joint velocities (w->qd): the measured ones, or (qd_tau > 0) qd_f, low-passed by backward Euler with
 *     time constant qd_tau from the first accepted cycle's (ours, docs/spatial.md). The checks before and the
 *     monitor after see the measured ones */
static void stage_qd_filter(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_meas_t *m)
{
    c->w.qd = m->qd;
#if VDC_LAW_FILTERS
    if (p->qd_tau > VDC_R(0.0)) {
        const vdc_real a = vdc_lowpass_gain(p->qd_tau, c->w.dt); /* dt > 0 (stage_checks) */
        int k;
        int i;
        for (k = 0; k < VDC_NARMS; ++k) {
            for (i = 0; i < VDC_N_DOF(p->arm[k].n_dof); ++i) {
                c->qd_f[k][i] = (c->qd_f_ok != 0u) ? (c->qd_f[k][i] + (a * (m->qd[k][i] - c->qd_f[k][i]))) : m->qd[k][i];
            }
        }
        c->qd_f_ok = 1u;
        c->w.qd = (const vdc_real(*)[VDC_MAX_DOF])c->qd_f;
    }
#else
    (void)p;
#endif
}

vdc_status_t vdc_ctrl_step(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_meas_t *m, const vdc_setpoint_t *sp_in,
                           vdc_real dt, vdc_output_t *out, vdc_diag_t *diag)
{
    vdc_status_t st;
    int k, i;

    VDC_PROF(VDC_PROF_BEGIN);
    if (p == NULL || c == NULL || m == NULL || out == NULL) {
        return VDC_ERR_NULL;
    }
    out->flags = 0u;
    out->bad_index = -1;
    if (c->initialised == 0u) {
        out->status = (int32_t)VDC_ERR_NOT_INITIALISED;
        for (k = 0; k < VDC_NARMS; ++k) {
            for (i = 0; i < VDC_MAX_DOF; ++i) {
                out->tau[k][i] = VDC_R(0.0);
            }
        }
        return VDC_ERR_NOT_INITIALISED;
    }
    if (!vdc_isfinite(dt) || !(dt > VDC_R(0.0)) || dt > p->dt_max) {
        return fail(p, c, dt, out, diag, VDC_ERR_DT, VDC_IDX_DT);
    }
    st = stage_checks(p, c, m, sp_in, dt);
    if (st != VDC_OK) {
        return fail(p, c, dt, out, diag, st, c->w.bad);
    }
    VDC_PROF(VDC_PROF_CHECK);
    stage_qd_filter(p, c, m);
    stage_kinematics(p, c, m);
    VDC_PROF(VDC_PROF_KIN);
    stage_filter(p, c);
    VDC_PROF(VDC_PROF_KF);
    st = stage_object(p, c);
    VDC_PROF(VDC_PROF_FSEP);
    if (st == VDC_OK) {
        st = stage_outer(p, c);
    }
    VDC_PROF(VDC_PROF_OUTER);
    if (st == VDC_OK) {
        stage_inner(p, c);
    }
    VDC_PROF(VDC_PROF_INNER);
    for (k = 0; k < VDC_NARMS && st == VDC_OK; ++k) {
#if VDC_SPATIAL
        st = (c->kin_planar[k] != 0u) ? stage_reference_planar(p, c, k) : stage_reference(p, c, m, k);
#else
        st = stage_reference_planar(p, c, k); /* the preset's arms are planar (vdc_ctrl_init) */
#endif
        VDC_PROF(k == 0 ? VDC_PROF_REF_A : VDC_PROF_REF_B);
        if (st == VDC_OK) {
            stage_dynamics(p, c, k);
        }
        VDC_PROF(k == 0 ? VDC_PROF_VDC_A : VDC_PROF_VDC_B);
    }
    if (st == VDC_OK) {
        st = stage_output(p, c, m, out);
    }
    if (st != VDC_OK) {
        return fail(p, c, dt, out, diag, st, -1);
    }
    if (diag != NULL) {
        stage_diag(p, c, diag);
    }
    advance_time(c, dt);
    c->cycles++;
    VDC_PROF(VDC_PROF_IFC_OUT);
    return (vdc_status_t)out->status;
}
