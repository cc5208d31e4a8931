/**
 * @file vdc_ctrl.h
 * @brief The control cycle: every block of the dual-loop scheme in order.
 *
 * Per cycle (dt passed in, no clock read), one static stage each in vdc_ctrl.c, a profiling mark
 * (vdc_prof.h) after each:
 *   1. checks: validate measurements and setpoints (finite, in range) -> else safe output;
 *      gaps; plausibility                                         stage_checks      VDC_PROF_CHECK
 *   2. kinematics of both arms (FK, J, Jdot)                      stage_kinematics  VDC_PROF_KIN
 *   3. Kalman filter of the wrist wrenches and the contact force  stage_filter      VDC_PROF_KF
 *   4. object pose from arm a's grasp; force separation (16)-(19) stage_object      VDC_PROF_FSEP
 *   5. outer loop (30)-(33) along contact_n                       stage_outer       VDC_PROF_OUTER
 *   7. inner loop (23)-(25) on the internal force                 stage_inner       VDC_PROF_INNER
 *   per arm:
 *   6. end-effector desired motion from the object's, (1)-(4)
 *   8. required velocity with position-error term and (26)-(27)   stage_reference   VDC_PROF_REF_A/B
 *   9. VDC link (lines 1-14) and joint (20)-(22) dynamics          stage_dynamics    VDC_PROF_VDC_A/B
 *  10. direct internal-force PI (28), tau_F = J^T u
 *  11. tau = tau_link + tau* + tau_F, isfinite guard, saturation, the safety monitor and
 *      the stops                                                  stage_output
 *  12. diagnostics                                                stage_diag        VDC_PROF_IFC_OUT
 * The intermediates live in vdc_ctrl_t.w (vdc_work_t).
 *
 * Algorithms (section 5): 1 full; 2 d(t) = 1; 3 psi = 0; 4 no VDC adaptation.
 *
 * Safe output: on any run-time error each torque ramps from its last value
 * toward zero at safe_ramp_rate [N m/s] (no jump, never NaN); status says
 * why, bad_index says which input. Input and dt errors are caught before any
 * block runs, so no state changes; a numeric error found mid-cycle
 * (VDC_ERR_SINGULAR, VDC_ERR_NUMERIC) may leave the blocks run so far updated.
 */
#ifndef VDC_CTRL_H
#define VDC_CTRL_H

#include "vdc_config.h"
#include "vdc_status.h"
#include "vdc_kin.h"
#include "vdc_fsep.h"
#include "vdc_link.h"
#include "vdc_joint.h"
#include "vdc_inner.h"
#include "vdc_ifc.h"
#include "vdc_outer.h"
#include "vdc_kf.h"
#include "vdc_ref.h"

typedef enum { VDC_REF_STREAMED = 0, VDC_REF_INTERNAL = 1 } vdc_ref_source_t;

/** bad_index encoding of input errors */
typedef enum {
    VDC_IDX_Q = 0,          /**< + arm * VDC_MAX_DOF + joint */
    VDC_IDX_QD = 100,       /**< + arm * VDC_MAX_DOF + joint */
    VDC_IDX_WRENCH = 200,   /**< + arm * 6 + row */
    VDC_IDX_CONTACT = 300,
    VDC_IDX_SETPOINT = 400, /**< + field: 0..2 p, 3..5 v, 6..8 a, 9..17 R, 18..20 w, 21..23 wd, 24 f_env_d, 25 + arm * 6 + row f_int_d */
    VDC_IDX_DT = 500
} vdc_input_index_t;

typedef struct {
    vdc_real q[VDC_NARMS][VDC_MAX_DOF];          /**< joint positions [rad] */
    vdc_real qd[VDC_NARMS][VDC_MAX_DOF];         /**< joint velocities [rad/s] */
    vdc_real wrench[VDC_NARMS][VDC_TWIST_DIM];   /**< wrench each end-effector exerts on the object, world axes, at its origin [N, N m] */
    vdc_real f_contact;                          /**< contact force on the object along -contact_n [N]; signed (sensor noise around 0), |f| <= f_contact_max */
} vdc_meas_t;

