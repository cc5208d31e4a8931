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
 *
 * Algorithm 5 (env_adapt = 1; ours, docs/algorithm5.md; presets with VDC_ALG5): algorithm 1 with the outer loop
 * scheduled on an online estimate K^ of the environment's stiffness (vdc_outer_observe, before each step):
 *   - the estimate: recursive least squares with forgetting on F = K_env (x_n - x_0) + F_0 in contact
 *     (F > env_f_min while a force is demanded), x_n the object's measured position along n, x_0 where the
 *     contact began; K^ clamped to [env_k_min, env_k_max], K_ref = env_stiffness_max until it has learnt;
 *   - alpha^ = alpha (K_o + K^) K_ref / ((K_o + K_ref) K^): (66) at K^ with the paper's margin at K_ref
 *     (the bound's other factors cancel in the ratio);
 *   - d0^ = max(1, d0 sqrt((K_o + K^) / (K_o + K_ref))): the contact mode's damping ratio at K^ the one at
 *     K_ref;
 *   - psi moves at most env_approach [m/s] while there is no contact (F < free_threshold): the approach's
 *     speed into an unknown surface is bounded;
 *   - F_d reaches (30)-(31) through a rate limit of env_fd_rate [N/s] (0: none): a step of the demand a ramp.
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
#if VDC_ALG5
    vdc_real env_forget;        /**< algorithm 5: time constant of the estimate's forgetting [s], > 0 */
    vdc_real env_f_min;         /**< algorithm 5: contact force above which the estimate learns [N], >= 0 */
    vdc_real env_k_min;         /**< algorithm 5: clamp of K^ [N/m], > 0 */
    vdc_real env_k_max;         /**< algorithm 5: clamp of K^ [N/m], >= env_k_min */
    vdc_real env_approach;      /**< algorithm 5: largest rate of psi without contact [m/s], >= 0 (0: none) */
    vdc_real env_fd_rate;       /**< algorithm 5: rate limit of F_d [N/s], >= 0 (0: none) */
#endif
    uint8_t adapt_psi;          /**< 0: psi = 0 (algorithm 3) */
    uint8_t dyn_damping;        /**< 0: d = 1 (algorithm 2) */
#if VDC_ALG5
    uint8_t env_adapt;          /**< 1: algorithm 5 (set by vdc_ctrl_init from the algorithm switch) */
#endif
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
#if VDC_ALG5
    vdc_real k_hat;             /**< algorithm 5: K^ [N/m] */
    vdc_real alpha_hat;         /**< algorithm 5: the scheduled alpha [-] */
    vdc_real d0_hat;            /**< algorithm 5: the scheduled d0 [-] */
    vdc_real fd_lim;            /**< algorithm 5: the rate-limited F_d [N] */
    vdc_real th[2];             /**< algorithm 5: [K_env in N/mm, F_0 in N] */
    vdc_real P[3];              /**< algorithm 5: the estimate's covariance P00, P01, P11 */
    vdc_real x0;                /**< algorithm 5: x_n where the contact began [m] */
    uint32_t in_contact;        /**< algorithm 5: 1 while x0 holds */
    uint32_t learnt;            /**< algorithm 5: samples the estimate took */
#endif
} vdc_outer_state_t;

/** The right-hand side of (66) for these parameters. */
vdc_real vdc_outer_alpha_bound(const vdc_outer_params_t *p);
/** Validates, including alpha against (66); on VDC_ERR_ALPHA_BOUND, *bound (if not NULL) holds the bound. */
vdc_status_t vdc_outer_init(const vdc_outer_params_t *p, vdc_outer_state_t *s, vdc_real *bound);
void vdc_outer_reset(const vdc_outer_params_t *p, vdc_outer_state_t *s);
vdc_status_t vdc_outer_step(const vdc_outer_params_t *p, vdc_outer_state_t *s, vdc_real F, vdc_real F_d_in, vdc_real dt);
#if VDC_ALG5
/** Algorithm 5: the environment's estimate and the schedules from it (above), before vdc_outer_step of the same
 *  cycle. x_n: the object's measured position along n [m]. The inputs are checked finite by the cycle. */
void vdc_outer_observe(const vdc_outer_params_t *p, vdc_outer_state_t *s, vdc_real F, vdc_real F_d, vdc_real x_n,
                       vdc_real dt);
#endif

#endif
