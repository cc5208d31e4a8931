/* The A/B store's slot format (vdc_persist.h): capture, check, choose, restore. */
#include "vdc/vdc_persist.h"

#include <stddef.h>
#include <string.h>

#include "vdc_linalg.h"

/* the CRC register over more bytes (no final xor) */
static uint32_t crc_run(uint32_t c0, const void *data, size_t n)
{
    const uint8_t *b = (const uint8_t *)data; /* MISRA 11.5: a CRC reads any object as bytes */
    uint32_t c = c0;
    size_t i;
    int k;
    for (i = 0; i < n; ++i) {
        c ^= b[i];
        for (k = 0; k < 8; ++k) {
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
        }
    }
    return c;
}

uint32_t vdc_crc32(const void *data, uint32_t n)
{
    return crc_run(0xFFFFFFFFu, data, (size_t)n) ^ 0xFFFFFFFFu;
}

uint32_t vdc_persist_config_id(const vdc_ctrl_params_t *p)
{
    uint32_t c = crc_run(0xFFFFFFFFu, &p->algorithm, sizeof p->algorithm);
    c = crc_run(c, p->arm, sizeof p->arm);
    c = crc_run(c, p->link, sizeof p->link);
    c = crc_run(c, p->joint, sizeof p->joint);
    return c ^ 0xFFFFFFFFu;
}

static uint32_t seal(const vdc_persist_slot_t *s)
{
    return vdc_crc32(s, (uint32_t)offsetof(vdc_persist_slot_t, crc));
}

void vdc_persist_capture(const vdc_ctrl_params_t *p, const vdc_ctrl_t *c, uint32_t seq, vdc_persist_slot_t *s)
{
    int k, i, j;
    memset(s, 0, sizeof *s); /* padding too: the CRC covers every byte */
    s->magic = VDC_PERSIST_MAGIC;
    s->version = VDC_PERSIST_VERSION;
    s->size = (uint32_t)sizeof *s;
    s->scalar = VDC_SCALAR_CODE;
    s->config = vdc_persist_config_id(p);
    s->seq = seq;
    s->t_us = c->t_us;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            for (j = 0; j < VDC_LINK_NP_MAX; ++j) {
                s->theta_link[k][i][j] = c->link[k].theta[i][j];
            }
            for (j = 0; j < VDC_JOINT_NP; ++j) {
                s->theta_joint[k][i][j] = c->joint[k].theta[i][j];
            }
        }
        for (j = 0; j < VDC_TASK_MAX; ++j) {
            s->ifc_z[k][j] = c->ifc.z[k][j];
        }
    }
    s->psi = c->outer.psi;
    s->outer_e = c->outer.e;
    s->crc = seal(s);
}

static int inside(vdc_real v, vdc_real lo, vdc_real hi)
{
    return vdc_isfinite(v) && v >= lo && v <= hi;
}

vdc_status_t vdc_persist_check(const vdc_ctrl_params_t *p, const vdc_persist_slot_t *s)
{
    int k, i, j;
    if (p == NULL || s == NULL) {
        return VDC_ERR_NULL;
    }
    if (s->magic != VDC_PERSIST_MAGIC || s->version != VDC_PERSIST_VERSION || s->size != (uint32_t)sizeof *s ||
        s->scalar != VDC_SCALAR_CODE) {
        return VDC_ERR_PERSIST_HEADER;
    }
    if (seal(s) != s->crc) {
        return VDC_ERR_PERSIST_CRC;
    }
    if (s->config != vdc_persist_config_id(p)) {
        return VDC_ERR_PERSIST_CONFIG;
    }
    for (k = 0; k < VDC_NARMS; ++k) {
        const int np = vdc_link_nparam(p->link[k].form);
        for (i = 0; i < (int)p->arm[k].n_dof; ++i) {
            for (j = 0; j < np; ++j) {
                if (!inside(s->theta_link[k][i][j], p->link[k].theta_min[i][j], p->link[k].theta_max[i][j])) {
                    return VDC_ERR_PERSIST_RANGE;
                }
            }
            for (j = 0; j < VDC_JOINT_NP; ++j) {
                if (!inside(s->theta_joint[k][i][j], p->joint[k].theta_min[i][j], p->joint[k].theta_max[i][j])) {
                    return VDC_ERR_PERSIST_RANGE;
                }
            }
        }
        for (j = 0; j < VDC_TASK_MAX; ++j) {
            if (!inside(s->ifc_z[k][j], -p->ifc.z_max[k][j], p->ifc.z_max[k][j])) {
                return VDC_ERR_PERSIST_RANGE;
            }
        }
    }
    if (!inside(s->psi, -p->outer.psi_max, p->outer.psi_max) || !inside(s->outer_e, -p->outer.e_max, p->outer.e_max)) {
        return VDC_ERR_PERSIST_RANGE;
    }
    return VDC_OK;
}

int vdc_persist_newest(const vdc_ctrl_params_t *p, const vdc_persist_slot_t *a, const vdc_persist_slot_t *b)
{
    const int va = (vdc_persist_check(p, a) == VDC_OK) ? 1 : 0;
    const int vb = (vdc_persist_check(p, b) == VDC_OK) ? 1 : 0;
    if (va && vb) {
        return ((int32_t)(b->seq - a->seq) > 0) ? 1 : 0; /* wrap-around: the one ahead by less than 2^31 */
    }
    return va ? 0 : (vb ? 1 : -1);
}

vdc_status_t vdc_persist_restore(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_persist_slot_t *s)
{
    int k, i, j;
    const vdc_status_t st = vdc_persist_check(p, s);
    if (st != VDC_OK) {
        return st;
    }
    if (c == NULL || c->initialised == 0u) {
        return VDC_ERR_NOT_INITIALISED;
    }
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            for (j = 0; j < VDC_LINK_NP_MAX; ++j) {
                c->link[k].theta[i][j] = s->theta_link[k][i][j];
            }
            for (j = 0; j < VDC_JOINT_NP; ++j) {
                c->joint[k].theta[i][j] = s->theta_joint[k][i][j];
            }
        }
        for (j = 0; j < VDC_TASK_MAX; ++j) {
            c->ifc.z[k][j] = s->ifc_z[k][j];
        }
    }
    if (p->outer.adapt_psi != 0u && p->algorithm != 3u) {
        c->outer.psi = s->psi;
    }
    c->outer.e = s->outer_e;
    return VDC_OK;
}

int vdc_persist_due(const vdc_ctrl_t *c, int32_t last_status, uint64_t last_us, uint64_t period_us)
{
    return c != NULL && c->cycles > 0u && last_status == (int32_t)VDC_OK && c->stop == (uint8_t)VDC_STOP_NONE &&
           c->stop_phase == 0u && c->resync_left == 0u && c->safety_latched == 0 && c->t_us >= last_us + period_us;
}
