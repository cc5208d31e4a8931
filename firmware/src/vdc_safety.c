/* The safety monitor's plausibility checks, stop categories and gap handling
 * (docs/safety.md). vdc_ctrl_step calls these; the limits themselves and the
 * output stage are in vdc_ctrl.c. */
#include "vdc_safety.h"
#include "vdc_bits.h"
#include "vdc_linalg.h"

/* the stop and monitor parameters' ranges are in the table (vdc_params.def) */

void vdc_safety_state_reset(vdc_ctrl_t *c)
{
    int k, i;
    c->stop = (uint8_t)VDC_STOP_NONE;
    c->stop_phase = 0u;
    c->stop_t0_us = 0u;
    c->gap_lost = 0u;
    c->gap_lost_max = 0u;
    c->gaps = 0u;
    c->resync_left = 0u;
    c->resync_len = 0u;
    for (i = 0; i < VDC_KF_MAX_CH; ++i) {
        c->z_prev[i] = VDC_R(0.0);
        c->stuck_run[i] = 0u;
    }
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            c->q_prev[k][i] = VDC_R(0.0);
            c->enc_run[k][i] = 0u;
        }
    }
    c->prev_ok = 0u;
    c->contact_run = 0u;
    c->degraded = 0u;
    c->f_contact_est = VDC_R(0.0);
    c->monitor_status = 0;
    c->monitor_bad_index = -1;
    c->monitor_cycle = 0u;
}

static void note(vdc_ctrl_t *c, vdc_status_t st, int32_t bad)
{
    if (c->monitor_status == 0) { /* the first finding since init, for the record */
        c->monitor_status = (int32_t)st;
        c->monitor_bad_index = bad;
        c->monitor_cycle = c->cycles;
    }
}

/* The plausibility monitors in one pass that keeps their counters, then, only if a counter reached its limit,
 * a second look that names the first finding in the documented order: the wrist rows (arm a, then b), the
 * contact sensor, then the joints' encoders. */

/* the first finding of a pass that found one, from the counters it left */
static vdc_status_t plausible_name(const vdc_ctrl_params_t *p, const vdc_ctrl_t *c, int enc, int32_t *bad)
{
    const vdc_safety_params_t *s = &p->safety;
    const int mm = VDC_N_TASK(p->arm[0].m);
    int k, i;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < mm; ++i) {
            if (s->stuck_cycles_wrench > 0u && c->stuck_run[k * mm + i] >= s->stuck_cycles_wrench) {
                *bad = (int32_t)VDC_IDX_WRENCH + k * 6 + (int32_t)p->arm[k].task_rows[i];
                return VDC_ERR_SENSOR_STUCK;
            }
        }
    }
    if (s->stuck_cycles_contact > 0u && c->stuck_run[2 * mm] >= s->stuck_cycles_contact) {
        *bad = (int32_t)VDC_IDX_CONTACT;
        return VDC_ERR_SENSOR_STUCK;
    }
    for (k = 0; enc != 0 && k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_N_DOF(p->arm[k].n_dof); ++i) {
            if (c->enc_run[k][i] >= s->encoder_cycles) {
                *bad = (int32_t)VDC_IDX_Q + k * VDC_MAX_DOF + i;
                return VDC_ERR_SENSOR_ENCODER;
            }
        }
    }
    return VDC_OK; /* not reached: the pass found one */
}

