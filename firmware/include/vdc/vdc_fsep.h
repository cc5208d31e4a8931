/**
 * @file vdc_fsep.h
 * @brief Force separation, Eqs. (16)-(19).
 *
 * F = [F_a; F_b] (2m) are the wrenches the two end-effectors exert on the
 * object, at the grasp points, in world axes [N, N m]; J_o = [J_o,a; J_o,b]
 * (2m x m) from vdc_object_jacobian(). Then
 *   F_E = (J_o^T)^+ J_o^T F = J_o (J_o^T J_o)^{-1} J_o^T F        (18)
 *   F_I = F - F_E  (in the null space of J_o^T)                    (19)
 * J_o^T J_o = J_o,a^T J_o,a + J_o,b^T J_o,b is SPD (it is >= 2 I on the
 * translational block), so the Cholesky solve cannot fail for finite input.
 */
#ifndef VDC_FSEP_H
#define VDC_FSEP_H

#include "vdc_config.h"
#include "vdc_status.h"

/** Stateless. m = task dimension (1..6); Joa, Job are m x m; F, FE, FI are 2m. */
vdc_status_t vdc_fsep_step(uint8_t m, const vdc_real *Joa, const vdc_real *Job, const vdc_real *F, vdc_real *FE,
                           vdc_real *FI);

/** The same for two planar grasps (task rows x, y, theta_z: m = 3), in closed form: the object Jacobians
 *  J_o,k = [1 0 -y_k; 0 1 x_k; 0 0 1] of the grasp offsets (x_k, y_k) = R_obj r_k (world), and
 *  (J_o^T J_o)^{-1} by elimination (its Schur complement is >= 2, so it never fails).
 *  F, FE, FI are 6: (f_x, f_y, m_z) of arm a, then of arm b. */
vdc_status_t vdc_fsep_planar(const vdc_real R_obj[9], const vdc_real r_a[3], const vdc_real r_b[3], const vdc_real *F,
                             vdc_real *FE, vdc_real *FI);

#endif
