/**
 * @file vdc_kin.h
 * @brief Kinematics of a serial arm of revolute joints, Eqs. (1)-(9), (26)-(27).
 *
 * Arm model (a parameter table, one row per joint, as a URDF chain whose
 * joints all turn about their local z axis):
 *   ^{i-1}T_i = Trans(joint_p[i]) Rot(joint_R[i]) RotZ(q_i),   frame 0 = arm base
 *   ^{0}T_{base} = (base_p, base_R) in the world frame W
 *   ^{n}T_{e}    = (tool_p, tool_R): end-effector (wrist sensor) frame
 * Units: positions [m], angles [rad], velocities [m/s], [rad/s].
 *
 * Twists and wrenches are ordered [linear; angular] = [v_x v_y v_z w_x w_y w_z]
 * (the paper's e_z6 = [0 0 0 0 0 1]). The geometric Jacobian J (6 x n) maps
 * qdot to the end-effector twist at the end-effector origin, in world axes.
 *
 * Task space: `task_rows` selects m of the 6 twist rows. Planar arms in the
 * world x-y plane use {0, 1, 5} = (x, y, theta_z); spatial arms use all six.
 */
#ifndef VDC_KIN_H
#define VDC_KIN_H

#include "vdc_config.h"
#include "vdc_status.h"

typedef struct {
    uint8_t n_dof;                          /**< number of joints, 1..VDC_MAX_DOF */
    uint8_t m;                              /**< task dimension, 1..6, m <= n_dof */
    uint8_t task_rows[VDC_TASK_MAX];        /**< selected twist rows, strictly increasing, each 0..5 */
    vdc_real base_p[3];                     /**< arm base origin in world [m] */
    vdc_real base_R[9];                     /**< world <- base rotation (row-major) */
    vdc_real joint_p[VDC_MAX_DOF][3];       /**< origin of joint i frame in frame i-1 [m] */
    vdc_real joint_R[VDC_MAX_DOF][9];       /**< fixed rotation frame i-1 -> joint i (before q_i) */
    vdc_real tool_p[3];                     /**< end-effector origin in the last link frame [m] */
    vdc_real tool_R[9];                     /**< last link -> end-effector rotation */
    vdc_real q_min[VDC_MAX_DOF];            /**< joint position range accepted as input [rad] */
    vdc_real q_max[VDC_MAX_DOF];
    vdc_real w_min;                         /**< manipulability sqrt(det(J J^T)) below which DLS is used [m^k] */
    vdc_real lambda_max;                    /**< DLS damping at w = 0 (Nakamura-Hanafusa schedule) */
    vdc_real posture_gain;                  /**< redundant arm (m < n_dof): null-space posture gain k_0 [1/s]; 0 = off */
    vdc_real q_posture[VDC_MAX_DOF];        /**< the posture the null-space term draws the joints toward [rad] */
} vdc_arm_params_t;

typedef struct {
    vdc_real R[VDC_MAX_DOF][9];       /**< world rotation of link frame i (after q_i) */
    vdc_real p[VDC_MAX_DOF][3];       /**< world origin of link frame i [m] */
    vdc_real R_rel[VDC_MAX_DOF][9];   /**< ^{i-1}R_i including q_i (used by the VDC recursion) */
    vdc_real pe[3];                   /**< end-effector origin, world [m] */
    vdc_real Re[9];                   /**< end-effector rotation, world */
    vdc_real J[VDC_TWIST_DIM][VDC_MAX_DOF];    /**< geometric Jacobian, world axes, at pe */
    vdc_real Jdot[VDC_TWIST_DIM][VDC_MAX_DOF]; /**< its time derivative */
    vdc_real ve[VDC_TWIST_DIM];       /**< end-effector twist J qdot [m/s, rad/s] */
    vdc_real w;                       /**< manipulability sqrt(det(J_t J_t^T)) of the task rows */
#if VDC_SPATIAL
    vdc_real L[VDC_TASK_MAX * VDC_TASK_MAX]; /**< a redundant arm (m < n_dof): Cholesky factor of J_t J_t^T from
                                                  vdc_kin_step's manipulability, reused by the solves */
    uint8_t L_ok;                     /**< 1: L is the factor of this state's J_t J_t^T */
#endif
} vdc_kin_state_t;

