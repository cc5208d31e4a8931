/* The board's parameter path (param_rx.h): maintenance, staging, tag, version, apply. */
#include "param_rx.h"
#include "le32.h"

#include <string.h>

static void clear_staged(param_rx_t *r)
{
    memset(r->buf, 0, sizeof r->buf);
    memset(r->have, 0, sizeof r->have);
}

static int reply(prx_reply_t *out, prx_code_t code, int32_t detail, const char *msg)
{
    out->code = (uint8_t)code;
    out->detail = detail;
    out->msg = msg;
    return 1;
}

void param_rx_tag(const uint8_t *key, uint32_t key_len, const uint8_t *head_and_file, uint32_t n, uint8_t tag[PRX_TAG])
{
    hmac_sha256_t m;
    hmac_sha256_init(&m, key, key_len);
    hmac_sha256_update(&m, head_and_file, n);
    hmac_sha256_final(&m, tag);
}

void param_rx_init(param_rx_t *r, const uint8_t *key, uint32_t key_len, uint32_t version, prx_safe_fn safe,
                   prx_apply_fn apply, void *ctx)
{
    uint32_t i, erased = 1u;
    memset(r, 0, sizeof *r);
    if (key != NULL && key_len >= PRX_KEY_MIN && key_len <= PRX_KEY_MAX) {
        for (i = 0; i < key_len; ++i) {
            erased &= (key[i] == 0xFFu) ? 1u : 0u;
        }
        if (!erased) {
            memcpy(r->key, key, key_len);
            r->key_len = key_len;
        }
    }
    r->version = version;
    r->safe = safe;
    r->apply = apply;
    r->ctx = ctx;
}

int param_rx_owns(uint32_t id)
{
    return id == PRX_ID_DATA || id == PRX_ID_END || id == PRX_ID_MAINT;
}

/* a signed set of len bytes checked for format and tag under the device key: 0 with its file length and
 * version, else the reply (counted) */
static int check_signed(param_rx_t *r, const uint8_t *set, uint32_t len, uint32_t *flen, uint32_t *version,
                        prx_reply_t *out)
{
    uint8_t tag[PRX_TAG];
    uint32_t n;
    if (r->key_len == 0u) {
        r->n.no_key++;
        return reply(out, PRX_NO_KEY, 0, "this device has no key provisioned: it takes no parameter set");
    }
    if (len > PRX_MAX || len < PRX_HEAD + 24u + PRX_TAG) {
        r->n.file_refused++;
        return reply(out, PRX_FILE_REFUSED, 0, "the parameter set's length is outside what this image takes");
    }
    n = le32_get(set + 12);
    if (le32_get(set) != PRX_MAGIC || (set[4] | (set[5] << 8)) != (int)PRX_FORMAT || n != len - PRX_HEAD - PRX_TAG) {
        r->n.file_refused++;
        return reply(out, PRX_FILE_REFUSED, 0, "not a signed parameter set of this format (magic, format, length)");
    }
    param_rx_tag(r->key, r->key_len, set, PRX_HEAD + n, tag);
    if (!sha256_equal_ct(tag, set + PRX_HEAD + n, PRX_TAG)) {
        r->n.bad_tag++;
        return reply(out, PRX_BAD_TAG, 0, "the parameter set's tag is not this device key's");
    }
    *flen = n;
    *version = le32_get(set + 8);
    return 0;
}

/* the set's file applied (apply_fn); 0 running, else the reply (counted) */
static int apply_signed(param_rx_t *r, const uint8_t *set, uint32_t flen, prx_reply_t *out)
{
    int32_t detail = 0;
    const int code = r->apply(r->ctx, set + PRX_HEAD, flen, &detail, r->err, sizeof r->err);
    if (code != 0) {
        if (code == PRX_CONFIG_REFUSED) {
            r->n.config_refused++;
        } else {
            r->n.file_refused++;
        }
        return reply(out, (prx_code_t)code, detail, r->err);
    }
    return 0;
}

