/* The board's parameter path (param_rx.h): maintenance, staging, tag, version, apply. */
#include "param_rx.h"

#include <string.h>

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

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

/* the staged signed set of len bytes: checked, then applied; the staged buffer is cleared by the caller */
static int end_transfer(param_rx_t *r, uint32_t len, prx_reply_t *out)
{
    uint8_t tag[PRX_TAG];
    uint32_t i, chunks, flen, version;
    int32_t detail = 0;
    int code;
    if (r->key_len == 0u) {
        r->n.no_key++;
        return reply(out, PRX_NO_KEY, 0, "this device has no key provisioned: it takes no parameter set");
    }
    if (len > PRX_MAX || len < PRX_HEAD + 24u + PRX_TAG) {
        r->n.file_refused++;
        return reply(out, PRX_FILE_REFUSED, 0, "the parameter set's length is outside what this image takes");
    }
    chunks = (len + PRX_CHUNK - 1u) / PRX_CHUNK;
    for (i = 0; i < chunks; ++i) {
        if ((r->have[i / 8u] & (1u << (i % 8u))) == 0u) {
            r->n.missing++;
            return reply(out, PRX_MISSING, (int32_t)i, "chunks of the parameter set are missing");
        }
    }
    flen = rd32(r->buf + 12);
    if (rd32(r->buf) != PRX_MAGIC || (r->buf[4] | (r->buf[5] << 8)) != (int)PRX_FORMAT ||
        flen != len - PRX_HEAD - PRX_TAG) {
        r->n.file_refused++;
        return reply(out, PRX_FILE_REFUSED, 0, "not a signed parameter set of this format (magic, format, length)");
    }
    param_rx_tag(r->key, r->key_len, r->buf, PRX_HEAD + flen, tag);
    if (!sha256_equal_ct(tag, r->buf + PRX_HEAD + flen, PRX_TAG)) {
        r->n.bad_tag++;
        return reply(out, PRX_BAD_TAG, 0, "the parameter set's tag is not this device key's");
    }
    version = rd32(r->buf + 8);
    if (version <= r->version) {
        r->n.not_newer++;
        return reply(out, PRX_NOT_NEWER, (int32_t)(r->version & 0x7FFFu),
                     "the parameter set's version is not above the accepted one (a replay)");
    }
    code = r->apply(r->ctx, r->buf + PRX_HEAD, flen, &detail, r->err, sizeof r->err);
    if (code != 0) {
        if (code == PRX_CONFIG_REFUSED) {
            r->n.config_refused++;
        } else {
            r->n.file_refused++;
        }
        return reply(out, (prx_code_t)code, detail, r->err);
    }
    r->version = version;
    r->maintenance = 0;
    r->n.accepted++;
    return reply(out, PRX_ACCEPTED, 0, NULL);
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
        const int due = end_transfer(r, rd32(d), out);
        clear_staged(r);
        return due;
    }
}
