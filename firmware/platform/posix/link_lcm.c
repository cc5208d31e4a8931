/* LCM transport: lcm-gen's C types (no pub/sub code in them) and liblcm.
 * The states come in on --lcm-url; commands, diagnostics and link status go
 * out on --lcm-url-out when it names another group (by default the same
 * one). Two groups spare each process the multicast loopback of its own
 * messages: with one group every process receives everything it publishes. */
#include <lcm/lcm.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "app_msgs.h"
#include "app_link.h"

typedef struct {
    app_t *a;
    lcm_t *lcm;
    lcm_t *out; /* publishing: lcm, or a second group */
    char ch_cmd[64], ch_diag[64], ch_link[64];
    int64_t last_valid_us;
    uint8_t buf[8192];
} lcm_ctx_t;

static void publish_cmd(lcm_ctx_t *x, const app_cmd_t *c, int with_diag)
{
    dualarm_command_t cm;
    dualarm_link_status_t ls;
    int n;
    app_cmd_to_msg(c, &cm);
    n = dualarm_command_t_encode(x->buf, 0, (int)sizeof x->buf, &cm);
    if (n > 0) lcm_publish(x->out, x->ch_cmd, x->buf, (unsigned)n);
    if (with_diag) {
        static dualarm_diagnostics_t dm;
        app_diag_to_msg(x->a, c->cycle, &dm);
        n = dualarm_diagnostics_t_encode(x->buf, 0, (int)sizeof x->buf, &dm);
        if (n > 0) lcm_publish(x->out, x->ch_diag, x->buf, (unsigned)n);
    }
    app_link_to_msg(x->a, &ls);
    ls.utime = c->cycle * x->a->dt_us;
    n = dualarm_link_status_t_encode(x->buf, 0, (int)sizeof x->buf, &ls);
    if (n > 0) lcm_publish(x->out, x->ch_link, x->buf, (unsigned)n);
}

static void on_state(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    lcm_ctx_t *x = (lcm_ctx_t *)user;
    dualarm_plant_state_t msg;
    app_state_t s;
    app_cmd_t c;
    (void)channel;
    /* wrong fingerprint, truncated or over-long data: decode fails or does not consume everything */
    if (dualarm_plant_state_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) != (int)rbuf->data_size) {
        x->a->link.rx_bad_decode++;
        return;
    }
    app_state_from_msg(&msg, &s);
    switch (app_on_state(x->a, &s, &c)) {
    case 1:
        x->last_valid_us = app_now_us();
        publish_cmd(x, &c, 1);
        break;
    case 2:
        x->last_valid_us = app_now_us();
        publish_cmd(x, &c, 0);
        break;
    default:
        break;
    }
}

int link_lcm_run(app_t *a, const link_opts_t *o, volatile sig_atomic_t *stop)
{
    static lcm_ctx_t x;
    char ch_state[64];
    int64_t start_us, last_timeout_us = 0;
    memset(&x, 0, sizeof x);
    x.a = a;
    x.lcm = lcm_create(o->lcm_url);
    if (x.lcm == NULL) {
        fprintf(stderr, "vdc_ctrl_app: cannot open LCM at %s\n", o->lcm_url);
        return 1;
    }
    x.out = x.lcm;
    if (o->lcm_url_out != NULL && strcmp(o->lcm_url_out, o->lcm_url) != 0) {
        x.out = lcm_create(o->lcm_url_out);
        if (x.out == NULL) {
            fprintf(stderr, "vdc_ctrl_app: cannot open LCM at %s\n", o->lcm_url_out);
            lcm_destroy(x.lcm);
            return 1;
        }
    }
    snprintf(ch_state, sizeof ch_state, "%sSTATE", o->prefix);
    snprintf(x.ch_cmd, sizeof x.ch_cmd, "%sCOMMAND", o->prefix);
    snprintf(x.ch_diag, sizeof x.ch_diag, "%sDIAG", o->prefix);
    snprintf(x.ch_link, sizeof x.ch_link, "%sLINK", o->prefix);
    lcm_subscribe(x.lcm, ch_state, on_state, &x);
    start_us = app_now_us();
    x.last_valid_us = start_us;
    while (!*stop) {
        const int r = lcm_handle_timeout(x.lcm, o->timeout_ms);
        const int64_t now = app_now_us();
        if (r < 0) {
            if (*stop) {
                break; /* interrupted by SIGTERM / SIGINT */
            }
            fprintf(stderr, "vdc_ctrl_app: lcm_handle_timeout failed; retrying\n");
            continue;
        }
        {
            app_cmd_t c;
            if (app_check_timeout(a, now, x.last_valid_us, &last_timeout_us, o->timeout_ms, &c)) {
                publish_cmd(&x, &c, 0);
            }
        }
        if (o->idle_exit_s > 0.0 && (double)(now - x.last_valid_us) * 1e-6 > o->idle_exit_s) {
            break;
        }
    }
    if (x.out != x.lcm) lcm_destroy(x.out);
    lcm_destroy(x.lcm);
    return 0;
}
