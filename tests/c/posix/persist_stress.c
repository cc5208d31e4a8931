/* The A/B state store under SIGKILL (tests/python/test_persist.py).
 *
 *   persist_stress write FILE [CHUNK PAUSE_US]  store slot after slot (seq n+1, n+2, ...) whose estimates
 *                                               are a known function of seq, in pieces of CHUNK bytes with
 *                                               PAUSE_US between them, until killed
 *   persist_stress load FILE                    one line: the slot restored, its seq, whether its content
 *                                               is exactly what was stored with that seq, and how many
 *                                               slots the store refused (torn or corrupt)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "persist_file.h"

static vdc_real pattern(uint32_t seq, int idx, vdc_real lo, vdc_real hi)
{
    double f = (double)seq * 0.6180339887498949 + (double)idx * 0.1234567;
    f -= floor(f);
    return (vdc_real)((double)lo + ((double)hi - (double)lo) * f);
}

/* the controller's estimates as a function of seq, inside their bounds */
static void fill(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, uint32_t seq)
{
    int k, i, j, idx = 0;
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            for (j = 0; j < VDC_LINK_NP_MAX; ++j) {
                c->link[k].theta[i][j] = pattern(seq, idx++, p->link[k].theta_min[i][j], p->link[k].theta_max[i][j]);
            }
            for (j = 0; j < VDC_JOINT_NP; ++j) {
                c->joint[k].theta[i][j] = pattern(seq, idx++, p->joint[k].theta_min[i][j], p->joint[k].theta_max[i][j]);
            }
        }
        for (j = 0; j < VDC_TASK_MAX; ++j) {
            c->ifc.z[k][j] = pattern(seq, idx++, -p->ifc.z_max[k][j], p->ifc.z_max[k][j]);
        }
    }
    c->outer.psi = pattern(seq, idx, -p->outer.psi_max, p->outer.psi_max);
}

int main(int argc, char **argv)
{
    static vdc_ctrl_params_t p;
    static vdc_ctrl_t c, ref;
    static persist_file_t f;
    if (argc < 3) {
        fprintf(stderr, "usage: persist_stress write|load FILE [CHUNK PAUSE_US]\n");
        return 2;
    }
    vdc_paper_defaults(&p);
    if (vdc_ctrl_init(&p, &c, NULL) != VDC_OK || vdc_ctrl_init(&p, &ref, NULL) != VDC_OK) {
        fprintf(stderr, "persist_stress: the paper configuration does not initialise\n");
        return 2;
    }
    if (persist_file_open(&f, argv[2], &p) != 0) {
        perror("persist_stress: open");
        return 2;
    }
    if (strcmp(argv[1], "write") == 0) {
        uint32_t seq = f.seq;
        f.chunk = (argc > 3) ? (size_t)atoi(argv[3]) : 0u;
        f.pause_us = (argc > 4) ? (unsigned)atoi(argv[4]) : 0u;
        printf("ready %u\n", (unsigned)seq);
        fflush(stdout);
        for (;;) {
            static vdc_persist_slot_t s;
            ++seq;
            fill(&p, &c, seq);
            c.t_us = (uint64_t)seq * 1000000u;
            vdc_persist_capture(&p, &c, seq, &s);
            if (persist_file_write(&f, &s) != 0) {
                perror("persist_stress: write");
                return 1;
            }
        }
    }
    if (strcmp(argv[1], "load") == 0) {
        char msg[256];
        int refused = 0, k, consistent = 0, slot;
        for (k = 0; k < 2; ++k) {
            refused += f.check[k] != VDC_OK && !(f.slot[k].magic == 0u && f.slot[k].crc == 0u);
        }
        slot = persist_file_restore(&f, &p, &c, msg, sizeof msg);
        if (slot >= 0) {
            /* what the writer stored with this seq, captured the same way: every byte equal? */
            static vdc_persist_slot_t want;
            fill(&p, &ref, f.slot[slot].seq);
            ref.t_us = (uint64_t)f.slot[slot].seq * 1000000u;
            vdc_persist_capture(&p, &ref, f.slot[slot].seq, &want);
            consistent = memcmp(&want, &f.slot[slot], sizeof want) == 0 &&
                         memcmp(c.link, ref.link, sizeof c.link) == 0 && c.outer.psi == ref.outer.psi;
        }
        printf("{\"slot\": %d, \"seq\": %u, \"consistent\": %s, \"refused\": %d, \"message\": \"%s\"}\n", slot,
               slot >= 0 ? (unsigned)f.slot[slot].seq : 0u, consistent ? "true" : "false", refused, msg);
        persist_file_close(&f);
        return 0;
    }
    fprintf(stderr, "persist_stress: write or load\n");
    return 2;
}