typedef struct {
    vdc_real p[3], v[3], a[3];                   /**< object centre [m, m/s, m/s^2], world */
    vdc_real R[9];                               /**< object orientation, world */
    vdc_real w[3], wd[3];                        /**< object angular velocity, acceleration [rad/s, rad/s^2] */
    vdc_real f_env_d;                            /**< desired contact force [N] */
    vdc_real f_int_d[VDC_NARMS][VDC_TASK_MAX];   /**< desired internal wrench, task rows [N | N m], Eq. (75) */
} vdc_setpoint_t;

typedef struct {
    vdc_real tau[VDC_NARMS][VDC_MAX_DOF];        /**< motor torques [N m] */
    int32_t status;                              /**< vdc_status_t */
    uint32_t flags;                              /**< VDC_FLAG_* */
    int32_t bad_index;                           /**< VDC_IDX_* of the offending input, -1 if none */
} vdc_output_t;

/** The diagnostics of a cycle. Per arm only the task rows (m), the joints (n_dof) and the link form's
 *  parameters are written; the entries past them never are: zero the struct once before the first cycle. */
typedef struct {
    vdc_real t;                                  /**< controller time of this cycle [s] */
    vdc_real x_obj[3];                           /**< measured object centre [m] */
    vdc_real x_obj_d[3];                         /**< desired object centre before the outer loop [m] */
    vdc_real x_obj_r[3];                         /**< after the outer loop [m] */
    vdc_real f_meas_filt[VDC_NARMS][VDC_TASK_MAX];
    vdc_real f_int[VDC_NARMS][VDC_TASK_MAX];     /**< filtered internal wrench F_I [N | N m] */
    vdc_real f_ext[VDC_NARMS][VDC_TASK_MAX];     /**< filtered external part F_E */
    vdc_real f_int_d[VDC_NARMS][VDC_TASK_MAX];
    vdc_real f_env;                              /**< filtered contact force [N] */
    vdc_real f_env_d;
    vdc_real psi, d, D_o, dx_o;                  /**< outer loop: psi [m], d [-], D_o [N s/m], Delta X_o [m] */
    vdc_real inner_e[VDC_NARMS][VDC_TASK_MAX];   /**< inner-loop reference offsets */
    vdc_real x_err[VDC_NARMS][VDC_TASK_MAX];     /**< X_r - X per arm, task rows */
    vdc_real qd_r[VDC_NARMS][VDC_MAX_DOF];
    vdc_real qdd_r[VDC_NARMS][VDC_MAX_DOF];
    vdc_real tau_link[VDC_NARMS][VDC_MAX_DOF];
    vdc_real tau_joint[VDC_NARMS][VDC_MAX_DOF];
    vdc_real tau_f[VDC_NARMS][VDC_MAX_DOF];
    vdc_real theta_link[VDC_NARMS][VDC_MAX_DOF][VDC_LINK_NP_MAX];
    vdc_real theta_joint[VDC_NARMS][VDC_MAX_DOF][VDC_JOINT_NP];
    vdc_real manipulability[VDC_NARMS];
    uint32_t q_sat;                              /**< the fixed-point build's saturated operations since init (vdc_qreal.h); 0 in float and double */
    uint8_t fresh;                               /**< 1: the law ran this cycle and every field is of it; 0: a failed cycle
                                                      (the safe output): only t, fresh and the estimates (theta_*, psi, d,
                                                      D_o, dx_o, inner_e) are written, the rest is the caller's as it was */
} vdc_diag_t;

/** Stop categories (after IEC 60204-1 stop 0/1/2; docs/safety.md). */
typedef enum {
    VDC_STOP_NONE = 0,       /**< no stop in force */
    VDC_STOP_CONTROLLED = 1, /**< the law keeps running on a stop setpoint: force demand ramped to 0, object lifted off
                                  by safety.lift along -contact_n, pose held, squeeze kept at F_Id, adaptation frozen */
    VDC_STOP_RAMP = 2,       /**< torques ramp to zero at safe_ramp_rate (the law is not trusted) */
    VDC_STOP_ZERO = 3        /**< torques zero at once (a board with brakes) */
} vdc_stop_t;

