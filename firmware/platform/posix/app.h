/**
 * @file app.h
 * @brief The controller as a POSIX process: the same control library, a thin
 *        platform layer (this folder) and a transport (LCM or CAN).
 *
 * The core (app.c) never trusts what it receives. A transport decodes bytes
 * into an app_state_t and counts what it cannot decode; the core then
 * rejects stale or repeated cycle counters and a wrong n_dof, runs the
 * control cycle (which rejects NaN and out-of-range fields itself and answers
 * with its safe output), times it, and hands an app_cmd_t back to the
 * transport. When no valid state arrives for timeout_ms, the core enters its
 * safe state: it holds the last torque (or ramps it to zero at the
 * controller's safe_ramp_rate, or zeroes it: --timeout-stop), status
 * APP_ERR_TIMEOUT is sent every timeout period, and the link status says so;
 * the first valid state afterwards resumes the control law, which knows the
 * gap (vdc_ctrl_sync) and takes a controlled stop if it was too long.
 */
#ifndef VDC_APP_H
#define VDC_APP_H
#include <stdint.h>

#include "vdc/vdc.h"

#define APP_ERR_TIMEOUT (-100)     /**< status of the commands sent in the safe state */
/** The most cycles one wake-up of a live link brings (a state, and up to three more after a late wake-up).
 *  More is a queue that built up while the controller or the link was away (a stopped process, a full
 *  buffer): its newest state need not be the plant's present one (a full buffer keeps the oldest), so
 *  none of it runs; the next state that comes alone does, through the law's gap handling. */
#define APP_BURST_MAX 4

/** A duration in seconds at the core's interface (the control period): a double in the float and double builds;
 *  in the fixed-point build the law's own scalar, so that an image on a core with no FPU computes no floating
 *  point. APP_SECONDS(x): the constant x [s] in it. */
#ifdef VDC_REAL_Q
typedef vdc_real app_seconds_t;
#define APP_SECONDS(x) VDC_R(x)
#else
typedef double app_seconds_t;
#define APP_SECONDS(x) (x)
#endif

typedef enum { APP_RUNNING = 0, APP_SAFE = 1, APP_WAITING = 2 } app_mode_t;

/** What the watchdog sends while no state comes (--timeout-stop). */
typedef enum {
    APP_TIMEOUT_HOLD = 0, /**< the last torque, as a drive holds a missed command (default): the plant holds it anyway
                               if the commands are lost too, so the law's resync starts from the right torque */
    APP_TIMEOUT_RAMP = 1, /**< ramp to zero at safe_ramp_rate (the arms sink with their load) */
    APP_TIMEOUT_ZERO = 2  /**< zero at once (a drive with brakes) */
} app_timeout_stop_t;

typedef struct {
    int64_t utime;
    int64_t cycle;
    int64_t applied_cycle;    /**< whose command the plant applied over the last period (-1: not known;
                                   APP_APPLIED_OLDER: one of cycle - 16 or older, CAN's AppliedAge at its top) */
    int32_t n_dof;
    int32_t tau_known;        /**< 1: tau_applied is the torque the plant applied over the last period (its drive's
                                   readback: LCM's tau_applied, CAN's TAU frames); 0: the transport did not carry it */
    vdc_real tau_applied[VDC_NARMS][VDC_MAX_DOF]; /**< [N m] the command of applied_cycle, as the plant holds it */
    vdc_meas_t m;
} app_state_t;

#define APP_APPLIED_OLDER (-2)

/** The law's last outputs, by cycle: what a plant that held a late command applied (app_on_state). */
#define APP_HIST 16

typedef struct {
    int64_t utime;
    int64_t cycle;
    vdc_real tau[VDC_NARMS][VDC_MAX_DOF];
    int32_t status, flags, bad_index;
} app_cmd_t;

typedef struct {
    int64_t rx_ok, rx_bad_decode, rx_bad_dof, rx_stale, rx_bad_frame, ctrl_faults, timeouts, restarts;
    int64_t rx_superseded;    /**< valid states not run because a newer one came in the same wake-up */
    int64_t bursts;           /**< wake-ups with more than APP_BURST_MAX cycles: passed over whole (app_run_pending) */
    int64_t held_commands;    /**< states saying the plant applied an older command than the last one sent (it came late) */
    int64_t takeovers;        /**< first states of this process from a plant that ran before it (vdc_ctrl_takeover) */
    int64_t rx_wait_applied;  /**< first states not run: the plant applied a command, but the state lacks its torque */
    int64_t takeover_cycle;   /**< the cycle of the last takeover (-1: none) */
    int64_t takeover_held;    /**< ... the periods the plant had held its command by then */
    int64_t last_cycle;
    int32_t mode, last_status;
    int64_t cycle_ns, cycle_ns_max;
} app_link_t;

