/**
 * @file persist_file.h
 * @brief The A/B store of vdc_persist.h in a file (--persist FILE): slot A at
 *        offset 0, slot B right after it. A store writes the slot that does
 *        not hold the newest valid state, then fdatasync()s; a writer thread
 *        does it, so the cycle only copies the slot. A kill in mid-write
 *        leaves one torn slot (its CRC fails) and the other one whole.
 */
#ifndef VDC_PERSIST_FILE_H
#define VDC_PERSIST_FILE_H
#include <pthread.h>
#include <stddef.h>

#include "vdc/vdc.h"

typedef struct {
    int fd;
    vdc_persist_slot_t slot[2];  /**< as read at open (and as written since) */
    vdc_status_t check[2];       /**< vdc_persist_check of each at open */
    int newest;                  /**< the slot with the newest valid state, -1 if none */
    uint32_t seq;                /**< its sequence number (0 if none) */
    /* the writer thread */
    pthread_t th;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    vdc_persist_slot_t pending;
    int has_pending, stop, running;
    size_t chunk;                /**< write in pieces of this many bytes (0: at once); the kill test slows writes down */
    unsigned pause_us;           /**< between pieces */
    long long stores, store_errors;
} persist_file_t;

/** Open (create) the file and read both slots against the configuration p. 0 or -1 (errno). */
int persist_file_open(persist_file_t *f, const char *path, const vdc_ctrl_params_t *p);
/** Restore the newest valid slot into c: the slot index, or -1 (cold start). msg says which and why. */
int persist_file_restore(persist_file_t *f, const vdc_ctrl_params_t *p, vdc_ctrl_t *c, char *msg, size_t n);
/** Write slot s (sealed) into the other slot than the newest, now, in this thread. 0 or -1. */
int persist_file_write(persist_file_t *f, const vdc_persist_slot_t *s);
/** Start the writer thread; persist_file_offer hands it the next slot (a newer one replaces one not yet written). */
int persist_file_start(persist_file_t *f);
void persist_file_offer(persist_file_t *f, const vdc_persist_slot_t *s);
/** Stop the thread (after the pending write) and close. */
void persist_file_close(persist_file_t *f);
#endif