vdc_status_t vdc_safety_plausible(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_meas_t *m, const vdc_real *z,
                                  uint32_t lost, int32_t *bad)
{
    const vdc_safety_params_t *s = &p->safety;
    const int mm = VDC_N_TASK(p->arm[0].m);
    const vdc_real dt = p->outer.dt_nominal;
    const uint32_t seen = c->prev_ok;
    /* encoder rate: the position step over one period against the velocity, |dq - qd dt| (backward
     * difference: exact for an encoder-differenced velocity, 0.5 qdd dt^2 for a true one); not
     * across a gap, where the step spans many periods */
    const int enc = (s->encoder_cycles > 0u && seen != 0u && lost == 0u) ? 1 : 0;
    unsigned hit = 0u;
    vdc_status_t found = VDC_OK;
    int k, i;
    /* stuck-at: cycles each channel's reading (z: the wrist rows, then the contact sensor) has equalled the
     * last one to the bit; a channel with a limit of 0 is not watched, its counter stays 0 */
    for (i = 0; i <= 2 * mm; ++i) {
        const uint32_t lim = (i < 2 * mm) ? s->stuck_cycles_wrench : s->stuck_cycles_contact;
        const vdc_bits_t b = vdc_bits(z[i]);
        uint32_t run = 0u;
        if (lim > 0u && seen != 0u && b == vdc_bits(c->z_prev[i])) {
            run = c->stuck_run[i] + 1u;
            hit |= (run >= lim) ? 1u : 0u;
        }
        c->stuck_run[i] = run;
        c->z_prev[i] = z[i];
    }
    for (k = 0; k < VDC_NARMS; ++k) {
        const vdc_real *q = m->q[k], *qd = m->qd[k];
        vdc_real *qp = c->q_prev[k];
        uint32_t *run = c->enc_run[k];
        const int n = VDC_N_DOF(p->arm[k].n_dof);
        for (i = 0; i < n; ++i) {
            if (enc != 0) {
                const vdc_real r = q[i] - qp[i] - qd[i] * dt;
                uint32_t rk = 0u;
                if (vdc_fabs(r) > s->encoder_tol) {
                    rk = run[i] + 1u;
                    hit |= (rk >= s->encoder_cycles) ? 1u : 0u;
                }
                run[i] = rk;
            }
            qp[i] = q[i];
        }
    }
    c->prev_ok = 1u;
    if (hit != 0u) {
        found = plausible_name(p, c, enc, bad);
        note(c, found, *bad);
    }
    return found;
}

vdc_status_t vdc_safety_contact(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_real *F, vdc_real f_env,
                                const vdc_real a_d[3], vdc_real *f_used, int32_t *bad)
{
    const vdc_safety_params_t *s = &p->safety;
    const int mm = VDC_N_TASK(p->arm[0].m);
    const vdc_real *n = p->contact_n, *g = p->link[0].gravity;
    vdc_real est = VDC_R(0.0);
    int k, j;
    /* Newton on the object, along n: m a = F_a + F_b + m g - f n  =>  f = n . (F_a + F_b) + m n . (g - a) */
    for (k = 0; k < VDC_NARMS; ++k) {
        for (j = 0; j < mm; ++j) {
            const int row = (int)p->arm[k].task_rows[j];
            if (row < 3) {
                est += n[row] * F[k * mm + j];
            }
        }
    }
    for (j = 0; j < 3; ++j) {
        est += s->obj_mass * n[j] * (g[j] - a_d[j]);
    }
    c->f_contact_est = est;
    *f_used = (c->degraded != 0u) ? est : f_env;
    if (s->contact_tol > VDC_R(0.0) && c->degraded == 0u) {
        if (vdc_fabs(f_env - est) > s->contact_tol) {
            c->contact_run++;
        } else {
            c->contact_run = 0u;
        }
        if (c->contact_run >= s->contact_cycles) {
            note(c, VDC_ERR_SENSOR_CONTACT, (int32_t)VDC_IDX_CONTACT);
            if (s->degraded != 0u) {
                c->degraded = 1u; /* latched: a sensor found lying is not believed again before a reset */
                *f_used = est;
                return VDC_OK;
            }
            *bad = (int32_t)VDC_IDX_CONTACT;
            return VDC_ERR_SENSOR_CONTACT;
        }
    }
    return VDC_OK;
}

