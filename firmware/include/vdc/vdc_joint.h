/**
 * @file vdc_joint.h
 * @brief VDC joint dynamics, Eqs. (12), (14), (20)-(22).
 *
 *   Y_r^joint   = [qdd_r, sgn(qd_r), qd_r, 1]                                  (14)
 *   tau*_i      = Y_r^joint theta_hat^joint + k_d,i (qd_r - qd)                (20)
 *   d/dt theta_hat^joint = P^joint Y_r^T (qd_r - qd), projected to bounds      (21)
 *   tau_motor   = tau* + tau^link                                              (22)
 * theta^joint = [B [kg m^2], k_c [N m], k_v [N m s/rad], c [N m]].
 * sgn() is the continuous saturation sat(qd_r / sgn_eps) so the feedforward
 * does not chatter at zero speed.
 */
#ifndef VDC_JOINT_H
#define VDC_JOINT_H

#include "vdc_config.h"
#include "vdc_status.h"

typedef struct {
    uint8_t n_dof;
    uint8_t adapt;                              /**< 1: Eq. (21) active */
    vdc_real kd[VDC_MAX_DOF];                   /**< k_d,i [N m s/rad], >= 0 */
    vdc_real P[VDC_MAX_DOF][VDC_JOINT_NP];      /**< diagonal adaptation gain, >= 0 */
    vdc_real theta0[VDC_MAX_DOF][VDC_JOINT_NP];
    vdc_real theta_min[VDC_MAX_DOF][VDC_JOINT_NP];
    vdc_real theta_max[VDC_MAX_DOF][VDC_JOINT_NP];
    vdc_real sgn_eps;                           /**< [rad/s], > 0 */
} vdc_joint_params_t;

typedef struct {
    vdc_real theta[VDC_MAX_DOF][VDC_JOINT_NP];
    uint32_t clamped;
    uint32_t initialised;
} vdc_joint_state_t;

vdc_status_t vdc_joint_init(const vdc_joint_params_t *p, vdc_joint_state_t *s);
void vdc_joint_reset(const vdc_joint_params_t *p, vdc_joint_state_t *s);
/** tau_star[n] of Eq. (20); adapts by Eq. (21) over dt [s]. */
vdc_status_t vdc_joint_step(const vdc_joint_params_t *p, vdc_joint_state_t *s, const vdc_real *qd,
                            const vdc_real *qd_r, const vdc_real *qdd_r, vdc_real dt, vdc_real *tau_star);
/** vdc_joint_step without its checks, for a caller that has made them (vdc_ctrl_step). */
void vdc_joint_update(const vdc_joint_params_t *p, vdc_joint_state_t *s, const vdc_real *qd,
                      const vdc_real *qd_r, const vdc_real *qdd_r, vdc_real dt, vdc_real *tau_star);

#endif