/** Fault classes: each has its own configured stop (safety.stop[class]). */
typedef enum {
    VDC_FAULT_LIMIT = 0,     /**< a limit of the monitor: q, qd, internal force, contact force */
    VDC_FAULT_SENSOR = 1,    /**< a sensor found implausible: stuck channel, encoder rate, contact vs wrists (degraded mode off) */
    VDC_FAULT_LINK = 2,      /**< the state stream stopped longer than gap_stop_cycles */
    VDC_FAULT_LAW = 3,       /**< the law cannot be trusted: NaN or out-of-range input, numeric failure (ramp or zero only) */
    VDC_FAULT_CLASSES = 4
} vdc_fault_class_t;

/**
 * The safety monitor, run every cycle around the control law (docs/safety.md):
 *  - torque-rate limit: |tau_k - tau_{k-1}| <= tau_rate_max dt (clamp, VDC_FLAG_RATE_LIMIT);
 *  - joint position and velocity limits, the filtered internal force of each arm
 *    (norm of its force rows) and the filtered contact force (class LIMIT);
 *  - plausibility (class SENSOR): a wrist or contact channel repeating its reading to the
 *    bit for stuck_cycles; a joint's position step against its velocity (encoder_tol,
 *    encoder_cycles); the contact force against n . (F_a + F_b) + m_o n . (g - a_d) from the
 *    wrists (contact_tol, contact_cycles): degraded mode (VDC_FLAG_DEGRADED, the outer loop
 *    runs on that estimate) when `degraded` is set, else a stop;
 *  - gaps of the state stream (vdc_ctrl_sync): the output blends from the held torque to the
 *    law's over min(lost + 1, resync_cycles) cycles; a gap over gap_stop_cycles is class LINK;
 *  - a violation latches its own status (VDC_ERR_SAFETY_*, VDC_ERR_SENSOR_*) and takes the
 *    stop of its class (vdc_stop_t); the way back: after recover_cycles consecutive clean
 *    cycles (0: only vdc_ctrl_safety_reset()); a controlled stop returns along a blend of
 *    stop_time from the hold setpoint to the task's.
 * The watchdog on the input stream lives in the platform layer (app.c: timeout).
 */
typedef struct {
    uint8_t enabled;                             /**< 0: monitor off (limits not checked) */
    vdc_real tau_rate_max;                       /**< [N m/s], > 0 */
    vdc_real q_min[VDC_NARMS][VDC_MAX_DOF];      /**< [rad], -2 pi <= q_min < q_max <= 2 pi */
    vdc_real q_max[VDC_NARMS][VDC_MAX_DOF];
    vdc_real qd_limit[VDC_NARMS][VDC_MAX_DOF];   /**< [rad/s], in (0, qd_max] */
    vdc_real f_int_max;                          /**< bound of |F_I| per arm (force rows) [N], > 0 */
    vdc_real f_contact_limit;                    /**< bound of the filtered contact force [N], in (0, f_contact_max] */
    uint32_t recover_cycles;                     /**< good cycles before the automatic return; 0 = explicit reset only; <= 1e6 */
    uint8_t stop[VDC_FAULT_CLASSES];             /**< vdc_stop_t per vdc_fault_class_t; LAW: RAMP or ZERO only */
    vdc_real stop_time;                          /**< controlled stop: force ramp, lift-off and return blend [s], in (0, 10] */
    vdc_real lift;                               /**< controlled stop: lift-off distance along -contact_n [m], in [0, 0.2] */
    uint32_t resync_cycles;                      /**< longest blend from the held torque after a gap or a stop [cycles], <= 1e4; 0 = none */
    uint32_t gap_stop_cycles;                    /**< a gap of more lost periods is a LINK fault, in [1, 1e6] */
    uint32_t stuck_cycles_wrench;                /**< a wrist channel bit-identical this long is stuck; 0 = off (a sensor without noise) */
    uint32_t stuck_cycles_contact;               /**< the same for the contact channel; 0 = off */
    vdc_real encoder_tol;                        /**< |dq - qd dt| above this [rad] is implausible, > 0 */
    uint32_t encoder_cycles;                     /**< ... for this many consecutive cycles, in [1, 1e4]; 0 = check off */
    vdc_real obj_mass;                           /**< the object's mass for the wrists' contact estimate [kg], >= 0 */
    vdc_real contact_tol;                        /**< |f_contact - estimate| above this [N] is implausible; 0 = check off */
    uint32_t contact_cycles;                     /**< ... for this many consecutive cycles, in [1, 1e4] */
    uint8_t degraded;                            /**< 1: an implausible contact sensor is replaced by the estimate; 0: stop */
} vdc_safety_params_t;

