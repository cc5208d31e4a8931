/**
 * @file dp_plant.h
 * @brief The host's plant: two serial arms holding one rigid object that is
 *        pushed against a spring environment (C API of the C++ simulator).
 *
 * Model (docs/plant.md):
 *   - each arm: M_k(q) q'' + h_k(q, q') = tau_k - tau_fric(q') + tau_dis(t) + J_k^T lambda_k  (Eq. (10))
 *   - the object: planar rigid body (x, y, phi), M_o a_o = m g + F_env + F_dis(t) - sum_k G_k^T lambda_k
 *   - rigid grasp (assumption 1): 3 constraints per arm, the end-effector
 *     pose equals the object's grasp pose; solved each evaluation from the
 *     KKT system (Schur complement) with Baumgarte stabilisation
 *   - environment (50): F = -K_env delta n while delta = (p_c - p_w).n > 0
 *   - friction (79), time-varying joint torque (80), force on the object (81)
 *   - RK4 with `substeps` sub-steps per control period; torques are held
 *     (zero-order hold) over the period
 *   - sensors: wrist wrenches = -lambda_k (the wrench the end-effector exerts
 *     on the object) plus white noise; contact force plus noise; encoders
 *     quantised to `encoder_counts_per_rev`
 *
 * Units SI. Arm tables follow firmware/include/vdc/vdc_kin.h (joint i turns
 * about its local z; ^{i-1}T_i = Trans(joint_p) Rot(joint_R) RotZ(q_i)).
 * Rotation matrices row-major.
 */
#ifndef DP_PLANT_H
#define DP_PLANT_H
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif

#define DP_MAX_DOF 7
#define DP_NARMS 2

typedef struct {
    int32_t n_dof;                    /**< 1..DP_MAX_DOF */
    double base_p[3], base_R[9];      /**< arm base in the world [m] */
    double joint_p[DP_MAX_DOF][3];    /**< origin of joint i in frame i-1 [m] */
    double joint_R[DP_MAX_DOF][9];
    double mass[DP_MAX_DOF];          /**< [kg], > 0 */
    double com[DP_MAX_DOF][3];        /**< centre of mass in link frame i [m] */
    double inertia_c[DP_MAX_DOF][9];  /**< inertia about the COM, link axes [kg m^2] */
    double tool_p[3], tool_R[9];      /**< end-effector (wrist sensor) frame in the last link frame */
} dp_arm_t;

typedef struct {
    dp_arm_t arm[DP_NARMS];
    double gravity[3];                /**< [m/s^2] */
    /* object: planar rigid body in the world x-y plane */
    double obj_mass;                  /**< [kg], > 0 */
    double obj_izz;                   /**< about its centre [kg m^2], > 0 */
    double grasp_r[DP_NARMS][3];      /**< end-effector origin in the object frame [m] (Eq. (1)) */
    double grasp_R[DP_NARMS][9];      /**< end-effector orientation in the object frame (about z) */
    double contact_point[3];          /**< point of the object that touches the environment, object frame [m] */
    /* initial state; the object's pose follows from arm a's end-effector */
    double q0[DP_NARMS][DP_MAX_DOF];
    /* environment, Eq. (50) */
    int32_t env_enabled;
    double env_stiffness;             /**< K_env [N/m], >= 0 */
    double env_damping;               /**< [N s/m], >= 0 (0 in the paper) */
    double env_point[3];              /**< a point of the surface [m] */
    double env_normal[3];             /**< unit normal pointing into the environment (away from the object) */
    double env_x_min, env_x_max;      /**< extent of the surface along world x [m] */
    /* disturbances */
    double fric_coulomb[DP_NARMS][DP_MAX_DOF];  /**< Eq. (79): 2 N m [N m] */
    double fric_viscous[DP_NARMS][DP_MAX_DOF];  /**< Eq. (79): 5 N m s/rad */
    double fric_eps;                  /**< width of the smooth sign tanh(qd/eps) [rad/s], > 0 */
    double dis_amp[2], dis_omega[2];  /**< Eq. (80): sum_j amp_j sin(omega_j t) on every joint [N m, rad/s] */
    double dis_joint_mask[DP_NARMS][DP_MAX_DOF]; /**< scale of (80) per joint (1 = applied) */
    double f_dis[3];                  /**< Eq. (81): force on the object's centre [N] */
    double f_dis_t0, f_dis_t1;        /**< while t0 <= t < t1 [s] */
    /* sensors */
    double noise_force;               /**< standard deviation of each wrist force row [N] */
    double noise_moment;              /**< of each wrist moment row [N m] */
    double noise_contact;             /**< of the contact force [N] */
    uint64_t seed;
    double encoder_counts_per_rev;    /**< 0 = no quantisation */
    int32_t velocity_from_encoder;    /**< 1: qd = backward difference of encoder positions; 0: true qd */
    /* integrator */
    int32_t substeps;                 /**< RK4 steps per control period, >= 1 */
    double baumgarte_omega;           /**< [1/s]: gamma += -2 w Phi' - w^2 Phi */
} dp_plant_params_t;

