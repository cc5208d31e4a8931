#include "vdc/vdc_paper.h"
#include "vdc_linalg.h"

static const vdc_real L[3] = {VDC_R(1.0), VDC_R(1.0), VDC_R(0.25)};   /* link lengths [m] (assumption) */
static const vdc_real MASS[3] = {VDC_R(4.0), VDC_R(3.0), VDC_R(1.0)}; /* link masses [kg] (assumption) */
static const vdc_real ROD_R = VDC_R(0.03);                            /* rod radius [m] (assumption) */

void vdc_paper_theta_planar(int i, vdc_real th[4])
{
    vdc_real m, l, izz_c;
    if (i < 0 || i > 2) { /* the paper's arms have 3 links: none beyond */
        th[0] = VDC_R(0.0);
        th[1] = VDC_R(0.0);
        th[2] = VDC_R(0.0);
        th[3] = VDC_R(0.0);
        return;
    }
    m = MASS[i];
    l = L[i];
    izz_c = m * (VDC_R(3.0) * ROD_R * ROD_R + l * l) / VDC_R(12.0);
    th[0] = m;
    th[1] = m * l / VDC_R(2.0);
    th[2] = VDC_R(0.0);
    th[3] = izz_c + m * (l / VDC_R(2.0)) * (l / VDC_R(2.0));
}

void vdc_paper_q0(int k, vdc_real q[3])
{
    if (k == 0) { /* (73) */
        q[0] = VDC_PI / VDC_R(3.0) + VDC_R(0.1);
        q[1] = VDC_R(-2.0) * VDC_PI / VDC_R(3.0);
        q[2] = -VDC_PI / VDC_R(6.0);
    } else { /* (74) */
        q[0] = -VDC_PI / VDC_R(3.0);
        q[1] = VDC_R(2.0) * VDC_PI / VDC_R(3.0);
        q[2] = VDC_PI / VDC_R(6.0);
    }
}

void vdc_paper_arm(vdc_arm_params_t *a, int k)
{
    int i, j;
    a->n_dof = 3u;
    a->m = 3u;
    a->task_rows[0] = 0u;
    a->task_rows[1] = 1u;
    a->task_rows[2] = 5u;
    a->base_p[0] = (k == 0) ? VDC_R(-0.6) : VDC_R(1.6);
    a->base_p[1] = VDC_R(1.25);
    a->base_p[2] = VDC_R(0.0);
    if (k == 0) {
        vdc_m3_identity(a->base_R);
    } else {
        vdc_m3_rotz(VDC_R(-1.0), VDC_R(0.0), a->base_R); /* rotated by pi about z */
    }
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            a->joint_p[i][j] = VDC_R(0.0);
        }
        if (i > 0) {
            a->joint_p[i][0] = L[i - 1];
        }
        vdc_m3_identity(a->joint_R[i]);
        a->q_min[i] = -VDC_TWO_PI;
        a->q_max[i] = VDC_TWO_PI;
    }
    a->tool_p[0] = L[2];
    a->tool_p[1] = VDC_R(0.0);
    a->tool_p[2] = VDC_R(0.0);
    vdc_m3_identity(a->tool_R);
    a->w_min = VDC_R(0.05);     /* |det J| of the planar arm; along (77) it stays above 0.45 */
    a->lambda_max = VDC_R(0.1);
    a->posture_gain = VDC_R(0.0); /* square task Jacobian: no null space */
    for (i = 0; i < VDC_MAX_DOF; ++i) {
        a->q_posture[i] = VDC_R(0.0);
    }
}

