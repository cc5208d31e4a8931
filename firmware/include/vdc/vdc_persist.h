/**
 * @file vdc_persist.h
 * @brief What the controller has learnt, kept across a restart:
 *        two slots (A/B), each with a header, a sequence number and a CRC-32.
 *
 * A slot holds the adapted link and joint parameters (theta_hat), the outer
 * loop's adaptive position psi with its offset Delta X_o (restored together:
 * psi alone would unbalance (30)), and the internal-force PI's integral z, with
 * the header that says which build and which configuration they belong to.
 * The store (a file on POSIX, a flash page on a board) writes the older slot,
 * so the newest complete one survives any interruption: a slot torn by a
 * reset in mid-write fails its CRC and is never used; at start-up the newest
 * valid slot is restored (vdc_persist_newest). No allocation, no I/O here.
 */
#ifndef VDC_PERSIST_H
#define VDC_PERSIST_H
#include "vdc_ctrl.h"

#define VDC_PERSIST_MAGIC 0x53434456u /**< "VDCS" in little-endian memory */
#define VDC_PERSIST_VERSION 1u

typedef struct {
    uint32_t magic;                                      /**< VDC_PERSIST_MAGIC */
    uint32_t version;                                    /**< VDC_PERSIST_VERSION */
    uint32_t size;                                       /**< sizeof(vdc_persist_slot_t) of the build that wrote it */
    uint32_t scalar;                                     /**< VDC_SCALAR_CODE: sizeof(vdc_real), 0x108 for Q31.32 */
    uint32_t config;                                     /**< vdc_persist_config_id of the configuration */
    uint32_t seq;                                        /**< write number; the newest valid slot wins */
    uint64_t t_us;                                       /**< controller time of the capture [us] */
    vdc_real theta_link[VDC_NARMS][VDC_MAX_DOF][VDC_LINK_NP_MAX];
    vdc_real theta_joint[VDC_NARMS][VDC_MAX_DOF][VDC_JOINT_NP];
    vdc_real psi;                                        /**< [m] */
    vdc_real outer_e;                                    /**< the outer loop's offset Delta X_o [m]: with psi, the reference's (30) */
    vdc_real ifc_z[VDC_NARMS][VDC_TASK_MAX];             /**< [N | N m] */
    uint32_t crc;                                        /**< CRC-32 (IEEE) of every byte before it */
} vdc_persist_slot_t;

/** CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320; zlib.crc32). */
uint32_t vdc_crc32(const void *data, uint32_t n);
/** CRC-32 of the parameters the estimates belong to: the arms, their VDC and joint parameters, the algorithm. */
uint32_t vdc_persist_config_id(const vdc_ctrl_params_t *p);
/** Fill a slot from the controller's state, with sequence number seq, and seal it (CRC). */
void vdc_persist_capture(const vdc_ctrl_params_t *p, const vdc_ctrl_t *c, uint32_t seq, vdc_persist_slot_t *s);
/**
 * VDC_OK if the slot is whole and belongs here: VDC_ERR_PERSIST_HEADER (magic, version, size,
 * scalar), VDC_ERR_PERSIST_CRC (torn or corrupt), VDC_ERR_PERSIST_CONFIG (another
 * configuration), VDC_ERR_PERSIST_RANGE (an estimate outside its projection bounds or psi_max).
 */
vdc_status_t vdc_persist_check(const vdc_ctrl_params_t *p, const vdc_persist_slot_t *s);
/** 0 or 1: the newest valid of the two slots (by seq, wrap-around aware); -1 if neither is valid. */
int vdc_persist_newest(const vdc_ctrl_params_t *p, const vdc_persist_slot_t *a, const vdc_persist_slot_t *b);
/** Check the slot and, if valid, put its estimates into an initialised controller. */
vdc_status_t vdc_persist_restore(const vdc_ctrl_params_t *p, vdc_ctrl_t *c, const vdc_persist_slot_t *s);
/**
 * 1 when now is a safe point to store: the last cycle ran the law with status OK, no stop,
 * no blend in progress, and at least period_us since the last store (last_us).
 */
int vdc_persist_due(const vdc_ctrl_t *c, int32_t last_status, uint64_t last_us, uint64_t period_us);

#endif
