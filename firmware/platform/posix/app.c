/* The controller's core, portable: no I/O, no clock but app_clock_ns() of the
 * platform (app_posix.c on a PC; the target's timer in a board's image). */
#include "app.h"

#include <string.h>

static int64_t now_ns(void)
{
    return app_clock_ns();
}

int64_t app_now_us(void)
{
    return app_clock_ns() / 1000;
}

/* no output of the law is known to the plant (a new process, or a plant that started a new run) */
static void forget_outputs(app_t *a)
{
    int k;
    for (k = 0; k < APP_HIST; ++k) {
        a->hist[k].cycle = -1;
    }
    a->held.cycle = -1;
}

int app_init_params(app_t *a, const vdc_ctrl_params_t *p, app_seconds_t dt)
{
    vdc_real bound = 0;
    vdc_status_t st;
    memset(a, 0, sizeof(*a));
    a->p = *p;
    st = vdc_ctrl_init(&a->p, &a->c, &bound);
    a->init_status = (int32_t)st;
    a->init_bound = bound;
    if (st != VDC_OK) {
        return -1; /* the reason: init_status, c.param_error / param_lo / param_hi, init_bound */
    }
#ifdef VDC_REAL_Q
    if (!(dt > VDC_R(0.0) && dt <= a->p.dt_max)) {
#else
    if (!(dt > 0.0 && dt <= (double)a->p.dt_max)) {
#endif
        a->init_status = (int32_t)VDC_ERR_DT;
        return -1;
    }
    a->dt = (vdc_real)dt;
#ifdef VDC_REAL_Q
    a->dt_us = (int64_t)(dt * 1000000 + VDC_R(0.5));
#else
    a->dt_us = (int64_t)(dt * 1e6 + 0.5);
#endif
    a->link.mode = APP_WAITING;
    a->link.last_cycle = -1;
    a->link.takeover_cycle = -1;
    forget_outputs(a);
    return 0;
}

int app_on_state(app_t *a, const app_state_t *s, app_cmd_t *out)
{
    int k, i;
    int64_t t0;
    vdc_output_t o;
    vdc_status_t st;
    if (s->n_dof != (int32_t)a->p.arm[0].n_dof) {
        a->link.rx_bad_dof++;
        return 0;
    }
    /* a cycle counter no plant can reach (negative, or beyond 2^62 us of run time): a forged or broken message
     * (found by fuzz_lcm_state: the clock t_k = k dt overflowed) */
    if (s->cycle < 0 || s->cycle > ((int64_t)1 << 62) / (a->dt_us > 0 ? a->dt_us : 1)) {
        a->link.rx_bad_decode++;
        return 0;
    }
    if (a->link.last_cycle >= 0 && s->cycle == a->link.last_cycle && a->link.mode == APP_RUNNING) {
        /* a resend of the state we answered: answer again (cycle 0 too: a plant that starts over after its
         * first cycle is where it was, so the law need not start over) */
        a->link.rx_stale++;
        *out = a->last_cmd;
        return 2;
    }
    if (a->link.last_cycle >= 0 && s->cycle <= a->link.last_cycle) {
        if (s->cycle == 0) {
            /* the plant started a new run: start over (estimates, integrators, clock) */
            vdc_ctrl_reset(&a->p, &a->c);
            forget_outputs(a);
            a->link.restarts++;
        } else {
            a->link.rx_stale++; /* repeated or reordered */
            return 0;
        }
    }
    /* the controller's clock follows the plant's cycle counter: t_k = k dt, as in the in-process
     * loop, and right again after a gap or a restart; a jump tells the law that periods were lost */
    if (a->link.last_cycle < 0 && s->cycle > 0 && s->applied_cycle != -1 && s->tau_known == 0) {
        /* the first state this controller sees, from a plant that runs and applies a command this controller did
         * not send, and without that command's torque (a CAN set carries it only when the plant holds one, or in
         * a resend): no answer yet. The plant holds its command meanwhile and says so in the next state (or
         * sends this one again), with the torque; the law starts from it (vdc_ctrl_takeover) */
        a->link.rx_wait_applied++;
        return 0;
    }
    vdc_ctrl_sync(&a->p, &a->c, (uint64_t)(s->cycle * a->dt_us), a->dt);
    if (a->link.last_cycle < 0 && s->cycle > 0 && s->tau_known != 0 && s->applied_cycle != -1) {
        /* the first state this controller runs, from a plant that ran before it and holds the command of a
         * controller before this one: the law starts from that torque (vdc_ctrl_takeover); an age CAN can only
         * give as "16 or more" is not known (-1 in takeover_held) */
        const int64_t held = (s->applied_cycle == APP_APPLIED_OLDER || s->applied_cycle >= s->cycle)
                                 ? -1 : s->cycle - 1 - s->applied_cycle;
        vdc_ctrl_takeover(&a->p, &a->c, (const vdc_real(*)[VDC_MAX_DOF])s->tau_applied,
                          held < 0 ? VDC_HELD_UNKNOWN : (uint32_t)(held > 0x7FFFFFFF ? 0x7FFFFFFF : held));
        a->link.takeovers++;
        a->link.takeover_cycle = s->cycle;
        a->link.takeover_held = held;
    }
    /* the plant applied an older command than our last one (that one came late): the law starts from what was
     * applied, through the same blend as after a gap (vdc_ctrl_applied) */
    {
        int64_t ap = s->applied_cycle;
        if (ap >= 0 && a->held.cycle >= 0 && ap > a->held.cycle) {
            a->held.cycle = -1; /* the plant applies a newer command than the one it held: that hold is over */
        }
        if (ap == APP_APPLIED_OLDER) {
            /* a plant that can say only "16 or more cycles old" (CAN) holds the newest command it had by then: the
             * one it was found holding, while that hold lasts; else this controller's last, if that is as old (a
             * gap: the law blends from its own last output) */
            if (a->held.cycle >= 0 && a->held.cycle <= s->cycle - 16) {
                ap = a->held.cycle;
            } else if (a->link.last_cycle >= 0 && a->link.last_cycle <= s->cycle - 16) {
                ap = a->link.last_cycle;
            }
        }
        if (a->link.last_cycle >= 0 && ((ap >= 0 && ap < s->cycle && ap < a->link.last_cycle) || ap == APP_APPLIED_OLDER)) {
            if (ap >= 0 && a->held.cycle != ap && a->hist[ap % APP_HIST].cycle == ap) {
                a->held = a->hist[ap % APP_HIST];
            }
            if (ap >= 0 && a->held.cycle == ap) {
                vdc_ctrl_applied(&a->p, &a->c, (const vdc_real(*)[VDC_MAX_DOF])a->held.tau, (uint32_t)(s->cycle - 1 - ap));
                a->link.held_commands++;
            } else if (s->tau_known != 0) {
                /* not in this controller's history (older, or another controller's): the torque the plant says it
                 * holds, for the periods it says (CAN's "16 or more": 15) */
                vdc_ctrl_applied(&a->p, &a->c, (const vdc_real(*)[VDC_MAX_DOF])s->tau_applied,
                                 (uint32_t)(ap >= 0 ? s->cycle - 1 - ap : 15));
                a->link.held_commands++;
            }
        }
    }
    t0 = now_ns();
    st = vdc_ctrl_step(&a->p, &a->c, &s->m, NULL, a->dt, &o, &a->diag);
    a->link.cycle_ns = now_ns() - t0;
    if (a->link.cycle_ns > a->link.cycle_ns_max) {
        a->link.cycle_ns_max = a->link.cycle_ns;
    }
    if (st != VDC_OK) {
        a->link.ctrl_faults++;
    }
    if (a->persist_hook != NULL && vdc_persist_due(&a->c, (int32_t)st, a->persist_last_us, a->persist_period_us)) {
        static vdc_persist_slot_t slot; /* a safe point: the store's writer thread takes a copy */
        vdc_persist_capture(&a->p, &a->c, ++a->persist_seq, &slot);
        a->persist_hook(a->persist_ctx, &slot);
        a->persist_last_us = a->c.t_us;
        a->persist_offered++;
    }
    a->link.rx_ok++;
    a->link.last_cycle = s->cycle;
    a->link.last_status = (int32_t)st;
    a->link.mode = APP_RUNNING;
    out->utime = app_now_us();
    out->cycle = s->cycle;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            out->tau[k][i] = o.tau[k][i];
            a->tau_last[k][i] = o.tau[k][i];
        }
    }
    out->status = o.status;
    out->flags = (int32_t)o.flags;
    out->bad_index = o.bad_index;
    a->last_cmd = *out;
    a->hist[s->cycle % APP_HIST].cycle = s->cycle;
    memcpy(a->hist[s->cycle % APP_HIST].tau, o.tau, sizeof o.tau);
    return 1;
}