typedef struct {
    uint8_t algorithm;                           /**< 1..4 */
    uint8_t reference_source;                    /**< VDC_REF_STREAMED or VDC_REF_INTERNAL */
    uint8_t tip_wrench_ff;                       /**< 1: F_{n+1,r} = filtered F_E of the arm (feedforward) */
    vdc_arm_params_t arm[VDC_NARMS];
    vdc_link_params_t link[VDC_NARMS];
    vdc_joint_params_t joint[VDC_NARMS];
    vdc_inner_params_t inner;
    vdc_ifc_params_t ifc;
    vdc_outer_params_t outer;
    vdc_kf_params_t kf;                          /**< n_ch = 2 m + 1: arm a rows, arm b rows, contact */
    vdc_real grasp_r[VDC_NARMS][3];              /**< end-effector origin in the object frame [m], Eq. (1)-(2) */
    vdc_real grasp_R[VDC_NARMS][9];              /**< end-effector orientation in the object frame */
    vdc_real contact_n[3];                       /**< unit normal from the object into the environment, world */
    vdc_real lambda[VDC_TASK_MAX];               /**< position-error gain of the required velocity [1/s] */
    vdc_real tau_max[VDC_NARMS][VDC_MAX_DOF];    /**< torque limits [N m], > 0 */
    vdc_real qd_max[VDC_NARMS][VDC_MAX_DOF];     /**< accepted |qd| [rad/s], > 0 */
    vdc_real wrench_max[VDC_TWIST_DIM];          /**< accepted |wrench| rows [N | N m], > 0 */
    vdc_real f_contact_max;                      /**< accepted |contact force| [N], > 0 */
    vdc_real contact_threshold;                  /**< in-contact flag threshold [N] */
    vdc_real safe_ramp_rate;                     /**< torque ramp-down in the safe state [N m/s], > 0 */
    vdc_real dt_max;                             /**< largest accepted dt [s], > 0 */
    vdc_real qd_tau;                             /**< time constant of a first-order low-pass on the joint velocities the
                                                      law uses (the checks and the monitor see them raw) [s], in [0, 1];
                                                      0 = the paper: none */
    /* internal reference (VDC_REF_INTERNAL) */
    vdc_cycloid_params_t traj;                   /**< object centre trajectory, Eq. (77) */
    vdc_schedule_params_t f_env_schedule;        /**< Eq. (76) */
    vdc_real ref_R[9];                           /**< object orientation (constant) */
    vdc_real ref_f_int_d[VDC_NARMS][VDC_TASK_MAX]; /**< Eq. (75) */
    vdc_safety_params_t safety;
} vdc_ctrl_params_t;

/**
 * The cycle's intermediates, kept with the state (as Pinocchio's Data) so that the stages of
 * vdc_ctrl_step pass nothing but (p, c) and read like the steps above. Written and read within one
 * cycle only: nothing in it carries over, but the internal reference's constant fields, set by vdc_ctrl_reset.
 */