void vdc_paper_defaults(vdc_ctrl_params_t *p)
{
    int k, i, j;
    const vdc_real g[3] = {VDC_R(0.0), VDC_R(-9.8), VDC_R(0.0)};
    p->algorithm = 1u;
    p->reference_source = VDC_REF_INTERNAL;
    p->tip_wrench_ff = 0u; /* the paper's line 3: F_{n+1,r} = 0 */
    for (k = 0; k < VDC_NARMS; ++k) {
        vdc_arm_params_t *a = &p->arm[k];
        vdc_link_params_t *lp = &p->link[k];
        vdc_joint_params_t *jp = &p->joint[k];
        vdc_paper_arm(a, k);
        lp->form = (uint8_t)VDC_FORM_PLANAR;
        lp->adapt = 1u;
        for (j = 0; j < 3; ++j) {
            lp->gravity[j] = g[j];
        }
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            /* the paper's 3 links (every preset holds 3 joints), zero beyond; the planar form's 4 entries */
            vdc_real th[VDC_LINK_NP_MAX];
            for (j = 0; j < VDC_LINK_NP_MAX; ++j) {
                th[j] = VDC_R(0.0);
            }
            vdc_paper_theta_planar(i, th);
            for (j = 0; j < VDC_TWIST_DIM; ++j) {
                lp->KD[i][j] = VDC_R(80.0); /* (78) K_Di = diag(80) */
            }
            for (j = 0; j < VDC_LINK_NP_MAX; ++j) {
                const vdc_real t = th[j];
                const vdc_real span = VDC_R(0.5) * vdc_fabs(t) + VDC_R(0.01);
                lp->P[i][j] = VDC_R(1.0); /* (78) P_i = diag(1) */
                lp->theta0[i][j] = VDC_R(0.8) * t;
                lp->theta_min[i][j] = t - span;
                lp->theta_max[i][j] = t + span;
            }
            jp->kd[i] = VDC_R(10.0);
            for (j = 0; j < VDC_JOINT_NP; ++j) {
                /* (21)'s gains of [B, k_c, k_v, c]; B held at 0: the rotor inertia is not adapted */
                jp->P[i][j] = (j == 0) ? VDC_R(0.0) : VDC_R(1.0);
                jp->theta0[i][j] = VDC_R(0.0);
                jp->theta_min[i][j] = VDC_R(-10.0);
                jp->theta_max[i][j] = VDC_R(10.0);
            }
            jp->theta_min[i][0] = VDC_R(0.0); /* B >= 0 */
            jp->theta_min[i][1] = VDC_R(0.0); /* k_c >= 0 */
            jp->theta_min[i][2] = VDC_R(0.0); /* k_v >= 0 */
            p->tau_max[k][i] = VDC_R(300.0);
            p->qd_max[k][i] = VDC_R(10.0);
        }
        jp->n_dof = 3u;
        jp->adapt = 1u;
        jp->sgn_eps = VDC_R(0.01);
        for (i = 0; i < 3; ++i) {
            p->grasp_r[k][i] = VDC_R(0.0);
        }
        p->grasp_r[k][0] = (k == 0) ? VDC_R(-0.1) : VDC_R(0.1);
        vdc_m3_rotz(VDC_R(0.0), VDC_R(-1.0), p->grasp_R[k]); /* end-effector points down: RotZ(-pi/2) */
    }
    p->inner.m = 3u;
    p->ifc.m = 3u;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (j = 0; j < VDC_TASK_MAX; ++j) {
            p->inner.H[k][j] = VDC_R(1.0);   /* (78) H_d */
            p->inner.D[k][j] = VDC_R(80.0);  /* (78) D_d */
            p->inner.K[k][j] = VDC_R(300.0); /* (78) K_d */
            p->inner.e_max[k][j] = VDC_R(0.05);
            p->ifc.Kp[k][j] = VDC_R(5.0);    /* (78) K_Ip */
            p->ifc.Ki[k][j] = VDC_R(20.0);   /* (78) K_Ii */
            p->ifc.z_max[k][j] = VDC_R(50.0);
            p->ref_f_int_d[k][j] = VDC_R(0.0);
        }
    }
    p->ref_f_int_d[0][0] = VDC_R(25.0); /* (75) */
    p->ref_f_int_d[1][0] = VDC_R(-25.0);
    p->outer.H = VDC_R(3.0);            /* (78) */
    p->outer.K = VDC_R(300.0);
    p->outer.alpha = VDC_R(0.01);
    p->outer.beta = VDC_R(20.0);
    p->outer.d0 = VDC_R(10.0);
    p->outer.dt_nominal = VDC_R(0.001);
    p->outer.env_stiffness_max = VDC_R(8000.0);
    p->outer.e_max = VDC_R(0.1);
    p->outer.psi_max = VDC_R(0.1);
    p->outer.release_rate = VDC_R(5.0);   /* [1/s] ours: psi relaxes in free motion (tau = 0.2 s) */
    p->outer.free_threshold = VDC_R(1.0); /* [N] */
    p->outer.d_tau = VDC_R(0.0);          /* (32) as the paper: no low-pass on d(t) */