void app_offer(app_t *a, const app_state_t *s)
{
    /* the newest wins: a later cycle, or a cycle 0 (the plant started over) */
    if (a->has_pending && !(s->cycle > a->pending.cycle || s->cycle == 0)) {
        a->link.rx_stale++; /* a repeat of the pending state, or an older one after it: repeated or reordered */
        return;
    }
    if (a->has_pending) {
        if (a->link.last_cycle >= 0 && a->pending.cycle <= a->link.last_cycle && a->pending.cycle != 0) {
            a->link.rx_stale++; /* older than the last one run: rejected as stale, as it would have been */
        } else {
            a->link.rx_superseded++;
        }
    }
    a->pending = *s;
    a->has_pending = 1;
}

void app_arrived(app_t *a)
{
    if (a->arrivals < INT32_MAX) {
        a->arrivals++;
    }
}

int app_run_pending(app_t *a, app_cmd_t *out)
{
    const int32_t arrived = a->arrivals;
    a->arrivals = 0;
    if (!a->has_pending) {
        return 0;
    }
    a->has_pending = 0;
    if (arrived > APP_BURST_MAX) {
        /* a queue, not a live link: the newest of it may be old too; wait for a state that comes alone */
        a->link.bursts++;
        a->link.rx_superseded++;
        return 0;
    }
    return app_on_state(a, &a->pending, out);
}

