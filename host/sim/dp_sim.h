/**
 * @file dp_sim.h
 * @brief The closed loop in one process: the plant and the controller
 *        library stepped in lockstep, every cycle logged as LCM events.
 *
 * Cycle k (t_k = k dt):
 *   1. the plant's sensors are read at t_k (noise drawn from the seeded generator)
 *   2. vdc_ctrl_step() computes the torques (timed: cycle_ns)
 *   3. plant_state_t, command_t, setpoint_t, diagnostics_t and ground_truth_t
 *      of cycle k are logged with utime = t_k [us]
 *   4. the plant integrates [t_k, t_k + dt] with the torques held
 * A run is deterministic for a given plant seed: no clock enters the loop.
 * Built twice: libdp_sim_f (float controller) and libdp_sim_d (double).
 */
#ifndef DP_SIM_H
#define DP_SIM_H
#include <stdint.h>

#include "dp_plant.h"
#ifdef __cplusplus
extern "C" {
#endif

/**
 * One cycle's values that the metrics read (dualarm_vdc/metrics.py: series), recorded in memory for a run
 * without a log (the batch runner). Each has the type of the log message field it mirrors and is
 * converted from the same source with the same cast, so the metrics of a recorded run equal those of its log.
 */
typedef struct {
    int64_t cycle;
    double t;                  /**< TRUTH.t [s] */
    double f_contact;          /**< TRUTH.f_contact [N] */
    double obj_p[2];           /**< TRUTH.obj_p (x, y) [m] */
    double tau_dis[2][3];      /**< TRUTH.tau_disturbance, the first 3 joints [N m] */
    double violation;          /**< TRUTH.constraint_violation [m] */
    float f_env_d;             /**< SETPOINT.f_env_d [N] */
    float p_d[2];              /**< SETPOINT.p (x, y) [m] */
    float f_int[2][6];         /**< DIAG.f_int */
    float f_int_d[2][6];       /**< DIAG.f_int_d */
    float psi, d;              /**< DIAG.psi [m], DIAG.d */
    int64_t cycle_ns;          /**< DIAG.cycle_ns */
    float tau[2][3];           /**< COMMAND.tau, the first 3 joints [N m] */
    int32_t status;            /**< COMMAND.status */
    uint32_t q_sat;            /**< DIAG.q_sat: the fixed-point build's saturated operations since init */
} dp_sim_sample_t;

#define DP_SIM_WATCH_BINS 128   /**< the range watch's magnitude bins per scalar (dp_sim_opts_t.watch_hist) */

typedef struct {
    double dt;                 /**< control period [s] */
    const char *log_path;      /**< LCM log file to write, NULL = none */
    const char *channel_prefix;/**< e.g. "DUALARM_" -> DUALARM_STATE, DUALARM_COMMAND, ... (NULL = "DUALARM_") */
    dp_sim_sample_t *samples;  /**< caller-owned: cycle k's values go to samples[k] while k < samples_cap (NULL = none) */
    int64_t samples_cap;
    /** The range watch (NULL = none): after every cycle, the scalars at watch_idx[r][0 .. watch_n[r] - 1] of
     *  region r, viewed as an array of the controller's scalar (0: its state vdc_ctrl_t, the learnt state and
     *  the cycle's intermediates in its work area; 1: the cycle's vdc_output_t; 2: its vdc_diag_t), in that
     *  order, update the caller's watch_min and watch_max and count the value's binary magnitude in
     *  watch_hist[j * DP_SIM_WATCH_BINS + b]: b = floor(log2 |v|) + 64, clamped to 1 .. 127, and 0 for v = 0;
     *  watch_nonfinite counts the NaN and infinite values seen. watch_dhist (NULL = none) counts, the same way,
     *  the magnitude of each region-0 scalar's change from the cycle before (from the second cycle on). */
    const int32_t *watch_idx[3];
    int32_t watch_n[3];
    double *watch_min, *watch_max;
    int64_t *watch_hist;
    int64_t *watch_dhist;
    int64_t *watch_nonfinite;
} dp_sim_opts_t;

typedef struct {
    int64_t cycles;            /**< cycles run */
    int64_t faults;            /**< cycles whose controller status was not VDC_OK */
    int32_t last_status;       /**< last controller status */
    int32_t plant_status;      /**< last plant status (DP_OK unless the plant failed) */
    int64_t cycle_ns_median, cycle_ns_max;   /**< controller cycle, wall clock [ns] */
    int64_t plant_ns_median, plant_ns_max;   /**< one plant step (one control period) [ns] */
    uint64_t log_events, log_bytes, log_errors;
    double max_violation_pos;  /**< largest constraint violation seen [m] */
    double max_abs_tau;        /**< largest commanded torque [N m] */
} dp_sim_stats_t;

typedef struct dp_sim dp_sim_t;

/** Size of the vdc_ctrl_params_t this library was built with (float or double). */
uint32_t dp_sim_ctrl_params_size(void);
/** The controller's scalar size (4 or 8). */
uint32_t dp_sim_real_size(void);
/**
 * ctrl_params: a vdc_ctrl_params_t of this library's scalar (checked by size).
 * Returns DP_OK, a dp_status_t, or (ctrl init failure) -1000 + vdc_status_t.
 */
int32_t dp_sim_create(const dp_plant_params_t *plant, const void *ctrl_params, uint32_t ctrl_params_size,
                      const dp_sim_opts_t *opts, dp_sim_t **out);
/** Run n cycles; returns the number run (fewer if the plant failed). */
int64_t dp_sim_run(dp_sim_t *s, int64_t n);
void dp_sim_stats(const dp_sim_t *s, dp_sim_stats_t *st);
/** Flush and close the log. */
void dp_sim_destroy(dp_sim_t *s);

#ifdef __cplusplus
}
#endif
#endif
