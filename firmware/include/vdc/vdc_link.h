/**
 * @file vdc_link.h
 * @brief VDC link dynamics: the paper's algorithm "VDC", lines 1-14, Eq. (13).
 *
 * Forward recursion (link frame i sits on joint i, z = joint axis):
 *   ^iV_i     = ^iT_{i-1} ^{i-1}V_{i-1}     + e_z qd_i                      (line 5)
 *   ^iV_{i,r} = ^iT_{i-1} ^{i-1}V_{i-1,r}   + e_z qd_{r,i}                  (line 6)
 *   ^iVd_{i,r}= ^iTd_{i-1} ^{i-1}V_{i-1,r} + ^iT_{i-1} ^{i-1}Vd_{i-1,r} + e_z qdd_{r,i}  (line 7)
 * with ^iT_{i-1} = [R^T, -R^T S(p); 0, R^T], (R, p) = pose of frame i in
 * frame i-1, and ^iTd_{i-1} = -qd_i diag(S(e_z), S(e_z)) ^iT_{i-1}.
 * Gravity enters as a fictitious base acceleration ^0Vd_{0,r} = [-R_base^T g; 0].
 *
 * Backward recursion:
 *   ^iF*_{i,r} = Y_{i,r} theta_hat_i + K_Di (^iV_{i,r} - ^iV_i)              (line 10)
 *   d/dt theta_hat_i = P_i Y_{i,r}^T (^iV_{i,r} - ^iV_i), projected to bounds (line 11)
 *   ^iF_{i,r} = ^{i+1}T_i^T ^{i+1}F_{i+1,r} + ^iF*_{i,r}                       (line 12)
 *   tau_i^link = e_z^T ^iF_{i,r}                                              (line 13)
 * ^{n+1}F_{n+1,r} is the wrench the end-effector exerts on the environment
 * (the paper's line 3 sets it to zero; the cycle may feed it forward).
 *
 * Regressor: Y theta = M Vd_r + C(w) V_r with the body-frame mass matrix
 *   M = [m I, -S(h); S(h), I_O],  h = m c,  I_O = inertia about the frame origin,
 * and the skew-symmetric Coriolis matrix (so (35)-(43) hold)
 *   C(w) = [m S(w), -S(w) S(h); S(h) S(w), -S(I_O w)].
 * With V_r = V it is exactly the Newton-Euler equation of the link.
 * Spatial form: 6-D twists, theta = [m, h_x, h_y, h_z, Ixx, Iyy, Izz, Ixy, Ixz, Iyz].
 * Planar form: 3-D twists (v_x, v_y, w_z), theta = [m, h_x, h_y, Izz]
 * (the only combinations that planar motion can tell apart).
 * Units: m [kg], h [kg m], I [kg m^2]; V [m/s, rad/s]; F [N, N m]; tau [N m].
 */
#ifndef VDC_LINK_H
#define VDC_LINK_H

#include "vdc_config.h"
#include "vdc_status.h"
#include "vdc_kin.h"

typedef enum { VDC_FORM_PLANAR = 0, VDC_FORM_SPATIAL = 1 } vdc_form_t;

typedef struct {
    uint8_t form;                                  /**< vdc_form_t */
    uint8_t adapt;                                 /**< 1: line 11 active; 0: theta_hat held (algorithm 4) */
    vdc_real gravity[3];                           /**< world gravity [m/s^2], e.g. (0, -9.8, 0) */
    vdc_real KD[VDC_MAX_DOF][VDC_TWIST_DIM];       /**< diagonal K_Di [N s/m | N m s/rad]; planar uses entries 0, 1, 5 */
    vdc_real P[VDC_MAX_DOF][VDC_LINK_NP_MAX];      /**< diagonal adaptation gain P_i (>= 0) */
    vdc_real theta0[VDC_MAX_DOF][VDC_LINK_NP_MAX]; /**< initial estimate */
    vdc_real theta_min[VDC_MAX_DOF][VDC_LINK_NP_MAX];
    vdc_real theta_max[VDC_MAX_DOF][VDC_LINK_NP_MAX];
} vdc_link_params_t;

typedef struct {
    vdc_real theta[VDC_MAX_DOF][VDC_LINK_NP_MAX]; /**< theta_hat */
    vdc_real V[VDC_MAX_DOF][VDC_TWIST_DIM];       /**< ^iV_i (planar: [vx, vy, 0, 0, 0, wz]) */
    vdc_real Vr[VDC_MAX_DOF][VDC_TWIST_DIM];      /**< ^iV_{i,r} */
    vdc_real Vrd[VDC_MAX_DOF][VDC_TWIST_DIM];     /**< ^iVd_{i,r} */
    vdc_real Fr[VDC_MAX_DOF][VDC_TWIST_DIM];      /**< ^iF_{i,r} */
    uint32_t clamped;                             /**< 1 if a parameter sat on a bound in the last step */
    uint32_t initialised;
} vdc_link_state_t;

/** Number of parameters per link for a form (4 or 10). */
int vdc_link_nparam(uint8_t form);

/** Validate (planar form requires a planar arm and in-plane gravity) and reset. */
vdc_status_t vdc_link_init(const vdc_link_params_t *p, const vdc_arm_params_t *arm, vdc_link_state_t *s);
/** theta_hat <- theta0. */
void vdc_link_reset(const vdc_link_params_t *p, const vdc_arm_params_t *arm, vdc_link_state_t *s);

/**
 * One control step.
 * @param ks    kinematics of the arm at the measured q (vdc_kin_step)
 * @param qd    measured joint velocities [rad/s]
 * @param qd_r  required joint velocities [rad/s]
 * @param qdd_r required joint accelerations [rad/s^2]
 * @param F_tip wrench exerted by the end-effector, world axes, at the end-effector origin [N, N m] (NULL = 0)
 * @param dt    step for the adaptation law [s]
 * @param tau   n link torques tau^link [N m]
 */
vdc_status_t vdc_link_step(const vdc_link_params_t *p, const vdc_arm_params_t *arm, const vdc_kin_state_t *ks,
                           const vdc_real *qd, const vdc_real *qd_r, const vdc_real *qdd_r,
                           const vdc_real *F_tip, vdc_real dt, vdc_link_state_t *s, vdc_real *tau);
/** vdc_link_step without its checks, for a caller that has made them (vdc_ctrl_step: p, arm, s its own and
 *  initialised, dt finite and >= 0). */
void vdc_link_update(const vdc_link_params_t *p, const vdc_arm_params_t *arm, const vdc_kin_state_t *ks,
                     const vdc_real *qd, const vdc_real *qd_r, const vdc_real *qdd_r,
                     const vdc_real *F_tip, vdc_real dt, vdc_link_state_t *s, vdc_real *tau);

#if VDC_SPATIAL
/** Spatial regressor Y (6 x 10, row-major) of M Vd_r + C(w) V_r (not in the planar preset). */
void vdc_link_regressor_spatial(const vdc_real Vrd[6], const vdc_real Vr[6], const vdc_real w[3], vdc_real Y[60]);
#endif
/** Planar regressor Y (3 x 4, row-major) on (v_x, v_y, w_z). */
void vdc_link_regressor_planar(const vdc_real Vrd[3], const vdc_real Vr[3], vdc_real w, vdc_real Y[12]);

#endif
