/**
 * @file param_app.h
 * @brief The controller's side of the parameter path (param_rx.h): when its
 *        law may stop for a new set, how a set is checked and run, and the
 *        reply frames. The same code serves the images (main_pil.c) and the
 *        POSIX controller (link_can.c, --device-key). No I/O.
 *
 * Maintenance is safe (param_app_safe) before any set runs, while the running
 * set has answered no state yet, or with the law's outputs in a stop
 * (PAPP_STOP_FLAGS) and every joint velocity within PAPP_QD_REST for the last
 * PAPP_REST_CYCLES states (param_app_note_rest). A set is initialised in a
 * second controller first (check), so that a refused one leaves the running
 * set as it was; only then is it copied and run.
 */
#ifndef VDC_PARAM_APP_H
#define VDC_PARAM_APP_H
#include <stddef.h>
#include <stdint.h>

#include "app.h"
#include "param_rx.h"

#define PAPP_STOP_FLAGS (VDC_FLAG_CONTROLLED_STOP | VDC_FLAG_SAFE_STATE | VDC_FLAG_SAFETY)
#define PAPP_QD_REST VDC_R(0.01)      /**< [rad/s] a joint at rest */
#define PAPP_REST_CYCLES 200u         /**< consecutive states at rest before maintenance is safe */
#define PAPP_REPLY_FRAMES 21          /**< PARAM_ACK and the PARAM_MSG frames of a reason of up to 159 characters */

typedef struct {
    app_t *app;                 /**< the running controller */
    app_t *check;               /**< a set is initialised here first */
    vdc_ctrl_params_t *params;  /**< the running set (app is initialised from it) */
    app_seconds_t dt;           /**< [s] the control period a set runs at */
    uint32_t rest_cycles;       /**< consecutive states with every joint at rest (saturates at PAPP_REST_CYCLES) */
    int running;                /**< 1: a set runs */
} param_app_t;

void param_app_init(param_app_t *pa, app_t *app, app_t *check, vdc_ctrl_params_t *params, app_seconds_t dt);
/** One state the law takes: counts the states at rest. */
void param_app_note_rest(param_app_t *pa, const app_state_t *s);
/** 1 when the last command was a stop and the arms have been at rest for PAPP_REST_CYCLES states. */
int param_app_stopped_at_rest(const param_app_t *pa);
/** prx_safe_fn (ctx: the param_app_t) */
int param_app_safe(void *ctx);
/** prx_apply_fn (ctx: the param_app_t): the file parsed, initialised in check, then run in app. */
int param_app_apply(void *ctx, const uint8_t *file, uint32_t len, int32_t *detail, char *err, size_t err_len);
/** The frames that answer: PARAM_ACK (Code, Detail), then the reason's text with its NUL in PARAM_MSG frames
 *  of 8 bytes. The number of frames (at most max; a longer reason is cut). */
int param_app_reply(const prx_reply_t *r, uint32_t id[], uint8_t d[][8], int max);
#endif
