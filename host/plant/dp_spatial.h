/**
 * @file dp_spatial.h
 * @brief The spatial closed chain: two serial arms in 3-D holding one free rigid body by
 *        rigid 6-D grasps, pressed onto a compliant table (C API of the C++ simulator).
 *
 * Model (docs/spatial.md, "The 3-D plant"):
 *   - each arm: M_k(q) q'' + h_k(q, q') = tau_k + tau_dis,k + J_k^T lambda_k   (Eq. (10), 6-D J_k)
 *   - the box: [m I, 0; 0, I_w] [a_o; wd_o] + [0; w_o x I_w w_o] = [m g + F_c + F_dis; r_c x F_c]
 *                                                                   - sum_k G_k^T lambda_k
 *     (a_o the centre's acceleration, w_o the angular velocity, both world axes; I_w = R_o I_c R_o^T)
 *   - rigid grasp (assumption 1 in 6-D): the end-effector frame of arm k equals the box's grasp frame k
 *     (6 constraints per arm); G_k = [I, -[r_k]x; 0, I], r_k = R_o grasp_p_k; solved at each evaluation
 *     from the KKT system (Schur complement, 12 x 12) with Baumgarte stabilisation
 *   - table: F_c = -(K delta + D delta') n at the box's contact point while delta = (p_c - p_w).n > 0,
 *     never pulling; no friction (the paper's (50) in 3-D)
 *   - friction (79), joint torque disturbance (80), force on the box (81)
 *   - RK4 with `substeps` sub-steps per control period, torques held; the orientation is a unit
 *     quaternion, renormalised after every sub-step, so R_o is orthonormal to rounding
 *   - sensors as the planar plant (dp_plant.h): wrist wrenches -lambda_k [f; n] in world axes at the
 *     end-effector origin plus noise, the contact force plus noise, encoders quantised
 *
 * The box's state: p_o (its centre), quaternion (w, x, y, z), v_o and w_o in world axes.
 */
#ifndef DP_SPATIAL_H
#define DP_SPATIAL_H
#include "dp_plant.h"
#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    dp_arm_t arm[DP_NARMS];
    double gravity[3];                /**< [m/s^2] */
    double obj_mass;                  /**< [kg], > 0 */
    double obj_inertia_c[9];          /**< about its centre, box axes [kg m^2], symmetric positive definite */
    double grasp_p[DP_NARMS][3];      /**< end-effector origin in the box frame [m] */
    double grasp_R[DP_NARMS][9];      /**< end-effector orientation in the box frame */
    double contact_point[3];          /**< the point of the box that touches the table, box frame [m] */
    double q0[DP_NARMS][DP_MAX_DOF];  /**< initial joints; the box's pose follows from arm a's end-effector */
    int32_t env_enabled;
    double env_stiffness;             /**< [N/m], >= 0 */
    double env_damping;               /**< [N s/m], >= 0 */
    double env_point[3];              /**< a point of the table's surface [m] */
    double env_normal[3];             /**< unit normal into the table (away from the box) */
    double fric_coulomb[DP_NARMS][DP_MAX_DOF];  /**< (79) [N m] */
    double fric_viscous[DP_NARMS][DP_MAX_DOF];  /**< (79) [N m s/rad] */
    double fric_eps;                  /**< smooth sign tanh(qd / eps) [rad/s], > 0 */
    double dis_amp[2], dis_omega[2];  /**< (80): sum_j amp_j sin(omega_j t) [N m, rad/s] */
    double dis_joint_mask[DP_NARMS][DP_MAX_DOF];
    double f_dis[3];                  /**< (81): force on the box's centre [N] */
    double f_dis_t0, f_dis_t1;        /**< while t0 <= t < t1 [s] */
    double noise_force, noise_moment, noise_contact;   /**< standard deviations [N, N m, N] */
    uint64_t seed;
    double encoder_counts_per_rev;    /**< 0 = no quantisation */
    int32_t velocity_from_encoder;
    int32_t substeps;                 /**< RK4 steps per control period, in [1, 1000] */
    double baumgarte_omega;           /**< [1/s] */
    double grasp_tol;                 /**< largest grasp error of q0 accepted [m, rad] (0: 1e-6) */
} dp_spatial_params_t;

typedef struct dp_spatial dp_spatial_t;

/** The length of the state vector x: n_a + n_b + 7 positions (p_o, quaternion w x y z), then
 *  n_a + n_b + 6 rates (v_o, w_o world); DP_SPATIAL_NX_MAX bounds it. */
#define DP_SPATIAL_NX_MAX (2 * (2 * DP_MAX_DOF) + 13)

int32_t dp_spatial_create(const dp_spatial_params_t *p, dp_spatial_t **out);
void dp_spatial_destroy(dp_spatial_t *pl);
void dp_spatial_reset(dp_spatial_t *pl);
int32_t dp_spatial_step(dp_spatial_t *pl, const double tau[DP_NARMS][DP_MAX_DOF], double dt);
void dp_spatial_measure(dp_spatial_t *pl, dp_meas_t *m);
void dp_spatial_truth(const dp_spatial_t *pl, dp_truth_t *gt);
/** The current state vector (layout above) and its length. */
int32_t dp_spatial_state(const dp_spatial_t *pl, double *x);
/** Replace the state (the quaternion is normalised); DP_ERR_NONFINITE if x is not finite. */
int32_t dp_spatial_set_state(dp_spatial_t *pl, const double *x);
/** Hold the torques tau at the current state and time, without a step (the next dp_spatial_step replaces
 *  them): the measurement and the truth are then of the chain under them. For a start in which the robot
 *  already holds the box (spatial_run.holding_torques); DP_ERR_NONFINITE if tau is not finite. */
int32_t dp_spatial_hold(dp_spatial_t *pl, const double tau[DP_NARMS][DP_MAX_DOF]);

/**
 * The dynamics at any state, for tests: the joints' accelerations qdd (n_a then n_b), the box's
 * [a_o; wd_o] (world) in acc_o, and the constraint wrenches lambda[12] (arm a [f; n], then arm b: the
 * wrench the box exerts on each end-effector, world axes, at its origin), with the Baumgarte terms of
 * `baumgarte_omega` (0 gives the pure acceleration-level constraint). Does not change the state.
 */
int32_t dp_spatial_evaluate(const dp_spatial_t *pl, double t, const double *x,
                            const double tau[DP_NARMS][DP_MAX_DOF], double *qdd, double acc_o[6],
                            double lambda[12]);

#ifdef __cplusplus
}
#endif
#endif
