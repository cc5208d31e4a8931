/**
 * @file vdc_ifc.h
 * @brief Direct internal-force control, Eq. (28): PI with anti-windup.
 *
 *   u = F_Id + K_Ip (F_Id - F_I) + z,     z = K_Ii * integral(F_Id - F_I) dt
 *   tau_F = J^T u      (applied by the cycle)
 * Anti-windup: the integral term z (already multiplied by K_Ii, so its limit
 * is in [N | N m]) is clamped to +-z_max; integration stops while clamped.
 */
#ifndef VDC_IFC_H
#define VDC_IFC_H

#include "vdc_config.h"
#include "vdc_status.h"

typedef struct {
    uint8_t m;
    vdc_real Kp[VDC_NARMS][VDC_TASK_MAX];    /**< >= 0 [-] */
    vdc_real Ki[VDC_NARMS][VDC_TASK_MAX];    /**< >= 0 [1/s] */
    vdc_real z_max[VDC_NARMS][VDC_TASK_MAX]; /**< > 0 [N | N m] */
} vdc_ifc_params_t;

typedef struct {
    vdc_real z[VDC_NARMS][VDC_TASK_MAX];     /**< integral term [N | N m] */
    vdc_real u[VDC_NARMS][VDC_TASK_MAX];     /**< last output [N | N m] */
    uint32_t clamped;
    uint32_t initialised;
} vdc_ifc_state_t;

vdc_status_t vdc_ifc_init(const vdc_ifc_params_t *p, vdc_ifc_state_t *s);
void vdc_ifc_reset(vdc_ifc_state_t *s);
vdc_status_t vdc_ifc_step(const vdc_ifc_params_t *p, vdc_ifc_state_t *s, const vdc_real FI[VDC_NARMS][VDC_TASK_MAX],
                          const vdc_real FId[VDC_NARMS][VDC_TASK_MAX], vdc_real dt, vdc_real u[VDC_NARMS][VDC_TASK_MAX]);
/** vdc_ifc_step without its checks, for a caller that has made them (vdc_ctrl_step). FI, FId and u point to
 *  VDC_NARMS rows. */
void vdc_ifc_update(const vdc_ifc_params_t *p, vdc_ifc_state_t *s, const vdc_real (*FI)[VDC_TASK_MAX],
                    const vdc_real (*FId)[VDC_TASK_MAX], vdc_real dt, vdc_real (*u)[VDC_TASK_MAX]);

#endif
