/**
 * @file vdc_ref.h
 * @brief Reference generators for standalone runs: the cycloidal trajectory
 *        (77) and the contact-force schedule (76).
 *
 * Cycloid between waypoints w_j and w_{j+1} over T_j (tau = t - t_j):
 *   x   = w_j + (w_{j+1} - w_j) / T_j [tau - T_j / (2 pi) sin(2 pi tau / T_j)]
 *   xd  = (w_{j+1} - w_j) / T_j [1 - cos(2 pi tau / T_j)]
 *   xdd = (w_{j+1} - w_j) / T_j (2 pi / T_j) sin(2 pi tau / T_j)
 * (the paper prints sin(2 pi / T_1); we read sin(2 pi t / T_1), see the notes).
 * Before t0 the first waypoint is held, after the last segment the last one.
 * Force schedule: F(t) = value_k for t_k <= t < t_{k+1}; value_0 before t_0. With ramp > 0 each step
 * blends from value_{k-1} to value_k over [t_k, t_k + ramp) along the cycloid's profile,
 *   F = value_{k-1} + (value_k - value_{k-1}) (u - sin(2 pi u) / (2 pi)),  u = (t - t_k) / ramp,
 * so that F and its rate are continuous (0 = the steps of (76)); ramp is at most the shortest interval.
 * Units: t [s], w [m], F [N].
 */
#ifndef VDC_REF_H
#define VDC_REF_H

#include "vdc_config.h"
#include "vdc_status.h"

typedef struct {
    uint8_t n_wp;                             /**< 2..VDC_REF_MAX_WP */
    vdc_real t0;                              /**< start time [s] */
    vdc_real wp[VDC_REF_MAX_WP][VDC_REF_DIM]; /**< waypoints [m] */
    vdc_real T[VDC_REF_MAX_WP - 1];           /**< segment durations [s], > 0 */
} vdc_cycloid_params_t;

typedef struct {
    uint8_t n;                                /**< 1..VDC_REF_MAX_STEPS */
    vdc_real t[VDC_REF_MAX_STEPS];            /**< strictly increasing [s] */
    vdc_real value[VDC_REF_MAX_STEPS];        /**< [N] */
    vdc_real ramp;                            /**< [s] >= 0: each step's blend (0 = steps) */
} vdc_schedule_params_t;

vdc_status_t vdc_cycloid_init(const vdc_cycloid_params_t *p);
/** Position, velocity, acceleration at time t (any of the outputs may be NULL). */
void vdc_cycloid_eval(const vdc_cycloid_params_t *p, vdc_real t, vdc_real x[VDC_REF_DIM], vdc_real xd[VDC_REF_DIM],
                      vdc_real xdd[VDC_REF_DIM]);
vdc_status_t vdc_schedule_init(const vdc_schedule_params_t *p);
vdc_real vdc_schedule_eval(const vdc_schedule_params_t *p, vdc_real t);

#endif
