/* The controller's side of the parameter path (param_app.h). */
#include "param_app.h"

#include <string.h>

#include "params_file.h"

void param_app_init(param_app_t *pa, app_t *app, app_t *check, vdc_ctrl_params_t *params, app_seconds_t dt)
{
    pa->app = app;
    pa->check = check;
    pa->params = params;
    pa->dt = dt;
    pa->rest_cycles = 0u;
    pa->running = 0;
}

void param_app_note_rest(param_app_t *pa, const app_state_t *s)
{
    int k, i, still = 1;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < (int)pa->app->p.arm[k].n_dof; ++i) {
            still &= (s->m.qd[k][i] <= PAPP_QD_REST && s->m.qd[k][i] >= -PAPP_QD_REST) ? 1 : 0;
        }
    }
    if (!still) {
        pa->rest_cycles = 0u;
    } else if (pa->rest_cycles < PAPP_REST_CYCLES) {
        pa->rest_cycles++;
    }
}

int param_app_stopped_at_rest(const param_app_t *pa)
{
    return (pa->app->last_cmd.flags & (int32_t)PAPP_STOP_FLAGS) != 0 && pa->rest_cycles >= PAPP_REST_CYCLES;
}

int param_app_safe(void *ctx)
{
    const param_app_t *pa = (const param_app_t *)ctx;
    if (!pa->running || pa->app->link.mode == APP_WAITING) {
        return 1;
    }
    return param_app_stopped_at_rest(pa);
}

/* the decimal digits of v at p; the end */
static char *put_dec(char *p, uint32_t v)
{
    char t[10];
    int n = 0;
    do {
        t[n++] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0u);
    while (n > 0) {
        *p++ = t[--n];
    }
    return p;
}

int param_app_apply(void *ctx, const uint8_t *file, uint32_t len, int32_t *detail, char *err, size_t err_len)
{
    static vdc_ctrl_params_t p;
    param_app_t *pa = (param_app_t *)ctx;
    if (params_parse(file, len, &p, sizeof p, VDC_SCALAR_CODE, err, err_len) != 0) {
        return PRX_FILE_REFUSED;
    }
    if (app_init_params(pa->check, &p, pa->dt) != 0) {
        static const char head[] = "the configuration is refused: ";
        char idx[24] = "parameter #";
        const app_t *c = pa->check;
        const char *what = c->c.param_error != NULL ? c->c.param_error : vdc_status_str((vdc_status_t)c->init_status);
        char *o = err;
        size_t k;
        if (c->c.param_error == NULL && c->c.param_index >= 0) {
            /* an image without the names (VDC_NO_PARAM_NAMES): the table's index, which the host names */
            *put_dec(&idx[11], (uint32_t)c->c.param_index) = '\0';
            what = idx;
        }
        for (k = 0u; head[k] != '\0' && o < err + err_len - 1; ++k) {
            *o++ = head[k];
        }
        while (*what != '\0' && o < err + err_len - 1) {
            *o++ = *what++;
        }
        *o = '\0';
        *detail = c->init_status;
        return PRX_CONFIG_REFUSED;
    }
    *pa->params = p;
    (void)app_init_params(pa->app, pa->params, pa->dt); /* as in check: it succeeds */
    pa->rest_cycles = 0u;
    pa->running = 1;
    return 0;
}

int param_app_reply(const prx_reply_t *r, uint32_t id[], uint8_t d[][8], int max)
{
    int n = 0;
    if (max < 1) {
        return 0;
    }
    memset(d[0], 0, 8u);
    d[0][0] = r->code;
    d[0][1] = (uint8_t)((uint32_t)r->detail & 0xFFu);
    d[0][2] = (uint8_t)(((uint32_t)r->detail >> 8) & 0xFFu);
    id[n++] = PRX_ID_ACK;
    if (r->msg != NULL) {
        const size_t len = strlen(r->msg) + 1u; /* with its NUL */
        size_t off;
        for (off = 0u; off < len && n < max; off += 8u) {
            const size_t k = len - off < 8u ? len - off : 8u;
            memset(d[n], 0, 8u);
            memcpy(d[n], r->msg + off, k);
            id[n++] = PRX_ID_MSG;
        }
    }
    return n;
}
