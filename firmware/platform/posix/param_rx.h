/**
 * @file param_rx.h
 * @brief The board's parameter path: a parameter set is taken only in
 *        maintenance, only when it is authenticated, and only when it is
 *        newer than the one it replaces. No I/O: the image passes each
 *        PARAM_* frame of bus a in and sends the reply it gets back.
 *
 * Frames (firmware/can/dualarm_vdc.dbc; docs/targets.md):
 *  - PARAM_MAINT (0x7E4): byte 0 = 1 asks for maintenance, 0 leaves it. Granted
 *    only when the board says it is safe (param_rx_safe_fn: nothing runs yet,
 *    or the outputs in a stop with the arms at rest). While granted the law
 *    does not run. Refused: nothing changes.
 *  - PARAM_DATA (0x7E0): chunk Index (u16 LE) and 6 bytes of the signed set.
 *  - PARAM_END (0x7E1): the signed set is complete, Length bytes (u32 LE).
 *  - PARAM_ACK (0x7E2) / PARAM_MSG (0x7E3): the board's answer and reason.
 * PARAM_DATA and PARAM_END outside maintenance are refused and counted; they
 * never touch the staged buffer, the running set or the law. The staged
 * buffer is cleared after every PARAM_END, accepted or not, and when
 * maintenance ends.
 *
 * The signed set (all little-endian):
 *   header (16 bytes): magic "VDCS", format u16 (1), key id u16, version u32,
 *                      file length u32
 *   the parameter file (params_file.h), file length bytes
 *   tag (32 bytes): HMAC-SHA256(device key, header || file)
 * The tag is checked (in constant time) before the file is read; a set whose
 * version is not above the newest accepted one is refused (a replay).
 */
#ifndef VDC_PARAM_RX_H
#define VDC_PARAM_RX_H
#include <stddef.h>
#include <stdint.h>

#include "sha256.h"

#define PRX_ID_DATA 0x7E0u
#define PRX_ID_END 0x7E1u
#define PRX_ID_ACK 0x7E2u
#define PRX_ID_MSG 0x7E3u
#define PRX_ID_MAINT 0x7E4u

#define PRX_MAGIC 0x53434456u /* "VDCS" little-endian */
#define PRX_FORMAT 1u
#define PRX_HEAD 16u
#define PRX_TAG SHA256_DIGEST
#define PRX_CHUNK 6u
#define PRX_FILE_MAX (24u + 16384u)
#define PRX_MAX (PRX_HEAD + PRX_FILE_MAX + PRX_TAG)
#define PRX_CHUNKS ((PRX_MAX + PRX_CHUNK - 1u) / PRX_CHUNK)
#define PRX_KEY_MIN 16u /* a device key shorter than this (or all 0xFF: erased flash) is no key */
#define PRX_KEY_MAX 64u

/** PARAM_ACK's Code */
typedef enum {
    PRX_ACCEPTED = 0,         /**< the set is running (a new run starts at the plant's cycle 0) */
    PRX_MISSING = 1,          /**< chunks missing (Detail: the first) */
    PRX_FILE_REFUSED = 2,     /**< the signed set or the file refused (length, header, size, CRC) */
    PRX_CONFIG_REFUSED = 3,   /**< the configuration refused (Detail: vdc_status_t) */
    PRX_NOT_IN_MAINTENANCE = 4, /**< a PARAM_END outside maintenance: the law runs on, nothing changed */
    PRX_BAD_TAG = 5,          /**< the tag is not the device key's: nothing read */
    PRX_NOT_NEWER = 6,        /**< version not above the accepted one (Detail: the accepted one's low 16 bits) */
    PRX_MAINT_GRANTED = 7,    /**< maintenance: the law stopped, a set may come */
    PRX_MAINT_REFUSED = 8,    /**< not in a stop at rest: the law runs on, nothing changed */
    PRX_NO_KEY = 9,           /**< this device has no key provisioned: it takes no set */
    PRX_MAINT_LEFT = 10       /**< maintenance ended without a new set: the set before runs again */
} prx_code_t;

typedef struct {
    uint32_t maint_granted, maint_refused, maint_left;
    uint32_t data_refused;    /**< PARAM_DATA outside maintenance */
    uint32_t end_refused;     /**< PARAM_END outside maintenance */
    uint32_t bad_tag, not_newer, file_refused, config_refused, missing, no_key;
    uint32_t accepted;
    uint32_t booted;          /**< sets applied from the store at boot (param_rx_boot) */
} prx_counts_t;

/** 1 when the board may stop its law for a new set: nothing runs yet, or its outputs are in a stop and the
 *  arms at rest */
typedef int (*prx_safe_fn)(void *ctx);
/** Applies a parameter file whose tag and version were checked: 0 running; else PRX_FILE_REFUSED or
 *  PRX_CONFIG_REFUSED, *detail and the reason (NUL-ended, in err of err_len bytes) */
typedef int (*prx_apply_fn)(void *ctx, const uint8_t *file, uint32_t len, int32_t *detail, char *err, size_t err_len);

/** Keeps an accepted signed set (set, len bytes, its version) where it survives a reset; called after the set
 *  runs, with the law in its first wait for the plant (a safe point to write flash) */
typedef void (*prx_store_fn)(void *ctx, const uint8_t *set, uint32_t len, uint32_t version);

typedef struct {
    uint8_t key[PRX_KEY_MAX];
    uint32_t key_len;         /**< 0: no key (the device takes no set) */
    uint32_t version;         /**< the newest accepted set's version (0: none) */
    int maintenance;          /**< 1: granted, the law does not run */
    uint8_t buf[PRX_CHUNKS * PRX_CHUNK]; /**< the staged signed set */
    uint8_t have[(PRX_CHUNKS + 7u) / 8u];
    prx_counts_t n;
    prx_safe_fn safe;
    prx_apply_fn apply;
    prx_store_fn store;       /**< NULL: an accepted set is not kept */
    void *ctx;
    char err[160];
} param_rx_t;

typedef struct {
    uint8_t code;             /**< prx_code_t */
    int32_t detail;
    const char *msg;          /**< NULL, or the reason as text */
} prx_reply_t;

/** key: the device key as provisioned (erased flash, all 0xFF, or shorter than PRX_KEY_MIN: no key);
 *  version: the newest accepted set's version (from the store; 0 at a first boot) */
void param_rx_init(param_rx_t *r, const uint8_t *key, uint32_t key_len, uint32_t version, prx_safe_fn safe,
                   prx_apply_fn apply, void *ctx);
/** Where an accepted set is kept (NULL: nowhere). */
void param_rx_set_store(param_rx_t *r, prx_store_fn store);
/** A kept signed set at boot (from the store): its format and tag checked under the device key again, then
 *  applied; the accepted version becomes its version (so that an older set is a replay after the reset).
 *  0 running, else the prx_code_t, with the reason in *out. */
int param_rx_boot(param_rx_t *r, const uint8_t *set, uint32_t len, prx_reply_t *out);
/** 1 for the identifiers this path owns */
int param_rx_owns(uint32_t id);
/** One frame of bus a with an identifier param_rx_owns: 1 when a reply is due (*out), 0 when none. */
int param_rx_frame(param_rx_t *r, uint32_t id, const uint8_t d[8], int dlc, prx_reply_t *out);
/** The tag of a signed set's header and file under key (the host's signer computes the same). */
void param_rx_tag(const uint8_t *key, uint32_t key_len, const uint8_t *head_and_file, uint32_t n,
                  uint8_t tag[PRX_TAG]);
#endif
