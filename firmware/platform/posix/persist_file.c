#include "persist_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

int persist_file_open(persist_file_t *f, const char *path, const vdc_ctrl_params_t *p)
{
    int k;
    memset(f, 0, sizeof *f);
    f->fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (f->fd < 0) {
        return -1;
    }
    for (k = 0; k < 2; ++k) {
        const ssize_t n = pread(f->fd, &f->slot[k], sizeof f->slot[k], (off_t)(k * (long)sizeof f->slot[k]));
        if (n != (ssize_t)sizeof f->slot[k]) {
            memset(&f->slot[k], 0, sizeof f->slot[k]); /* short: never written (or the file is shorter) */
        }
        f->check[k] = vdc_persist_check(p, &f->slot[k]);
    }
    f->newest = vdc_persist_newest(p, &f->slot[0], &f->slot[1]);
    f->seq = (f->newest >= 0) ? f->slot[f->newest].seq : 0u;
    pthread_mutex_init(&f->mu, NULL);
    pthread_cond_init(&f->cv, NULL);
    return 0;
}

int persist_file_restore(persist_file_t *f, const vdc_ctrl_params_t *p, vdc_ctrl_t *c, char *msg, size_t n)
{
    const char *why[2];
    int k;
    for (k = 0; k < 2; ++k) {
        why[k] = (f->slot[k].magic == 0u && f->slot[k].crc == 0u) ? "empty" : vdc_status_str(f->check[k]);
    }
    if (f->newest < 0 || vdc_persist_restore(p, c, &f->slot[f->newest]) != VDC_OK) {
        snprintf(msg, n, "no valid stored state (slot A: %s; slot B: %s): cold start", why[0], why[1]);
        return -1;
    }
    snprintf(msg, n, "restored slot %c (seq %u, stored at t = %.3f s; slot %c: %s)", "AB"[f->newest],
             (unsigned)f->slot[f->newest].seq, (double)f->slot[f->newest].t_us * 1e-6, "AB"[1 - f->newest],
             why[1 - f->newest]);
    return f->newest;
}

int persist_file_write(persist_file_t *f, const vdc_persist_slot_t *s)
{
    const int k = (f->newest == 0) ? 1 : 0; /* never the newest valid slot */
    const off_t base = (off_t)(k * (long)sizeof *s);
    const uint8_t *b = (const uint8_t *)s;
    size_t done = 0;
    while (done < sizeof *s) {
        size_t len = sizeof *s - done;
        ssize_t w;
        if (f->chunk > 0u && len > f->chunk) {
            len = f->chunk;
        }
        w = pwrite(f->fd, b + done, len, base + (off_t)done);
        if (w <= 0) {
            if (w < 0 && errno == EINTR) {
                continue;
            }
            return -1;
        }
        done += (size_t)w;
        if (f->pause_us > 0u && done < sizeof *s) {
            usleep(f->pause_us);
        }
    }
    if (fdatasync(f->fd) != 0) {
        return -1;
    }
    f->slot[k] = *s;
    f->newest = k;
    f->seq = s->seq;
    return 0;
}

static void *writer(void *arg)
{
    persist_file_t *f = (persist_file_t *)arg;
    pthread_mutex_lock(&f->mu);
    for (;;) {
        vdc_persist_slot_t s;
        while (!f->has_pending && !f->stop) {
            pthread_cond_wait(&f->cv, &f->mu);
        }
        if (!f->has_pending && f->stop) {
            break;
        }
        s = f->pending;
        f->has_pending = 0;
        pthread_mutex_unlock(&f->mu);
        if (persist_file_write(f, &s) == 0) {
            f->stores++;
        } else {
            f->store_errors++;
        }
        pthread_mutex_lock(&f->mu);
    }
    pthread_mutex_unlock(&f->mu);
    return NULL;
}

int persist_file_start(persist_file_t *f)
{
    if (pthread_create(&f->th, NULL, writer, f) != 0) {
        return -1;
    }
    f->running = 1;
    return 0;
}

void persist_file_offer(persist_file_t *f, const vdc_persist_slot_t *s)
{
    pthread_mutex_lock(&f->mu);
    f->pending = *s;
    f->has_pending = 1;
    pthread_cond_signal(&f->cv);
    pthread_mutex_unlock(&f->mu);
}

void persist_file_close(persist_file_t *f)
{
    if (f->running) {
        pthread_mutex_lock(&f->mu);
        f->stop = 1;
        pthread_cond_signal(&f->cv);
        pthread_mutex_unlock(&f->mu);
        pthread_join(f->th, NULL);
        f->running = 0;
    }
    if (f->fd >= 0) {
        close(f->fd);
        f->fd = -1;
    }
}