/* the staged signed set of len bytes: checked, then applied, then kept (store_fn); the staged buffer is
 * cleared by the caller */
static int end_transfer(param_rx_t *r, uint32_t len, prx_reply_t *out)
{
    uint32_t i, chunks, flen = 0u, version = 0u;
    if (r->key_len != 0u && len >= PRX_HEAD + 24u + PRX_TAG && len <= PRX_MAX) {
        chunks = (len + PRX_CHUNK - 1u) / PRX_CHUNK;
        for (i = 0; i < chunks; ++i) {
            if ((r->have[i / 8u] & (1u << (i % 8u))) == 0u) {
                r->n.missing++;
                return reply(out, PRX_MISSING, (int32_t)i, "chunks of the parameter set are missing");
            }
        }
    }
    if (check_signed(r, r->buf, len, &flen, &version, out) != 0) {
        return 1;
    }
    if (version <= r->version) {
        r->n.not_newer++;
        return reply(out, PRX_NOT_NEWER, (int32_t)(r->version & 0x7FFFu),
                     "the parameter set's version is not above the accepted one (a replay)");
    }
    if (apply_signed(r, r->buf, flen, out) != 0) {
        return 1;
    }
    r->version = version;
    r->maintenance = 0;
    r->n.accepted++;
    if (r->store != NULL) {
        r->store(r->ctx, r->buf, len, version);
    }
    return reply(out, PRX_ACCEPTED, 0, NULL);
}

void param_rx_set_store(param_rx_t *r, prx_store_fn store)
{
    r->store = store;
}

int param_rx_boot(param_rx_t *r, const uint8_t *set, uint32_t len, prx_reply_t *out)
{
    uint32_t flen = 0u, version = 0u;
    if (check_signed(r, set, len, &flen, &version, out) != 0) {
        return out->code;
    }
    if (version == 0u) {
        r->n.file_refused++;
        reply(out, PRX_FILE_REFUSED, 0, "a kept parameter set of version 0: no accepted set has it");
        return out->code;
    }
    if (apply_signed(r, set, flen, out) != 0) {
        return out->code;
    }
    r->version = version;
    r->n.booted++;
    reply(out, PRX_ACCEPTED, 0, NULL);
    return 0;
}

int param_rx_frame(param_rx_t *r, uint32_t id, const uint8_t d[8], int dlc, prx_reply_t *out)
{
    if (dlc != 8) {
        return 0; /* not a frame of this path (the DBC's are 8 bytes): ignored */
    }
    if (id == PRX_ID_MAINT) {
        if (d[0] == 0u) {
            if (!r->maintenance) {
                return 0;
            }
            r->maintenance = 0;
            clear_staged(r);
            r->n.maint_left++;
            return reply(out, PRX_MAINT_LEFT, 0, NULL);
        }
        if (r->maintenance || r->safe(r->ctx)) {
            r->maintenance = 1;
            r->n.maint_granted++;
            return reply(out, PRX_MAINT_GRANTED, 0, NULL);
        }
        r->n.maint_refused++;
        return reply(out, PRX_MAINT_REFUSED, 0, "maintenance refused: the outputs are not in a stop with the arms at rest");
    }
    if (!r->maintenance) {
        if (id == PRX_ID_DATA) {
            r->n.data_refused++; /* no reply: one per chunk would flood the bus */
            return 0;
        }
        r->n.end_refused++;
        return reply(out, PRX_NOT_IN_MAINTENANCE, 0, "a parameter set outside maintenance: refused, the law runs on");
    }
    if (id == PRX_ID_DATA) {
        const uint32_t k = (uint32_t)d[0] | ((uint32_t)d[1] << 8);
        if (k < PRX_CHUNKS) {
            memcpy(r->buf + k * PRX_CHUNK, d + 2, PRX_CHUNK);
            r->have[k / 8u] |= (uint8_t)(1u << (k % 8u));
        }
        return 0;
    }
    {
        const int due = end_transfer(r, le32_get(d), out);
        clear_staged(r);
        return due;
    }
}