#if VDC_ALG5
    /* algorithm 5 (ours, docs/algorithm5.md): the estimate's forgetting, its contact threshold and clamps, the
     * approach's speed and the demand's rate limit */
    p->outer.env_forget = VDC_R(5.0);
    p->outer.env_f_min = VDC_R(2.0);
    p->outer.env_k_min = VDC_R(500.0);
    p->outer.env_k_max = VDC_R(300000.0);
    p->outer.env_approach = VDC_R(0.05);
    p->outer.env_fd_rate = VDC_R(0.0);
#endif
    p->outer.adapt_psi = 1u;
    p->outer.dyn_damping = 1u;
    p->kf.n_ch = 7u;
    for (i = 0; i < VDC_KF_MAX_CH; ++i) {
        p->kf.q[i] = VDC_R(50.0);   /* [N^2/s^3]: natural frequency (q / (r dt))^(1/4) = 21 rad/s */
        p->kf.r[i] = VDC_R(0.25);   /* (0.5 N)^2 sensor noise (assumption) */
    }
    p->kf.r[2] = VDC_R(0.0025);     /* moments: (0.05 N m)^2 */
    p->kf.r[5] = VDC_R(0.0025);
    p->kf.q[2] = VDC_R(0.5);        /* the same bandwidth for the moment channels */
    p->kf.q[5] = VDC_R(0.5);
    p->kf.q[6] = VDC_R(1000.0);     /* the contact force, faster (45 rad/s): at 21 rad/s the outer loop rings */
    p->kf.p0_rate = VDC_R(100.0);
    p->kf.dt_steady = VDC_R(0.0); /* section 5's start: P = diag(r, p0_rate) */
    p->kf.gate = VDC_R(0.0);      /* section 5's filter takes every sample */
    p->contact_n[0] = VDC_R(0.0);
    p->contact_n[1] = VDC_R(1.0);      /* the object pushes up (+y) into the surface */
    p->contact_n[2] = VDC_R(0.0);
    for (i = 0; i < VDC_TASK_MAX; ++i) {
        p->lambda[i] = VDC_R(20.0);
    }
    for (i = 0; i < 3; ++i) {
        p->wrench_max[i] = VDC_R(2000.0);     /* [N]: the sensor's range */
        p->wrench_max[3 + i] = VDC_R(500.0);  /* [N m] */
    }
    p->f_contact_max = VDC_R(500.0);
    p->contact_threshold = VDC_R(1.0);
    p->safe_ramp_rate = VDC_R(200.0);
    p->dt_max = VDC_R(0.01);
    p->qd_tau = VDC_R(0.0); /* the paper's law takes the measured velocities as they are */
    /* (77): (0.5, 1) -> (0, 1.1) -> (1, 1.1) -> (0.5, 1), T = 2, 6, 2 s */
    p->traj.n_wp = 4u;
    p->traj.t0 = VDC_R(0.0);
    {
        const vdc_real wp[4][2] = {{VDC_R(0.5), VDC_R(1.0)}, {VDC_R(0.0), VDC_R(1.1)},
                                   {VDC_R(1.0), VDC_R(1.1)}, {VDC_R(0.5), VDC_R(1.0)}};
        for (i = 0; i < 4; ++i) {
            p->traj.wp[i][0] = wp[i][0];
            p->traj.wp[i][1] = wp[i][1];
            p->traj.wp[i][2] = VDC_R(0.0);
        }
    }
    p->traj.T[0] = VDC_R(2.0);
    p->traj.T[1] = VDC_R(6.0);
    p->traj.T[2] = VDC_R(2.0);
    /* (76) */
    {
        const vdc_real t[6] = {VDC_R(0.0), VDC_R(2.0), VDC_R(3.0), VDC_R(4.0), VDC_R(5.0), VDC_R(8.0)};
        const vdc_real f[6] = {VDC_R(0.0), VDC_R(10.0), VDC_R(15.0), VDC_R(5.0), VDC_R(10.0), VDC_R(0.0)};
        p->f_env_schedule.n = 6u;
        for (i = 0; i < 6; ++i) {
            p->f_env_schedule.t[i] = t[i];
            p->f_env_schedule.value[i] = f[i];
        }
        p->f_env_schedule.ramp = VDC_R(0.0); /* (76)'s steps */
    }
    vdc_m3_identity(p->ref_R);
    /* the safety monitor (ours, docs/safety.md) */
    p->safety.enabled = 1u;
    p->safety.tau_rate_max = VDC_R(50000.0);  /* [N m/s]: 50 N m per 1 ms cycle; after start-up the law moves < 35 */
    p->safety.f_int_max = VDC_R(200.0);       /* [N]: 8 x the squeeze of (75) */
    p->safety.f_contact_limit = VDC_R(200.0); /* [N] */
    p->safety.recover_cycles = 100u;          /* 0.1 s inside every limit */
    /* stops (docs/safety.md): the law holds the object for limits, sensors and the link; a law that
     * cannot be trusted (NaN, numeric failure) ramps */
    p->safety.stop[VDC_FAULT_LIMIT] = (uint8_t)VDC_STOP_CONTROLLED;
    p->safety.stop[VDC_FAULT_SENSOR] = (uint8_t)VDC_STOP_CONTROLLED;
    p->safety.stop[VDC_FAULT_LINK] = (uint8_t)VDC_STOP_CONTROLLED;
    p->safety.stop[VDC_FAULT_LAW] = (uint8_t)VDC_STOP_RAMP;
    p->safety.stop_time = VDC_R(0.5);         /* [s] */
    p->safety.lift = VDC_R(0.02);             /* [m]: 4 x the scenario's 5 mm penetration */
    p->safety.resync_cycles = 20u;            /* 20 ms: a 30 N m step after a gap becomes 1.5 N m per cycle */
    p->safety.gap_stop_cycles = 100u;         /* 0.1 s without a state: as the watchdog's timeout */
    /* the plausibility checks depend on the sensors (their noise, the encoder, the payload): off here,
     * switched on by a configuration that knows them (host/scenarios/paper.toml [safety]) */
    p->safety.stuck_cycles_wrench = 0u;
    p->safety.stuck_cycles_contact = 0u;
    p->safety.encoder_tol = VDC_R(1e-4);      /* [rad] */
    p->safety.encoder_cycles = 0u;
    p->safety.obj_mass = VDC_R(0.0);          /* [kg] */
    p->safety.contact_tol = VDC_R(0.0);       /* [N] */
    p->safety.contact_cycles = 20u;
    p->safety.degraded = 1u;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            p->safety.q_min[k][i] = VDC_R(-3.0); /* [rad]: the scenario stays within +-2.63 */
            p->safety.q_max[k][i] = VDC_R(3.0);
            p->safety.qd_limit[k][i] = VDC_R(5.0); /* [rad/s]: the scenario stays below 1 */
        }
    }
}
