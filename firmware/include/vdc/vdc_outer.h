/**
 * @file vdc_outer.h
 * @brief Outer loop: adaptive variable impedance, Eqs. (30)-(33), bound (64)-(66).
 *
 * One translational direction n (unit, world axes, pointing from the object
 * into the environment). F [N] is the contact force magnitude the environment
 * exerts on the object along -n (>= 0 in contact), F_d its setpoint.
 * The offset e = Delta X_o [m] is taken *against* n: the modified object
 * reference is X_o,r = X_o,d - e n. Then
 *   H_o edd + D_o(t) ed + K_o (e + psi) = F - F_d                         (30)
 *   psi(t) = psi(t - dt) + alpha (F_d(t - dt) - F(t - dt)) / K_o            (31)
 *   d(t) = d0 - (d0 - 1) exp(-beta |F(t) - F(t - dt)|)                     (32)
 *   D_o(t) = 2 d(t) sqrt(K_o H_o)                                         (33)
 * Too much force -> e grows -> the reference backs off. At rest F = F_d.
 * Switches: dyn_damping = 0 gives d = 1 (algorithm 2); adapt_psi = 0 holds
 * psi = 0 (algorithm 3).
 *
 * Stability (Routh on (63)): init rejects alpha unless
 *   0 < alpha < 2 dt sqrt(K_o H_o) (K_o + K_env) / ((H_o + 2 dt sqrt(K_o H_o)) K_env)    (66)
 * with dt = dt_nominal and K_env = env_stiffness_max (the stiffest environment
 * the controller must handle; 0 means unbounded, giving the K_env -> inf limit
 * 2 dt sqrt(K_o H_o) / (H_o + 2 dt sqrt(K_o H_o))).
 */
#ifndef VDC_OUTER_H
#define VDC_OUTER_H

#include "vdc_config.h"
#include "vdc_status.h"

typedef struct {
    vdc_real H;                 /**< H_o [kg], > 0 */
    vdc_real K;                 /**< K_o [N/m], > 0 */
    vdc_real alpha;             /**< update gain [-], in (0, bound) */
    vdc_real beta;              /**< [1/N], >= 0 */
    vdc_real d0;                /**< >= 1 */
    vdc_real dt_nominal;        /**< sampling time used in (66) [s], > 0 */
    vdc_real env_stiffness_max; /**< K_env used in (66) [N/m], >= 0 (0 = unbounded) */
    vdc_real e_max;             /**< clamp of |e| [m], > 0 */
    vdc_real psi_max;           /**< clamp of |psi| [m], > 0 */
    vdc_real release_rate;      /**< in free motion psi relaxes to 0 at this rate and d = 1 [1/s], >= 0 (0 = the paper: never) */
    vdc_real free_threshold;    /**< free motion: F_d <= 0 and F < free_threshold [N], >= 0 */
    vdc_real d_tau;             /**< time constant of a first-order low-pass on d(t) (32) [s], in [0, 10]; 0 = the paper: none */
    uint8_t adapt_psi;          /**< 0: psi = 0 (algorithm 3) */
    uint8_t dyn_damping;        /**< 0: d = 1 (algorithm 2) */
} vdc_outer_params_t;

typedef struct {
    vdc_real e, e_dot, e_ddot;  /**< Delta X_o and derivatives [m, m/s, m/s^2] */
    vdc_real psi;               /**< adaptive position [m] */
    vdc_real d;                 /**< damping ratio factor d(t) [-] */
    vdc_real D;                 /**< D_o(t) [N s/m] */
    vdc_real F_prev, Fd_prev;   /**< last sample [N] */
    uint32_t have_prev;
    uint32_t clamped;
    uint32_t initialised;
} vdc_outer_state_t;

/** The right-hand side of (66) for these parameters. */
vdc_real vdc_outer_alpha_bound(const vdc_outer_params_t *p);
/** Validates, including alpha against (66); on VDC_ERR_ALPHA_BOUND, *bound (if not NULL) holds the bound. */
vdc_status_t vdc_outer_init(const vdc_outer_params_t *p, vdc_outer_state_t *s, vdc_real *bound);
void vdc_outer_reset(const vdc_outer_params_t *p, vdc_outer_state_t *s);
vdc_status_t vdc_outer_step(const vdc_outer_params_t *p, vdc_outer_state_t *s, vdc_real F, vdc_real F_d, vdc_real dt);

#endif
