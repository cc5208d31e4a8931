/**
 * @file vdc_inner.h
 * @brief Inner loop: internal-force impedance, Eqs. (23)-(25), integrating the reference.
 *
 * Sign convention (the paper's (23)/(24) disagree in sign; see docs/conventions.md):
 * per arm k and task row j, the reference offset e = X_{e,r} - X_{e,d} obeys
 *     H_d ed_dot + D_d e_dot + K_d e = F_{I,d} - F_I                  (23)
 * where F_I is the internal wrench the end-effector exerts on the object.
 * Squeezing harder than desired (F_I beyond F_I,d along the push direction)
 * moves the reference back. The state is integrated semi-implicitly:
 *     edd = H^-1 (F_Id - F_I - D e_dot - K e); e_dot += dt edd; e += dt e_dot
 * and the block returns X_r = X_d + e, Xd_r = Xd_d + e_dot, Xdd_r = Xdd_d + edd
 * through the offsets (24)-(25). |e| is clamped to e_max (flag reported).
 * Units: e [m | rad], F [N | N m], H [kg | kg m^2], D [N s/m], K [N/m].
 */
#ifndef VDC_INNER_H
#define VDC_INNER_H

#include "vdc_config.h"
#include "vdc_status.h"

typedef struct {
    uint8_t m;                                /**< task rows per arm */
    vdc_real H[VDC_NARMS][VDC_TASK_MAX];      /**< > 0 */
    vdc_real D[VDC_NARMS][VDC_TASK_MAX];      /**< >= 0 */
    vdc_real K[VDC_NARMS][VDC_TASK_MAX];      /**< >= 0 */
    vdc_real e_max[VDC_NARMS][VDC_TASK_MAX];  /**< offset clamp, > 0 [m | rad] */
} vdc_inner_params_t;

typedef struct {
    vdc_real e[VDC_NARMS][VDC_TASK_MAX];
    vdc_real e_dot[VDC_NARMS][VDC_TASK_MAX];
    vdc_real e_ddot[VDC_NARMS][VDC_TASK_MAX];
    uint32_t clamped;
    uint32_t initialised;
} vdc_inner_state_t;

vdc_status_t vdc_inner_init(const vdc_inner_params_t *p, vdc_inner_state_t *s);
void vdc_inner_reset(vdc_inner_state_t *s);
/** FI, FId: [arm][row] internal wrench and its setpoint; dt [s]. Offsets in s. */
vdc_status_t vdc_inner_step(const vdc_inner_params_t *p, vdc_inner_state_t *s, const vdc_real FI[VDC_NARMS][VDC_TASK_MAX],
                            const vdc_real FId[VDC_NARMS][VDC_TASK_MAX], vdc_real dt);
/** vdc_inner_step without its checks, for a caller that has made them (vdc_ctrl_step: p and s its own and
 *  initialised, dt finite and >= 0, the forces finite). FI and FId point to VDC_NARMS rows. */
void vdc_inner_update(const vdc_inner_params_t *p, vdc_inner_state_t *s, const vdc_real (*FI)[VDC_TASK_MAX],
                      const vdc_real (*FId)[VDC_TASK_MAX], vdc_real dt);

#endif