typedef struct {
    const vdc_setpoint_t *sp;                    /**< the setpoint the law runs on (the task's, or the stop's) */
    const vdc_setpoint_t *sp_task;               /**< the task's setpoint (streamed or internal) */
    vdc_setpoint_t sp_int;                       /**< the internal reference of this cycle (its constant fields R, w, wd, f_int_d: vdc_ctrl_reset's) */
    vdc_setpoint_t sp_stop;                      /**< the controlled stop's setpoint */
    vdc_real dt, dt_kf;                          /**< the period [s]; the filter's prediction span over a gap [s] */
    uint32_t lost;                               /**< periods lost before this cycle */
    vdc_real z[VDC_KF_MAX_CH];                   /**< raw, then filtered task rows of both wrenches and the contact force */
    vdc_real F[VDC_KF_MAX_CH];                   /**< filtered wrist wrenches, task rows, arm a then arm b [N | N m]; then the contact force */
    vdc_real FE[2 * VDC_TASK_MAX], FI[2 * VDC_TASK_MAX]; /**< external and internal parts, Eq. (19) */
    vdc_real FIk[VDC_NARMS][VDC_TASK_MAX];       /**< F_I per arm (the task rows only) */
    vdc_real u[VDC_NARMS][VDC_TASK_MAX];         /**< internal-force PI output (28) */
    vdc_real f_env, f_used;                      /**< filtered contact force; the one the outer loop uses [N] */
    vdc_real R_obj[9], x_obj[3];                 /**< object pose from arm a's grasp, Eq. (1) */
    vdc_real Jo[VDC_NARMS][VDC_TASK_MAX * VDC_TASK_MAX]; /**< object Jacobians of the grasps, Eq. (16) */
    vdc_real pd[3], vd[3], ad[3];                /**< object reference after the outer loop, Eq. (30) [m, m/s, m/s^2] */
    vdc_real xerr[VDC_NARMS][VDC_TASK_MAX];      /**< X_d + e - X per arm, task rows */
    vdc_real qd_r[VDC_NARMS][VDC_MAX_DOF], qdd_r[VDC_NARMS][VDC_MAX_DOF]; /**< (26)-(27) */
    vdc_real tl[VDC_NARMS][VDC_MAX_DOF], tj[VDC_NARMS][VDC_MAX_DOF], tf[VDC_NARMS][VDC_MAX_DOF]; /**< link, joint, PI torques */
    vdc_real tau[VDC_NARMS][VDC_MAX_DOF];        /**< their sum (22) + (28) [N m] */
    int32_t viol;                                /**< this cycle's finding of the monitor (vdc_status_t), VDC_OK if clean */
    int32_t vbad;                                /**< its bad_index */
    int32_t bad;                                 /**< the bad_index of a failed check */
    uint32_t flags;                              /**< VDC_FLAG_* of this cycle */
    uint32_t joints_ok;                          /**< 1 if every joint is within the monitor's q and qd limits */
    const vdc_real (*qd)[VDC_MAX_DOF];           /**< the law's joint velocities: the measured ones or qd_f (qd_tau) */
} vdc_work_t;

/**
 * The input ranges and the monitor's joint limits as bit patterns (vdc_ctrl_init), for the cycle's fast input
 * check: q in [lo, lo + span] as ordered bits, |qd| and |wrench| below a bound's bits. A value the fast check
 * rejects is looked at again against the parameters themselves, which name it.
 */
typedef struct {
#if defined(VDC_REAL_DOUBLE) || defined(VDC_REAL_Q)
    uint64_t q_lo[VDC_NARMS][VDC_MAX_DOF], q_span[VDC_NARMS][VDC_MAX_DOF];   /**< arm.q_min, arm.q_max */
    uint64_t qs_lo[VDC_NARMS][VDC_MAX_DOF], qs_span[VDC_NARMS][VDC_MAX_DOF]; /**< safety.q_min, safety.q_max */
    uint64_t qd_max[VDC_NARMS][VDC_MAX_DOF], qd_lim[VDC_NARMS][VDC_MAX_DOF]; /**< qd_max, safety.qd_limit */
    uint64_t w_max[VDC_NARMS][VDC_TASK_MAX], fc_max;                         /**< wrench_max of the task rows, f_contact_max */
#else
    uint32_t q_lo[VDC_NARMS][VDC_MAX_DOF], q_span[VDC_NARMS][VDC_MAX_DOF];
    uint32_t qs_lo[VDC_NARMS][VDC_MAX_DOF], qs_span[VDC_NARMS][VDC_MAX_DOF];
    uint32_t qd_max[VDC_NARMS][VDC_MAX_DOF], qd_lim[VDC_NARMS][VDC_MAX_DOF];
    uint32_t w_max[VDC_NARMS][VDC_TASK_MAX], fc_max;
#endif
} vdc_meas_limits_t;

