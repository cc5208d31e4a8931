/*
 * The firmware's CAN codec (cantools-generated from the DBC, plus can_crc.c)
 * as a command-line tool, so the Python tests can check C against Python in
 * both directions.
 *   can_codec_tool pack ID v1 [v2 ...]   -> 16 hex digits (alive = last value, CRC filled in)
 *   can_codec_tool unpack ID HEX         -> "ok|crc v1 v2 ..." (physical values)
 *   can_codec_tool inrange ID v1 [...]   -> 1 if every value is inside the DBC's range, else 0
 * Values in the DBC's signal order, without Alive and Crc (pack takes Alive last).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "can_crc.h"
#include "dualarm_vdc.h"

static float rnd(float v, float scale) { return v + (v >= 0.0f ? 0.5f : -0.5f) * scale; }

static int parse_hex(const char *h, uint8_t d[8])
{
    int i;
    if (strlen(h) != 16) return -1;
    for (i = 0; i < 8; ++i) {
        unsigned v;
        if (sscanf(h + 2 * i, "%2x", &v) != 1) return -1;
        d[i] = (uint8_t)v;
    }
    return 0;
}

int main(int argc, char **argv)
{
    uint8_t d[8] = {0};
    unsigned id;
    int kind, i;
    float v[6] = {0};
    if (argc < 4) return 2;
    id = (unsigned)strtoul(argv[2], NULL, 0);
    kind = (int)(id & 0xFFu);
    if (id == 0x1F0u) kind = 0xF0;
    if (strcmp(argv[1], "pack") == 0 || strcmp(argv[1], "inrange") == 0) {
        const int inrange = strcmp(argv[1], "inrange") == 0;
        for (i = 3; i < argc && i - 3 < 6; ++i) v[i - 3] = strtof(argv[i], NULL);
        if (kind == 0x00) {
            struct dualarm_vdc_sync_a_t m = {0};
            if (inrange) { printf("%d\n", dualarm_vdc_sync_a_contact_force_is_in_phys_range(v[1])); return 0; }
            m.cycle = (uint32_t)strtoul(argv[3], NULL, 0);
            m.contact_force = dualarm_vdc_sync_a_contact_force_encode(rnd(v[1], 0.02f));
            m.alive = (uint8_t)v[2];
            dualarm_vdc_sync_a_pack(d, &m, 8);
        } else if (kind == 0x10) {
            struct dualarm_vdc_cmd_a_t m = {0};
            if (inrange) {
                printf("%d\n", dualarm_vdc_cmd_a_tau1_is_in_phys_range(v[0]) && dualarm_vdc_cmd_a_tau2_is_in_phys_range(v[1]) &&
                                   dualarm_vdc_cmd_a_tau3_is_in_phys_range(v[2]));
                return 0;
            }
            m.tau1 = dualarm_vdc_cmd_a_tau1_encode(rnd(v[0], 0.01f));
            m.tau2 = dualarm_vdc_cmd_a_tau2_encode(rnd(v[1], 0.01f));
            m.tau3 = dualarm_vdc_cmd_a_tau3_encode(rnd(v[2], 0.01f));
            m.mode = (uint8_t)v[3];
            m.alive = (uint8_t)v[4];
            dualarm_vdc_cmd_a_pack(d, &m, 8);
        } else if (kind == 0x20) {
            struct dualarm_vdc_jq_a_t m = {0};
            const float s = 6.103515625e-05f;
            if (inrange) {
                printf("%d\n", dualarm_vdc_jq_a_q1_is_in_phys_range(v[0]) && dualarm_vdc_jq_a_q2_is_in_phys_range(v[1]) &&
                                   dualarm_vdc_jq_a_q3_is_in_phys_range(v[2]));
                return 0;
            }
            m.q1 = dualarm_vdc_jq_a_q1_encode(rnd(v[0], s));
            m.q2 = dualarm_vdc_jq_a_q2_encode(rnd(v[1], s));
            m.q3 = dualarm_vdc_jq_a_q3_encode(rnd(v[2], s));
            m.alive = (uint8_t)v[3];
            dualarm_vdc_jq_a_pack(d, &m, 8);
        } else if (kind == 0x21) {
            struct dualarm_vdc_jqd_a_t m = {0};
            const float s = 2.44140625e-04f;
            if (inrange) {
                printf("%d\n", dualarm_vdc_jqd_a_qd1_is_in_phys_range(v[0]) && dualarm_vdc_jqd_a_qd2_is_in_phys_range(v[1]) &&
                                   dualarm_vdc_jqd_a_qd3_is_in_phys_range(v[2]));
                return 0;
            }
            m.qd1 = dualarm_vdc_jqd_a_qd1_encode(rnd(v[0], s));
            m.qd2 = dualarm_vdc_jqd_a_qd2_encode(rnd(v[1], s));
            m.qd3 = dualarm_vdc_jqd_a_qd3_encode(rnd(v[2], s));
            m.alive = (uint8_t)v[3];
            dualarm_vdc_jqd_a_pack(d, &m, 8);
        } else if (kind == 0x30) {
            struct dualarm_vdc_wrist_a_t m = {0};
            if (inrange) {
                printf("%d\n", dualarm_vdc_wrist_a_fx_is_in_phys_range(v[0]) && dualarm_vdc_wrist_a_fy_is_in_phys_range(v[1]) &&
                                   dualarm_vdc_wrist_a_mz_is_in_phys_range(v[2]));
                return 0;
            }
            m.fx = dualarm_vdc_wrist_a_fx_encode(rnd(v[0], 0.02f));
            m.fy = dualarm_vdc_wrist_a_fy_encode(rnd(v[1], 0.02f));
            m.mz = dualarm_vdc_wrist_a_mz_encode(rnd(v[2], 0.005f));
            m.alive = (uint8_t)v[3];
            dualarm_vdc_wrist_a_pack(d, &m, 8);
        } else if (kind == 0xF0) {
            struct dualarm_vdc_status_a_t m = {0};
            if (inrange) { printf("1\n"); return 0; }
            m.cycle = (uint32_t)strtoul(argv[3], NULL, 0);
            m.status = (int8_t)v[1];
            m.flags = (uint8_t)v[2];
            m.bad_index = (int16_t)v[3];
            m.alive = (uint8_t)v[4];
            dualarm_vdc_status_a_pack(d, &m, 8);
        } else {
            return 2;
        }
        d[7] = can_crc8(id, d);
        for (i = 0; i < 8; ++i) printf("%02X", d[i]);
        printf("\n");
        return 0;
    }
    if (strcmp(argv[1], "unpack") == 0) {
        if (parse_hex(argv[3], d) != 0) return 2;
        printf("%s", can_crc8(id, d) == d[7] ? "ok" : "crc");
        if (kind == 0x00) {
            struct dualarm_vdc_sync_a_t m;
            dualarm_vdc_sync_a_unpack(&m, d, 8);
            printf(" %u %.9g %u\n", m.cycle, (double)dualarm_vdc_sync_a_contact_force_decode(m.contact_force), m.alive);
        } else if (kind == 0x10) {
            struct dualarm_vdc_cmd_a_t m;
            dualarm_vdc_cmd_a_unpack(&m, d, 8);
            printf(" %.9g %.9g %.9g %u %u\n", (double)dualarm_vdc_cmd_a_tau1_decode(m.tau1), (double)dualarm_vdc_cmd_a_tau2_decode(m.tau2),
                   (double)dualarm_vdc_cmd_a_tau3_decode(m.tau3), m.mode, m.alive);
        } else if (kind == 0x20) {
            struct dualarm_vdc_jq_a_t m;
            dualarm_vdc_jq_a_unpack(&m, d, 8);
            printf(" %.9g %.9g %.9g %u\n", (double)dualarm_vdc_jq_a_q1_decode(m.q1), (double)dualarm_vdc_jq_a_q2_decode(m.q2),
                   (double)dualarm_vdc_jq_a_q3_decode(m.q3), m.alive);
        } else if (kind == 0x21) {
            struct dualarm_vdc_jqd_a_t m;
            dualarm_vdc_jqd_a_unpack(&m, d, 8);
            printf(" %.9g %.9g %.9g %u\n", (double)dualarm_vdc_jqd_a_qd1_decode(m.qd1), (double)dualarm_vdc_jqd_a_qd2_decode(m.qd2),
                   (double)dualarm_vdc_jqd_a_qd3_decode(m.qd3), m.alive);
        } else if (kind == 0x30) {
            struct dualarm_vdc_wrist_a_t m;
            dualarm_vdc_wrist_a_unpack(&m, d, 8);
            printf(" %.9g %.9g %.9g %u\n", (double)dualarm_vdc_wrist_a_fx_decode(m.fx), (double)dualarm_vdc_wrist_a_fy_decode(m.fy),
                   (double)dualarm_vdc_wrist_a_mz_decode(m.mz), m.alive);
        } else if (kind == 0xF0) {
            struct dualarm_vdc_status_a_t m;
            dualarm_vdc_status_a_unpack(&m, d, 8);
            printf(" %u %d %u %d %u\n", m.cycle, m.status, m.flags, m.bad_index, m.alive);
        } else {
            return 2;
        }
        return 0;
    }
    return 2;
}
