#include "app_msgs.h"

#include <string.h>

/* STATE's floats into the law's scalar: a conversion from float, which a fixed-point image on a core with no FPU
 * does not have (it takes its state from CAN frames' integers, can_rx.c) */
#if !defined(VDC_REAL_Q) || VDC_QREAL_HOST
void app_state_from_msg(const dualarm_plant_state_t *msg, app_state_t *s)
{
    int k, i;
    memset(s, 0, sizeof(*s));
    s->utime = msg->utime;
    s->cycle = msg->cycle;
    s->n_dof = msg->n_dof;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            s->m.q[k][i] = (vdc_real)msg->q[k][i];
            s->m.qd[k][i] = (vdc_real)msg->qd[k][i];
        }
        for (i = 0; i < VDC_TWIST_DIM; ++i) {
            s->m.wrench[k][i] = (vdc_real)msg->wrench[k][i];
        }
    }
    s->m.f_contact = (vdc_real)msg->f_contact;
    s->applied_cycle = msg->applied_cycle;
    s->tau_known = (msg->applied_cycle != -1) ? 1 : 0;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            s->tau_applied[k][i] = (vdc_real)msg->tau_applied[k][i];
        }
    }
}
#endif

void app_cmd_to_msg(const app_cmd_t *c, dualarm_command_t *msg)
{
    int k, i;
    memset(msg, 0, sizeof(*msg));
    msg->utime = c->utime;
    msg->cycle = c->cycle;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            msg->tau[k][i] = (float)c->tau[k][i];
        }
    }
    msg->status = c->status;
    msg->flags = c->flags;
    msg->bad_index = c->bad_index;
}

#define CP(dst, src, n)                       \
    do {                                      \
        int j_;                               \
        for (j_ = 0; j_ < (n); ++j_) {        \
            (dst)[j_] = (float)(src)[j_];     \
        }                                     \
    } while (0)

/* the build's dimensions (its preset, vdc_config.h) against the message's (7 joints, 6 rows, 10 link parameters):
 * a planar3 build fills the leading part of each, the rest stays 0 */
#define MSG_ND ((VDC_MAX_DOF < 7) ? VDC_MAX_DOF : 7)
#define MSG_NT ((VDC_TASK_MAX < 6) ? VDC_TASK_MAX : 6)
#define MSG_NP ((VDC_LINK_NP_MAX < 10) ? VDC_LINK_NP_MAX : 10)

void app_diag_to_msg(const app_t *a, int64_t cycle, dualarm_diagnostics_t *msg)
{
    const vdc_diag_t *d = &a->diag;
    int k, i;
    memset(msg, 0, sizeof(*msg));
    msg->utime = cycle * a->dt_us;
    msg->cycle = cycle;
    msg->t = (float)d->t;
    msg->q_sat = (int32_t)d->q_sat;
    CP(msg->x_obj, d->x_obj, 3);
    CP(msg->x_obj_d, d->x_obj_d, 3);
    CP(msg->x_obj_r, d->x_obj_r, 3);
    for (k = 0; k < VDC_NARMS; ++k) {
        CP(msg->f_int[k], d->f_int[k], MSG_NT);
        CP(msg->f_ext[k], d->f_ext[k], MSG_NT);
        CP(msg->f_int_d[k], d->f_int_d[k], MSG_NT);
        CP(msg->inner_e[k], d->inner_e[k], MSG_NT);
        CP(msg->x_err[k], d->x_err[k], MSG_NT);
        CP(msg->qd_r[k], d->qd_r[k], MSG_ND);
        CP(msg->qdd_r[k], d->qdd_r[k], MSG_ND);
        CP(msg->tau_link[k], d->tau_link[k], MSG_ND);
        CP(msg->tau_joint[k], d->tau_joint[k], MSG_ND);
        CP(msg->tau_f[k], d->tau_f[k], MSG_ND);
        for (i = 0; i < MSG_ND; ++i) {
            CP(msg->theta_link[k][i], d->theta_link[k][i], MSG_NP);
            CP(msg->theta_joint[k][i], d->theta_joint[k][i], 4);
        }
        msg->manipulability[k] = (float)d->manipulability[k];
    }
    msg->f_env = (float)d->f_env;
    msg->f_env_d = (float)d->f_env_d;
    msg->psi = (float)d->psi;
    msg->d = (float)d->d;
    msg->D_o = (float)d->D_o;
    msg->dx_o = (float)d->dx_o;
    msg->cycle_ns = a->link.cycle_ns;
    msg->fresh = (int8_t)d->fresh;
}

void app_link_to_msg(const app_t *a, dualarm_link_status_t *msg)
{
    const app_link_t *l = &a->link;
    memset(msg, 0, sizeof(*msg));
    msg->utime = app_now_us();
    msg->cycle = l->last_cycle;
    msg->state = l->mode;
    msg->rx_ok = l->rx_ok;
    msg->rx_bad_decode = l->rx_bad_decode;
    msg->rx_bad_dof = l->rx_bad_dof;
    msg->rx_stale = l->rx_stale;
    msg->rx_bad_frame = l->rx_bad_frame;
    msg->ctrl_faults = l->ctrl_faults;
    msg->timeouts = l->timeouts;
    msg->restarts = l->restarts;
    msg->rx_superseded = l->rx_superseded;
    msg->bursts = l->bursts;
    msg->held_commands = l->held_commands;
    msg->gaps = (int64_t)a->c.gaps;
    msg->gap_lost_max = (int64_t)a->c.gap_lost_max;
    msg->last_status = l->last_status;
    msg->cycle_ns = l->cycle_ns;
    msg->cycle_ns_max = l->cycle_ns_max;
}