/* a torque step that zeroes any torque at once (APP_TIMEOUT_ZERO): beyond every torque limit, inside the
 * fixed-point format */
#ifdef VDC_REAL_Q
#define APP_STEP_ALL VDC_R(1e9)
#else
#define APP_STEP_ALL ((vdc_real)1e30)
#endif

void app_on_timeout(app_t *a, app_seconds_t elapsed_s, app_cmd_t *out)
{
    int k, i;
    const vdc_real step = (a->timeout_stop == APP_TIMEOUT_HOLD) ? (vdc_real)0
                          : (a->timeout_stop == APP_TIMEOUT_ZERO) ? APP_STEP_ALL
                                                                  : a->p.safe_ramp_rate * (vdc_real)elapsed_s;
    if (a->link.mode != APP_SAFE) {
        a->link.timeouts++;
    }
    a->link.mode = APP_SAFE;
    a->link.last_status = APP_ERR_TIMEOUT;
    out->utime = app_now_us();
    out->cycle = a->link.last_cycle;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            vdc_real t = a->tau_last[k][i];
            t = (t > step) ? t - step : ((t < -step) ? t + step : (vdc_real)0);
            a->tau_last[k][i] = t;
            out->tau[k][i] = t;
        }
    }
    /* the control law's own ramp continues from here when data returns */
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            a->c.tau_prev[k][i] = a->tau_last[k][i];
        }
    }
    out->status = APP_ERR_TIMEOUT;
    out->flags = (int32_t)VDC_FLAG_SAFE_STATE;
    out->bad_index = -1;
}

int app_check_timeout(app_t *a, int64_t now_us, int64_t last_valid_us, int64_t *last_timeout_us, int timeout_ms,
                      app_cmd_t *out)
{
    const int64_t period = (int64_t)timeout_ms * 1000;
    app_seconds_t elapsed;
    int64_t elapsed_us;
    if (a->link.mode == APP_WAITING || now_us - last_valid_us < period || now_us - *last_timeout_us < period) {
        return 0;
    }
    elapsed_us = now_us - (*last_timeout_us > last_valid_us ? *last_timeout_us : last_valid_us);
#ifdef VDC_REAL_Q
    elapsed = (vdc_real)elapsed_us / 1000000; /* beyond 2^31 us (36 min) saturated: any ramp is done by then */
#else
    elapsed = (double)elapsed_us * 1e-6;
#endif
    app_on_timeout(a, elapsed, out);
    *last_timeout_us = now_us;
    return 1;
}
