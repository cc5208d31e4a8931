/**
 * @file vdc_kf.h
 * @brief Kalman filter for force/torque channels (section 5: +-0.5 N after filtering).
 *
 * One independent 2-state filter per channel, x = [f, f_dot], with a
 * white-noise model on the force rate's derivative of spectral density q:
 *   x_k = [1 dt; 0 1] x_{k-1} + w,  Q = q [dt^3/3, dt^2/2; dt^2/2, dt]
 *   z_k = f_k + v,                  R = r
 * Units: f [N | N m], q [N^2/s^3 | (N m)^2/s^3], r [N^2 | (N m)^2].
 * The first sample initialises f (f_dot = 0). Its covariance P starts at diag(r, p0_rate) (section 5), or,
 * with dt_steady > 0, at the filter's steady state for the period dt_steady (the fixed point of the
 * recursion, by doubling: vdc_kf_reset). The first start's gain on f is then about 0.5 and falls to its
 * steady value (0.03 for section 5's q and r) over some 1,000 samples; the steady start has that gain
 * from the first sample on. Through the rigid grasps of two arms, a loop that feeds the filtered internal
 * force back within a cycle (the inner impedance, the PI) has its gain multiplied by the filter's, and
 * the first start's can make it unstable for the first cycles (docs/spatial.md).
 */
#ifndef VDC_KF_H
#define VDC_KF_H

#include "vdc_config.h"
#include "vdc_status.h"

/** The bound of the steady-state covariance's doubling steps per channel (vdc_kf_reset, dt_steady > 0). */
#define VDC_KF_SDA_ITER 40

typedef struct {
    uint8_t n_ch;                 /**< 1..VDC_KF_MAX_CH */
    vdc_real q[VDC_KF_MAX_CH];    /**< > 0 */
    vdc_real r[VDC_KF_MAX_CH];    /**< > 0 */
    vdc_real p0_rate;             /**< initial variance of f_dot, > 0 */
    vdc_real dt_steady;           /**< [s] in [0, 1]: 0 = P starts at diag(r, p0_rate); > 0: at the steady state of this period */
    vdc_real gate;                /**< innovation gate [standard deviations of the innovation]: 0 = off (the paper); > 0: after
                                       VDC_KF_GATE_WARMUP samples, a sample with y^2 > gate^2 S is not taken (the channel only
                                       predicts); the gate then stays open until a sample lies within it again: one sample
                                       beyond the gate is a spike, more in a row are a change of the force, followed */
} vdc_kf_params_t;

/** The samples after the first before the gate applies: the start's own transient is no spike. */
#define VDC_KF_GATE_WARMUP 100u

typedef struct {
    vdc_real x[VDC_KF_MAX_CH][2];
    vdc_real P[VDC_KF_MAX_CH][3]; /**< P00, P01, P11 */
    uint32_t started;             /**< samples taken since the reset (saturating) */
    uint32_t initialised;
    uint32_t gated;               /**< samples the gate did not take since the reset */
    uint8_t rejected[VDC_KF_MAX_CH]; /**< 1: the gate is open (a sample beyond it was not taken; the next ones are
                                          taken until one lies within it) */
    uint8_t warm_start;           /**< 1: the first sample is of a force already under way (a start on a running plant:
                                       vdc_ctrl_takeover), not of a run starting from rest: the rate starts at 0 with
                                       variance 0 (P01 = P11 = 0, not p0_rate), so the first samples' noise is averaged,
                                       not taken as a force rate; 0 after the reset */
} vdc_kf_state_t;

vdc_status_t vdc_kf_init(const vdc_kf_params_t *p, vdc_kf_state_t *s);
/** The state before the first sample; with p->dt_steady > 0 (and p's ranges checked: vdc_kf_init) P is set to
 *  the steady-state covariance (at most VDC_KF_SDA_ITER doubling steps per channel, no allocation). */
void vdc_kf_reset(const vdc_kf_params_t *p, vdc_kf_state_t *s);
/** Filter z[n_ch] over dt [s] into out[n_ch] (out may alias z). */
vdc_status_t vdc_kf_step(const vdc_kf_params_t *p, vdc_kf_state_t *s, const vdc_real *z, vdc_real dt, vdc_real *out);
/** vdc_kf_step's filter without its checks, for a caller that has made them (vdc_ctrl_step: p and s its own
 *  and initialised, dt finite and >= 0, z[0..n_ch) finite). */
void vdc_kf_update(const vdc_kf_params_t *p, vdc_kf_state_t *s, const vdc_real *z, vdc_real dt, vdc_real *out);

#endif