vdc_fault_class_t vdc_safety_class(vdc_status_t st)
{
    switch (st) {
    case VDC_ERR_SAFETY_Q:
    case VDC_ERR_SAFETY_QD:
    case VDC_ERR_SAFETY_F_INT:
    case VDC_ERR_SAFETY_F_CONTACT:
        return VDC_FAULT_LIMIT;
    case VDC_ERR_SENSOR_STUCK:
    case VDC_ERR_SENSOR_ENCODER:
    case VDC_ERR_SENSOR_CONTACT:
        return VDC_FAULT_SENSOR;
    case VDC_ERR_SAFETY_GAP:
        return VDC_FAULT_LINK;
    default:
        return VDC_FAULT_LAW;
    }
}

void vdc_safety_set_adapt(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, int on)
{
    int k;
    for (k = 0; k < VDC_NARMS; ++k) {
        const uint8_t alg4 = (p->algorithm == 4u) ? 1u : 0u; /* algorithm 4 never adapts */
        c->link_p[k].adapt = (on != 0 && alg4 == 0u) ? p->link[k].adapt : 0u;
        c->joint_p[k].adapt = (on != 0 && alg4 == 0u) ? p->joint[k].adapt : 0u;
    }
}

void vdc_safety_latch(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, vdc_status_t st, int32_t bad, const vdc_real x_obj[3],
                      const vdc_real R_obj[9], const vdc_setpoint_t *sp)
{
    const uint8_t want = p->safety.stop[vdc_safety_class(st)];
    if (c->safety_latched == 0) {
        c->safety_trips++;
        c->safety_latched = (int32_t)st;
        c->safety_bad_index = bad;
    }
    c->safety_good = 0u;
    if (c->stop != (uint8_t)VDC_STOP_NONE && want <= c->stop) {
        return; /* a stop at least as severe is already in force */
    }
    c->stop = want;
    if (want == (uint8_t)VDC_STOP_CONTROLLED) {
        int i;
        /* hold where the object is: the outer loop's offset e n is added back, so that the
         * reference it offsets starts at the measured pose */
        for (i = 0; i < 3; ++i) {
            c->stop_p0[i] = x_obj[i] + c->outer.e * p->contact_n[i];
        }
        for (i = 0; i < 9; ++i) {
            c->stop_R0[i] = R_obj[i];
        }
        c->stop_f0 = sp->f_env_d;
        c->stop_phase = 1u;
        c->stop_t0_us = c->t_us;
        vdc_safety_set_adapt(p, c, 0); /* hold with the estimates as they are */
    } else {
        c->stop_phase = 0u;
        vdc_safety_set_adapt(p, c, 1);
    }
}

void vdc_safety_begin_return(const vdc_ctrl_params_t *p, vdc_ctrl_t *c)
{
    if (c->stop == (uint8_t)VDC_STOP_NONE) {
        return;
    }
    if (c->stop == (uint8_t)VDC_STOP_CONTROLLED && c->stop_phase == 1u) {
        c->stop_phase = 2u; /* from sp_last (the hold) back to the task's setpoint */
        c->stop_t0_us = c->t_us;
    }
    vdc_safety_set_adapt(p, c, 1);
    c->stop = (uint8_t)VDC_STOP_NONE;
    c->resync_len = p->safety.resync_cycles;
    c->resync_left = c->resync_len;
}

/* s(tau) = (1 - cos(pi tau / T)) / 2 on [0, T], 1 after: a ramp with zero slope at both ends */
static void blend(vdc_real tau, vdc_real T, vdc_real *s, vdc_real *sd, vdc_real *sdd)
{
    if (tau >= T) {
        *s = VDC_R(1.0);
        *sd = VDC_R(0.0);
        *sdd = VDC_R(0.0);
    } else {
        const vdc_real w = VDC_PI / T;
        *s = VDC_R(0.5) * (VDC_R(1.0) - vdc_cos(w * tau));
        *sd = VDC_R(0.5) * w * vdc_sin(w * tau);
        *sdd = VDC_R(0.5) * w * w * vdc_cos(w * tau);
    }
}