/** Validate an arm table (dimensions, finite values, rotations, task rows, ranges). */
vdc_status_t vdc_kin_init(const vdc_arm_params_t *p);

/** Forward kinematics, J and Jdot at (q, qd). Stateless: no dt. */
void vdc_kin_step(const vdc_arm_params_t *p, const vdc_real *q, const vdc_real *qd, vdc_kin_state_t *s);

/** 1 when the arm moves in the world x-y plane with the task rows {0, 1, 5}: base and tool rotations
 *  about z, identity joint rotations, no z offsets. vdc_kin_step_planar then applies. */
int vdc_kin_is_planar(const vdc_arm_params_t *p);

/** Every output of the state to its rest value: rotations identity, the rest zero. */
void vdc_kin_reset(vdc_kin_state_t *s);

/** vdc_kin_step for a planar arm (vdc_kin_is_planar): the frame angles as sums, phi_i = phi_{i-1} + q_i
 *  (one sin/cos pair per joint, the angle-sum identities, no 3 x 3 products); the same outputs. It writes
 *  only the entries planar motion changes: the others (rows 2-4 of J, Jdot and ve, the columns past
 *  n_dof, the rotations' z entries) must be vdc_kin_reset's, as vdc_ctrl_reset leaves them. */
void vdc_kin_step_planar(const vdc_arm_params_t *p, const vdc_real *q, const vdc_real *qd, vdc_kin_state_t *s);

/**
 * Task-space inversion of (26)-(27): qd = J_t^{-1} x for the m task rows.
 * Exact (LU) when w >= w_min and m == n; J_t^T (J_t J_t^T)^{-1} x when m < n;
 * damped least squares J_t^T (J_t J_t^T + lambda^2 I)^{-1} x with
 * lambda^2 = lambda_max^2 (1 - (w / w_min)^2) when w < w_min.
 * @param x      m task-space values (in task_rows order)
 * @param qd     n joint-space output
 * @param used_dls set to 1 when DLS was used (may be NULL)
 * @return VDC_OK, or VDC_ERR_SINGULAR if even the damped system fails.
 */
vdc_status_t vdc_kin_solve(const vdc_arm_params_t *p, const vdc_kin_state_t *s, const vdc_real *x,
                           vdc_real *qd, int *used_dls);

/** vdc_kin_solve for two right-hand sides, (26) and (27) of one cycle: the square 3 x 3 case away from the
 *  singularity (w >= w_min) by the cofactors of J_t, computed once; every other case as vdc_kin_solve. */
vdc_status_t vdc_kin_solve2(const vdc_arm_params_t *p, const vdc_kin_state_t *s, const vdc_real *x1, vdc_real *qd1,
                            const vdc_real *x2, vdc_real *qd2, int *used_dls);

/** vdc_kin_solve2 for an arm on the planar path (vdc_kin_is_planar: task rows x, y, theta_z, whose theta_z row of
 *  J is all ones): the 3-joint case with the products by those ones left out (the same bits), every other case
 *  vdc_kin_solve2. used_dls must not be NULL. */
vdc_status_t vdc_kin_solve2_planar(const vdc_arm_params_t *p, const vdc_kin_state_t *s, const vdc_real *x1,
                                   vdc_real *qd1, const vdc_real *x2, vdc_real *qd2, int *used_dls);

/** tau = J_t^T f for a task-space wrench f[m] (world axes, at the end-effector). */
void vdc_kin_jt_mul(const vdc_arm_params_t *p, const vdc_kin_state_t *s, const vdc_real *f, vdc_real *tau);

/**
 * Object Jacobian J_o,k of Eqs. (7)-(8) restricted to the task rows/columns:
 *   J_o,k = [I, -S(R_obj r_k); 0, I]   (6 x 6 before selection)
 * @param R_obj world rotation of the object
 * @param r_k   grasp point of arm k in the object frame [m] (Eq. (1): P_k = P_c + R_obj r_k)
 * @param Jo    m x m output, row-major
 */
void vdc_object_jacobian(const uint8_t *rows, uint8_t m, const vdc_real R_obj[9], const vdc_real r_k[3],
                         vdc_real *Jo);

#endif
