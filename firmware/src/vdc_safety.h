/* Private to the library: the safety monitor's pieces that vdc_ctrl_step calls
 * (vdc_safety.c). Public types and parameters are in vdc/vdc_ctrl.h. */
#ifndef VDC_SAFETY_PRIV_H
#define VDC_SAFETY_PRIV_H
#include "vdc/vdc_ctrl.h"

/* The VDC adaptation on (the parameters' own switches; never for algorithm 4) or frozen (a stop). */
void vdc_safety_set_adapt(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, int on);
/* Everything the monitors and stops keep, back to "nothing seen yet". */
void vdc_safety_state_reset(vdc_ctrl_t *c);

/* Plausibility of this cycle's raw measurements against the last cycle's (stuck channels,
 * encoder rate). z: the raw task rows of both wrists, then the contact force (the filter's input).
 * lost: periods lost before this cycle. Returns the first finding (or VDC_OK). */
vdc_status_t vdc_safety_plausible(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_meas_t *m, const vdc_real *z,
                                  uint32_t lost, int32_t *bad);
/* The wrists' estimate of the contact force, n . (F_a + F_b) + m_o n . (g - a_d) [N], from the
 * filtered task rows F (arm a rows, then arm b rows), and its comparison with the filtered
 * contact force f_env: counts disagreement, latches degraded mode or reports
 * VDC_ERR_SENSOR_CONTACT. *f_used is the contact force the outer loop and the limit should use. */
vdc_status_t vdc_safety_contact(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_real *F, vdc_real f_env,
                                const vdc_real a_d[3], vdc_real *f_used, int32_t *bad);

/* The class of a latched status. */
vdc_fault_class_t vdc_safety_class(vdc_status_t st);
/* Latch a violation: status, bad index, the stop of its class (the more severe one if a stop is
 * already in force). A controlled stop starts from the measured object pose x_obj, R_obj, the
 * outer loop's offset and the force demand of sp. */
void vdc_safety_latch(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, vdc_status_t st, int32_t bad, const vdc_real x_obj[3],
                      const vdc_real R_obj[9], const vdc_setpoint_t *sp);
/* After the latch was cleared (automatically or by vdc_ctrl_safety_reset): leave the stop; a
 * controlled stop starts its return blend, every stop a torque blend (resync). */
void vdc_safety_begin_return(const vdc_ctrl_params_t *p, vdc_ctrl_t *c);
/* The setpoint of a controlled stop (phase 1) or of its return (phase 2) from the task's; ends
 * the return when its blend is complete. */
void vdc_safety_stop_setpoint(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_setpoint_t *task,
                              vdc_setpoint_t *out);

#endif