typedef struct {
    /* effective per-block parameters (algorithm switches applied at init) */
    vdc_link_params_t link_p[VDC_NARMS];
    vdc_joint_params_t joint_p[VDC_NARMS];
    vdc_outer_params_t outer_p;
    /* block states */
    vdc_kin_state_t kin[VDC_NARMS];
    vdc_link_state_t link[VDC_NARMS];
    vdc_joint_state_t joint[VDC_NARMS];
    vdc_inner_state_t inner;
    vdc_ifc_state_t ifc;
    vdc_outer_state_t outer;
    vdc_kf_state_t kf;
    vdc_real t;                                  /**< controller time [s], = t_us * 1e-6 */
    uint64_t t_us;                               /**< controller time [us], exact (a float sum of dt would drift by a cycle in 10 s) */
    uint32_t t_sec, t_frac_us;                   /**< the same as whole seconds and microseconds (t = t_sec + t_frac_us 1e-6) */
    vdc_real tau_prev[VDC_NARMS][VDC_MAX_DOF];   /**< last output [N m] */
    int32_t safety_latched;                      /**< VDC_ERR_SAFETY_* held, 0 if none */
    int32_t safety_bad_index;
    uint32_t safety_good;                        /**< consecutive cycles inside every limit while latched */
    uint32_t safety_trips;                       /**< violations since init */
    uint8_t stop;                                /**< vdc_stop_t in force (VDC_STOP_NONE if none) */
    uint8_t stop_phase;                          /**< controlled stop: 0 none, 1 stopping/holding, 2 returning */
    uint64_t stop_t0_us;                         /**< when the phase began (controller clock) [us] */
    vdc_real stop_p0[3], stop_R0[9], stop_f0;    /**< the object pose and force demand the stop started from */
    vdc_setpoint_t sp_last;                      /**< the setpoint the law used in the last cycle (the return starts there) */
    /* gaps (vdc_ctrl_sync) */
    uint32_t gap_lost;                           /**< periods lost before this cycle, 0 if none */
    uint32_t gap_lost_max;                       /**< longest gap since init [periods] */
    uint32_t gaps;                               /**< gaps since init */
    uint32_t resync_left, resync_len;            /**< blend from the held torque: cycles left, of */
    /* plausibility monitors */
    vdc_real z_prev[VDC_KF_MAX_CH];              /**< last raw wrist rows and contact reading */
    uint32_t stuck_run[VDC_KF_MAX_CH];           /**< cycles each has repeated to the bit */
    vdc_real q_prev[VDC_NARMS][VDC_MAX_DOF];     /**< last accepted joint positions */
    uint32_t enc_run[VDC_NARMS][VDC_MAX_DOF];    /**< consecutive implausible position steps */
    uint8_t prev_ok;                             /**< z_prev, q_prev hold a previous cycle */
    uint32_t contact_run;                        /**< consecutive cycles the contact sensor disagrees */
    uint8_t degraded;                            /**< 1: the contact sensor is replaced by the wrists' estimate (latched) */
    vdc_real f_contact_est;                      /**< the wrists' estimate of the contact force [N] */
    int32_t monitor_status;                      /**< first plausibility finding since init (VDC_ERR_SENSOR_*), 0 if none */
    int32_t monitor_bad_index;
    uint32_t monitor_cycle;                      /**< the cycle (cycles) it was found in */
    uint32_t q_sat0;                             /**< the fixed-point operations' saturation count at init (0 in float and double) */
    const char *param_error;                     /**< after a failed init: the first parameter outside its allowed range (e.g. "inner.K", "outer.alpha (Eq. (66))"), NULL for a structural error */
    vdc_real param_lo, param_hi;                 /**< its allowed range */
    int16_t param_index;                         /**< its index in vdc_param_table() (-1: none); a build without names (VDC_NO_PARAM_NAMES) gives this only */
    uint32_t cycles;                             /**< cycles run */
    uint32_t faults;                             /**< cycles that ended in the safe output */
    uint32_t initialised;
    uint8_t kin_planar[VDC_NARMS];               /**< 1: the arm's kinematics take the planar path (vdc_kin_is_planar) */
    vdc_real ref_rw[VDC_NARMS][3];               /**< internal reference: ref_R grasp_r[k], constant (set at init) [m] */
    vdc_real ref_Red[VDC_NARMS][9];              /**< internal reference: ref_R grasp_R[k], the end-effector's desired orientation */
    vdc_meas_limits_t lim;                       /**< the input and joint limits as bit patterns (init) */
#if VDC_LAW_FILTERS
    vdc_real qd_f[VDC_NARMS][VDC_MAX_DOF];       /**< qd_tau > 0: the low-passed joint velocities [rad/s] */
    uint8_t qd_f_ok;                             /**< qd_f holds a previous cycle's filter output */
#endif
    vdc_work_t w;                                /**< the cycle's intermediates */
} vdc_ctrl_t;