/* R = exp(s [phi]x) R_a with phi the rotation vector of R_b R_a^T (small-angle vee: both lie near each other) */
static void rot_blend(const vdc_real Ra[9], const vdc_real Rb[9], vdc_real s, vdc_real out[9])
{
    vdc_real D[9], phi[3], E[9], th, a, b;
    int i;
    vdc_m3_mul_nt(Rb, Ra, D);
    vdc_m3_vee_skew(D, phi);
    for (i = 0; i < 3; ++i) {
        phi[i] *= s;
    }
    th = vdc_sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]);
    a = (th > VDC_R(1e-9)) ? vdc_sin(th) / th : VDC_R(1.0);
    b = (th > VDC_R(1e-9)) ? (VDC_R(1.0) - vdc_cos(th)) / (th * th) : VDC_R(0.5);
    /* Rodrigues: I + a K + b K^2 */
    E[0] = VDC_R(1.0) - b * (phi[1] * phi[1] + phi[2] * phi[2]);
    E[4] = VDC_R(1.0) - b * (phi[0] * phi[0] + phi[2] * phi[2]);
    E[8] = VDC_R(1.0) - b * (phi[0] * phi[0] + phi[1] * phi[1]);
    E[1] = -a * phi[2] + b * phi[0] * phi[1];
    E[3] = a * phi[2] + b * phi[0] * phi[1];
    E[2] = a * phi[1] + b * phi[0] * phi[2];
    E[6] = -a * phi[1] + b * phi[0] * phi[2];
    E[5] = -a * phi[0] + b * phi[1] * phi[2];
    E[7] = a * phi[0] + b * phi[1] * phi[2];
    vdc_m3_mul(E, Ra, out);
}

void vdc_safety_stop_setpoint(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_setpoint_t *task,
                              vdc_setpoint_t *out)
{
    const vdc_real tau = (vdc_real)(c->t_us - c->stop_t0_us) * VDC_R(1e-6);
    const vdc_real L = p->safety.lift;
    const vdc_real *n = p->contact_n;
    vdc_real s, sd, sdd;
    int i;
    *out = *task; /* f_int_d: the squeeze stays */
    blend(tau, p->safety.stop_time, &s, &sd, &sdd);
    if (c->stop_phase == 1u) {
        /* stop: force demand to zero, lift off along -n, pose held */
        for (i = 0; i < 3; ++i) {
            out->p[i] = c->stop_p0[i] - n[i] * L * s;
            out->v[i] = -n[i] * L * sd;
            out->a[i] = -n[i] * L * sdd;
            out->w[i] = VDC_R(0.0);
            out->wd[i] = VDC_R(0.0);
        }
        for (i = 0; i < 9; ++i) {
            out->R[i] = c->stop_R0[i];
        }
        out->f_env_d = c->stop_f0 * (VDC_R(1.0) - s);
    } else if (c->stop_phase == 2u) {
        /* return: X = X_hold + (X_task - X_hold) s, differentiated with the task's motion */
        const vdc_setpoint_t *h = &c->sp_last;
        for (i = 0; i < 3; ++i) {
            const vdc_real dp = task->p[i] - h->p[i], dv = task->v[i] - h->v[i];
            out->p[i] = h->p[i] + dp * s;
            out->v[i] = h->v[i] + dv * s + dp * sd;
            out->a[i] = h->a[i] + (task->a[i] - h->a[i]) * s + VDC_R(2.0) * dv * sd + dp * sdd;
            out->w[i] = task->w[i] * s;
            out->wd[i] = task->wd[i] * s;
        }
        rot_blend(h->R, task->R, s, out->R);
        out->f_env_d = h->f_env_d + (task->f_env_d - h->f_env_d) * s;
        if (tau >= p->safety.stop_time) {
            c->stop_phase = 0u;
        }
    }
}
