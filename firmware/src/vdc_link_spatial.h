/* vdc_link_update for a spatial link form (internal; vdc_link_spatial.c). */
#ifndef VDC_LINK_SPATIAL_H
#define VDC_LINK_SPATIAL_H

#include "vdc/vdc_link.h"

#if VDC_SPATIAL
void vdc_link_update_spatial(const vdc_link_params_t *p, const vdc_arm_params_t *arm, const vdc_kin_state_t *ks,
                             const vdc_real *qd, const vdc_real *qd_r, const vdc_real *qdd_r,
                             const vdc_real *F_tip, vdc_real dt, vdc_link_state_t *s, vdc_real *tau);
#endif

#endif