/**
 * Validate every block's parameters and reset. On VDC_ERR_ALPHA_BOUND,
 * *alpha_bound (if not NULL) holds the bound of (66).
 * The controller keeps what it derives from p (the blocks' effective parameters, the internal
 * reference's constant products and fields, the input limits as bit patterns): a changed p takes
 * effect through another vdc_ctrl_init, not between steps.
 */
vdc_status_t vdc_ctrl_init(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, vdc_real *alpha_bound);
/** Leave a latched safety state (the explicit way back when recover_cycles = 0); a controlled stop returns along its blend. */
void vdc_ctrl_safety_reset(vdc_ctrl_t *c);
/**
 * Set the controller clock to the time of the coming cycle, t_us = k dt from the plant's
 * cycle counter k. If periods were lost since the last cycle (states dropped, the link
 * stalled, the controller delayed), the next vdc_ctrl_step knows: the Kalman filter
 * predicts over the gap, the encoder check skips it, the output blends from the held
 * torque (tau_prev) to the law's, and a gap over safety.gap_stop_cycles is a LINK fault.
 * Integrators and adaptation step once with dt: they learn nothing from lost samples.
 * A t_us not after the last cycle (a new run) only sets the clock.
 */
void vdc_ctrl_sync(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, uint64_t t_us, vdc_real dt);
/**
 * The plant says it applied tau over the last `held` + 1 periods, not the last output: a command
 * came late and the drive held an older one (the state's applied cycle). The next vdc_ctrl_step
 * takes tau as the torque it starts from: the output blends from it to the law's over
 * min(held + 1, safety.resync_cycles) cycles and the rate limit counts from it, as after a gap,
 * so the plant sees no step the controller did not see. [N m]
 * A tau the output could not have had is no start: beyond tau_max it is taken at tau_max, non-finite
 * it leaves the controller's own last output (per joint), so no output starts outside the limits.
 */
void vdc_ctrl_applied(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_real tau[VDC_NARMS][VDC_MAX_DOF],
                      uint32_t held);
/**
 * This controller's first cycle is not the plant's: the plant has run and applied tau over the last
 * `held` + 1 periods, the command of a controller before this one (a process started again, a board
 * after a reset). Call after vdc_ctrl_sync and before the first vdc_ctrl_step; on a controller that has
 * run a cycle it does nothing (vdc_ctrl_applied is the call then). The first cycle then starts from
 * what the plant does, not from a run at rest:
 *   - the output starts from tau, as after a gap (vdc_ctrl_applied), and blends to the law's over
 *     safety.resync_cycles, the longest blend: the law's own start (its filter, impedances and
 *     reference rates from their initial states) is a transient too; the rate limit counts from tau;
 *   - `held` periods without a command are a gap of that length: over safety.gap_stop_cycles, the
 *     LINK fault's stop, as for a state stream that stopped for as long; VDC_HELD_UNKNOWN (a plant
 *     that can say only "16 or more", CAN's AppliedAge) is a gap over any limit: a controller that
 *     cannot tell how stale the plant's command is takes the stop;
 *   - the filter starts as for a force under way (vdc_kf_state_t.warm_start).
 * Without it a start mid-run steps the torque from the held one towards 0 (at the rate limit), and
 * the filter takes the first samples' noise as a force rate: in the restart case, 100 to 340 N of
 * internal force for a few cycles (docs/safety.md). tau [N m].
 */
#define VDC_HELD_UNKNOWN 0xFFFFFFFFu /**< vdc_ctrl_takeover: held for an unknown number of periods */
void vdc_ctrl_takeover(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_real tau[VDC_NARMS][VDC_MAX_DOF],
                       uint32_t held);
/** Reset all states (time, estimates, integrators) to their initial values. */
void vdc_ctrl_reset(const vdc_ctrl_params_t *p, vdc_ctrl_t *c);
/**
 * One control cycle. sp may be NULL when reference_source = VDC_REF_INTERNAL.
 * diag may be NULL. Returns out->status.
 */
vdc_status_t vdc_ctrl_step(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_meas_t *m, const vdc_setpoint_t *sp,
                           vdc_real dt, vdc_output_t *out, vdc_diag_t *diag);
/** The setpoint the internal generators give at time t. */
void vdc_ctrl_internal_setpoint(const vdc_ctrl_params_t *p, vdc_real t, vdc_setpoint_t *sp);

#endif