typedef struct {                      /**< what the controller receives */
    double t;
    double q[DP_NARMS][DP_MAX_DOF], qd[DP_NARMS][DP_MAX_DOF];
    double wrench[DP_NARMS][6];       /**< [f; n] the end-effector exerts on the object, world axes, at its origin */
    double f_contact;                 /**< contact force plus noise (signed) [N] */
} dp_meas_t;

typedef struct {                      /**< ground truth */
    double t;
    double q[DP_NARMS][DP_MAX_DOF], qd[DP_NARMS][DP_MAX_DOF], qdd[DP_NARMS][DP_MAX_DOF];
    double obj_p[3], obj_R[9], obj_v[3], obj_w[3];
    double wrench[DP_NARMS][6];       /**< true constraint wrenches (= -lambda), as dp_meas_t */
    double f_contact;                 /**< [N] */
    double penetration;               /**< delta [m], > 0 in contact */
    double tau_applied[DP_NARMS][DP_MAX_DOF];     /**< motor torques held over the last period */
    double tau_disturbance[DP_NARMS][DP_MAX_DOF]; /**< -friction (79) + (80) at this state */
    double f_disturbance[3];
    double violation_pos;             /**< max over arms of |p_ee - p_grasp| [m] */
    double violation_rot;             /**< max over arms of |phi_ee - phi_grasp| [rad] */
    double energy;                    /**< kinetic + gravity + spring [J] */
    uint64_t steps;                   /**< control periods integrated */
} dp_truth_t;

typedef enum {
    DP_OK = 0,
    DP_ERR_NULL = -1,
    DP_ERR_DOF = -2,                  /**< n_dof outside 1..DP_MAX_DOF */
    DP_ERR_MASS = -3,                 /**< a mass or inertia not positive / not finite */
    DP_ERR_NOT_PLANAR = -4,           /**< an arm's joint axes are not all along world z */
    DP_ERR_GRASP = -5,                /**< q0 does not satisfy the grasp of arm b (given arm a's) */
    DP_ERR_ENV = -6,                  /**< bad environment (normal not unit, negative stiffness...) */
    DP_ERR_INTEGRATOR = -7,           /**< substeps outside [1, 1000] or baumgarte_omega < 0 */
    DP_ERR_NONFINITE = -8,            /**< a parameter or a torque is NaN/Inf */
    DP_ERR_DT = -9,                   /**< dt not in (0, 1] s */
    DP_ERR_SINGULAR = -10,            /**< the constraint system could not be solved */
    DP_ERR_NOISE = -11                /**< negative noise level or encoder resolution */
} dp_status_t;

typedef struct dp_plant dp_plant_t;

/** Validate p and create a plant at its initial state; *out = NULL on error. */
int32_t dp_plant_create(const dp_plant_params_t *p, dp_plant_t **out);
void dp_plant_destroy(dp_plant_t *pl);
/** Back to the initial state (and the noise generator to its seed). */
void dp_plant_reset(dp_plant_t *pl);
/** Advance one control period dt [s] with motor torques tau held constant. */
int32_t dp_plant_step(dp_plant_t *pl, const double tau[DP_NARMS][DP_MAX_DOF], double dt);
/** Sensor readings at the current time (draws noise: call once per cycle). */
void dp_plant_measure(dp_plant_t *pl, dp_meas_t *m);
/** Ground truth at the current time. */
void dp_plant_truth(const dp_plant_t *pl, dp_truth_t *gt);
const char *dp_status_str(int32_t status);

/**
 * One arm's forward dynamics (no closed chain): qdd = M^-1 (tau - h(q, qd)).
 * For tests against other implementations. Returns DP_OK or an error.
 */
int32_t dp_arm_forward_dynamics(const dp_arm_t *arm, const double gravity[3], const double *q, const double *qd,
                                const double *tau, double *qdd);
/** One arm's inverse dynamics tau = M qdd + h. */
int32_t dp_arm_inverse_dynamics(const dp_arm_t *arm, const double gravity[3], const double *q, const double *qd,
                                const double *qdd, double *tau);
/** One arm's mass matrix (row-major n x n). */
int32_t dp_arm_mass_matrix(const dp_arm_t *arm, const double *q, double *M);

/**
 * The closed chain's dynamics at any state, for tests: z'' and the constraint
 * wrenches lambda[6] at time t, coordinates z and rates zd (each
 * n_a + n_b + 3 long: q_a, q_b, x_o, y_o, phi_o) and motor torques tau.
 * generic = 0: the planar form the plant integrates (planar_arm.hpp);
 * generic = 1: the general 3-D form (arm_dynamics.hpp) it is checked against;
 * generic = 2: the planar form with run-time sizes (the plant compiles the
 * 3-joint case with fixed sizes; the two must be bit for bit equal).
 * Does not change the plant's state. Returns DP_OK or DP_ERR_SINGULAR.
 */
int32_t dp_plant_evaluate(const dp_plant_t *pl, int32_t generic, double t, const double *z, const double *zd,
                          const double tau[DP_NARMS][DP_MAX_DOF], double *zdd, double lambda[6]);

#ifdef __cplusplus
}
#endif
#endif