typedef struct {
    vdc_ctrl_params_t p;
    vdc_ctrl_t c;
    vdc_diag_t diag;
    app_link_t link;
    vdc_real dt;              /**< control period [s] */
    int32_t init_status;      /**< app_init_params: vdc_status_t of the refusal (VDC_ERR_DT: dt outside (0, dt_max]) */
    vdc_real init_bound;      /**< ... the bound of (66) on VDC_ERR_ALPHA_BOUND */
    int timeout_stop;         /**< app_timeout_stop_t */
    int64_t dt_us;
    vdc_real tau_last[VDC_NARMS][VDC_MAX_DOF];
    app_cmd_t last_cmd;       /**< the answer to last_cycle, sent again if that state repeats */
    struct {
        int64_t cycle;        /**< -1: empty */
        vdc_real tau[VDC_NARMS][VDC_MAX_DOF];
    } hist[APP_HIST],         /**< the law's outputs of the last APP_HIST cycles, at cycle % APP_HIST */
      held;                   /**< the command the plant said it holds (found in hist), for as long as it holds it */
    app_state_t pending;      /**< the newest state of this wake-up (app_offer), not yet run */
    /* persistent state (--persist): at a safe point, at most every persist_period_us, the slot is handed to the store */
    void (*persist_hook)(void *ctx, const vdc_persist_slot_t *s);
    void *persist_ctx;
    uint64_t persist_period_us, persist_last_us;
    uint32_t persist_seq;     /**< the last sequence number stored */
    int64_t persist_offered;
    int has_pending;
    int32_t arrivals;         /**< cycles that arrived in this wake-up (app_arrived), reset by app_run_pending */
} app_t;

/** Read a parameter file written by the host (header + vdc_ctrl_params_t), init the controller. 0 or -1 (message on stderr). */
int app_init(app_t *a, const char *params_path, double dt);
/** Initialise from parameters in memory (tests, fuzzing, a board). 0, or -1 with the reason in
 *  init_status (and c.param_error / param_lo / param_hi, init_bound). Prints nothing. */
int app_init_params(app_t *a, const vdc_ctrl_params_t *p, app_seconds_t dt);
/**
 * One received state. Returns 1 if the control law ran and *out is the new
 * command; 2 if the state repeats the last accepted cycle (a resend: *out is
 * the same answer again, the law does not run twice); 0 if it was rejected
 * (wrong n_dof, or older than the last accepted cycle).
 */
int app_on_state(app_t *a, const app_state_t *s, app_cmd_t *out);
/**
 * The transports drain what has arrived before they run the law: each decoded state of one
 * wake-up is offered, and only the newest runs (app_run_pending). After a stall a burst of
 * queued states is therefore one cycle on the newest state, not a quick replay of stale ones
 * (a replay would wind the integrators on states already out of date). The ones
 * passed over are counted in rx_superseded.
 */
void app_offer(app_t *a, const app_state_t *s);
/** A transport saw one cycle arrive in this wake-up (LCM: a state message; CAN: the SYNC frame of bus a). */
void app_arrived(app_t *a);
/** Run the pending state, if any: app_on_state's return, 0 if none was pending. A wake-up that brought
 *  more than APP_BURST_MAX cycles runs nothing (counted in bursts, its states in rx_superseded). */
int app_run_pending(app_t *a, app_cmd_t *out);
/** No valid state for the timeout: advance the safe ramp by elapsed_s, produce the safe command. */
void app_on_timeout(app_t *a, app_seconds_t elapsed_s, app_cmd_t *out);
/**
 * The input-stream watchdog of both links: when no valid state has come for
 * timeout_ms (and again every timeout_ms after that), produce the safe
 * command (app_on_timeout) and return 1; otherwise 0. *last_timeout_us is
 * the link's memory of the last safe command.
 */
int app_check_timeout(app_t *a, int64_t now_us, int64_t last_valid_us, int64_t *last_timeout_us, int timeout_ms,
                      app_cmd_t *out);
int64_t app_now_us(void);
/** The platform's monotonic clock [ns] (app_posix.c: CLOCK_MONOTONIC; a board: its cycle timer). */
int64_t app_clock_ns(void);

#endif
