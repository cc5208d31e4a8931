/* The board's parameter path (param_rx.c) and its MAC (sha256.c): SHA-256 against FIPS 180-2's examples,
 * HMAC-SHA256 against RFC 4231's test cases, and the path's refusals. Each refusal is checked to change
 * nothing: the fake board below records every apply and whether its law still runs. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "param_rx.h"
#include "sha256.h"

static void hex(const char *h, uint8_t *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        unsigned v = 0;
        assert_int_equal(sscanf(h + 2 * i, "%2x", &v), 1);
        out[i] = (uint8_t)v;
    }
}

static void check_sha(const uint8_t *m, size_t n, const char *want)
{
    uint8_t d[32], w[32];
    sha256_t s;
    sha256_init(&s);
    sha256_update(&s, m, n);
    sha256_final(&s, d);
    hex(want, w, 32);
    assert_memory_equal(d, w, 32);
}

static void test_sha256_fips_examples(void **st)
{
    static uint8_t a[1000000];
    uint8_t d[32], w[32];
    sha256_t s;
    size_t i;
    (void)st;
    check_sha((const uint8_t *)"abc", 3, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    check_sha((const uint8_t *)"", 0, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    check_sha((const uint8_t *)"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq", 56,
              "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
    memset(a, 'a', sizeof a);
    check_sha(a, sizeof a, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
    /* the same million bytes streamed in pieces of 1 ... 97 bytes: the block boundary anywhere */
    sha256_init(&s);
    for (i = 0; i < sizeof a;) {
        size_t k = 1u + i % 97u;
        if (k > sizeof a - i) {
            k = sizeof a - i;
        }
        sha256_update(&s, a + i, k);
        i += k;
    }
    sha256_final(&s, d);
    hex("cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0", w, 32);
    assert_memory_equal(d, w, 32);
}

static void check_hmac(const uint8_t *k, size_t kn, const uint8_t *m, size_t n, const char *want)
{
    uint8_t t[32], w[32];
    hmac_sha256_t h;
    hmac_sha256_init(&h, k, kn);
    hmac_sha256_update(&h, m, n);
    hmac_sha256_final(&h, t);
    hex(want, w, 32);
    assert_memory_equal(t, w, 32);
}

static void test_hmac_sha256_rfc4231(void **st)
{
    uint8_t k[131], m[50];
    (void)st;
    memset(k, 0x0b, 20); /* test case 1 */
    check_hmac(k, 20, (const uint8_t *)"Hi There", 8, "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
    check_hmac((const uint8_t *)"Jefe", 4, (const uint8_t *)"what do ya want for nothing?", 28, /* test case 2 */
               "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
    memset(k, 0xaa, sizeof k); /* test case 3 */
    memset(m, 0xdd, sizeof m);
    check_hmac(k, 20, m, sizeof m, "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe");
    check_hmac(k, 131, (const uint8_t *)"Test Using Larger Than Block-Size Key - Hash Key First", 54, /* case 6 */
               "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54");
}

static void test_equal_ct(void **st)
{
    const uint8_t a[4] = {1, 2, 3, 4}, b[4] = {1, 2, 3, 5};
    (void)st;
    assert_true(sha256_equal_ct(a, a, 4));
    assert_false(sha256_equal_ct(a, b, 4));
    assert_true(sha256_equal_ct(a, b, 3));
}

/* ------------------------------------------------------------------ the path against a fake board */
typedef struct {
    int running;      /* a set runs and the law answers states */
    int safe;         /* what prx_safe_fn says */
    int applied;      /* sets applied */
    uint8_t file[64]; /* the last applied file */
    uint32_t len;
    int refuse;       /* 0, or the code the fake apply answers */
} board_t;

static int fake_safe(void *ctx)
{
    return ((board_t *)ctx)->safe;
}

static int fake_apply(void *ctx, const uint8_t *file, uint32_t len, int32_t *detail, char *err, size_t n)
{
    board_t *b = (board_t *)ctx;
    if (b->refuse) {
        *detail = -7;
        snprintf(err, n, "refused by the fake board");
        return b->refuse;
    }
    memcpy(b->file, file, len < sizeof b->file ? len : sizeof b->file);
    b->len = len;
    b->applied++;
    b->running = 1;
    return 0;
}

static const uint8_t KEY[32] = {0x10, 0x32, 0x54, 0x76, 0x98, 0xba, 0xdc, 0xfe, 1, 2, 3, 4, 5, 6, 7, 8,
                                9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24};

/* a signed set of a 40-byte "file" (the path does not read the file: the board's apply does) */
static uint32_t make_set(uint8_t *out, uint32_t version, const uint8_t *key, uint8_t fill)
{
    const uint32_t flen = 40u;
    uint32_t v[4] = {PRX_MAGIC, PRX_FORMAT, version, flen};
    uint32_t i;
    for (i = 0; i < 4u; ++i) {
        out[4 * i] = (uint8_t)v[i];
        out[4 * i + 1] = (uint8_t)(v[i] >> 8);
        out[4 * i + 2] = (uint8_t)(v[i] >> 16);
        out[4 * i + 3] = (uint8_t)(v[i] >> 24);
    }
    out[6] = out[7] = 0; /* key id 0 (the format is u16 at 4, the key id u16 at 6) */
    for (i = 0; i < flen; ++i) {
        out[PRX_HEAD + i] = (uint8_t)(fill + i);
    }
    param_rx_tag(key, 32, out, PRX_HEAD + flen, out + PRX_HEAD + flen);
    return PRX_HEAD + flen + PRX_TAG;
}

static int send_data(param_rx_t *r, const uint8_t *set, uint32_t n)
{
    uint32_t k;
    int replies = 0;
    for (k = 0; k * PRX_CHUNK < n; ++k) {
        uint8_t d[8] = {0};
        prx_reply_t o;
        uint32_t j;
        d[0] = (uint8_t)k;
        d[1] = (uint8_t)(k >> 8);
        for (j = 0; j < PRX_CHUNK && k * PRX_CHUNK + j < n; ++j) {
            d[2 + j] = set[k * PRX_CHUNK + j];
        }
        replies += param_rx_frame(r, PRX_ID_DATA, d, 8, &o);
    }
    return replies;
}

static int send_end(param_rx_t *r, uint32_t len, prx_reply_t *o)
{
    uint8_t d[8] = {(uint8_t)len, (uint8_t)(len >> 8), (uint8_t)(len >> 16), (uint8_t)(len >> 24), 0, 0, 0, 0};
    return param_rx_frame(r, PRX_ID_END, d, 8, o);
}

static int send_maint(param_rx_t *r, int enter, prx_reply_t *o)
{
    uint8_t d[8] = {(uint8_t)enter, 0, 0, 0, 0, 0, 0, 0};
    return param_rx_frame(r, PRX_ID_MAINT, d, 8, o);
}

static int staged_empty(const param_rx_t *r)
{
    size_t i;
    for (i = 0; i < sizeof r->have; ++i) {
        if (r->have[i] != 0u) {
            return 0;
        }
    }
    for (i = 0; i < sizeof r->buf; ++i) {
        if (r->buf[i] != 0u) {
            return 0;
        }
    }
    return 1;
}

static param_rx_t R;

/* a board with the key and no set yet (nothing runs: safe) */
static board_t running_board(void)
{
    board_t b;
    memset(&b, 0, sizeof b);
    b.safe = 1;
    param_rx_init(&R, KEY, 32, 0, fake_safe, fake_apply, NULL);
    return b;
}

static void accept_version(board_t *b, uint32_t version)
{
    prx_reply_t o;
    uint8_t set[128];
    const uint32_t n = make_set(set, version, KEY, (uint8_t)version);
    R.ctx = b;
    b->safe = 1;
    assert_int_equal(send_maint(&R, 1, &o), 1);
    assert_int_equal(o.code, PRX_MAINT_GRANTED);
    assert_int_equal(send_data(&R, set, n), 0);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_ACCEPTED);
    assert_true(staged_empty(&R));
    assert_false(R.maintenance);
    assert_int_equal(R.version, version);
    b->safe = 0; /* the law runs, in motion */
}

static void test_a_valid_set_in_maintenance_is_applied_once(void **st)
{
    board_t b = running_board();
    (void)st;
    accept_version(&b, 3);
    assert_int_equal(b.applied, 1);
    assert_int_equal(b.len, 40);
    assert_int_equal(b.file[0], 3);
    assert_int_equal(R.n.accepted, 1);
}

static void test_param_end_mid_motion_changes_nothing(void **st)
{
    board_t b = running_board();
    prx_reply_t o;
    uint8_t set[128];
    uint32_t n;
    (void)st;
    accept_version(&b, 3);
    n = make_set(set, 4, KEY, 0x55);
    /* a whole valid, newer set, but no maintenance: the data never staged, the end refused */
    assert_int_equal(send_data(&R, set, n), 0);
    assert_true(staged_empty(&R));
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_NOT_IN_MAINTENANCE);
    assert_int_equal(b.applied, 1);
    assert_int_equal(R.version, 3);
    assert_true(b.running);
    assert_int_equal(R.n.data_refused, (n + PRX_CHUNK - 1) / PRX_CHUNK);
    assert_int_equal(R.n.end_refused, 1);
    /* and the maintenance request itself is refused in motion */
    assert_int_equal(send_maint(&R, 1, &o), 1);
    assert_int_equal(o.code, PRX_MAINT_REFUSED);
    assert_false(R.maintenance);
    assert_int_equal(R.n.maint_refused, 1);
}

static void test_a_short_set_is_refused_and_the_buffer_cleared(void **st)
{
    board_t b = running_board();
    prx_reply_t o;
    uint8_t set[128];
    uint32_t n;
    (void)st;
    accept_version(&b, 3);
    b.safe = 1;
    n = make_set(set, 4, KEY, 0x55);
    assert_int_equal(send_maint(&R, 1, &o), 1);
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, 20, &o), 1); /* below header + smallest file + tag */
    assert_int_equal(o.code, PRX_FILE_REFUSED);
    assert_true(staged_empty(&R));
    assert_int_equal(b.applied, 1);
    assert_int_equal(R.version, 3);
    /* a length that claims more than was sent: chunks missing */
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, n + 60, &o), 1);
    assert_int_equal(o.code, PRX_MISSING);
    assert_true(staged_empty(&R));
    assert_int_equal(b.applied, 1);
}

static void test_a_repeated_param_end_applies_nothing(void **st)
{
    board_t b = running_board();
    prx_reply_t o;
    uint8_t set[128];
    uint32_t n;
    (void)st;
    accept_version(&b, 3);
    n = make_set(set, 3, KEY, 3);
    /* PARAM_END of the accepted set's length again: outside maintenance it is refused; in maintenance the
     * buffer was cleared after the accepted set, so nothing is there to re-apply */
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_NOT_IN_MAINTENANCE);
    b.safe = 1;
    assert_int_equal(send_maint(&R, 1, &o), 1);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_MISSING);
    assert_int_equal(b.applied, 1);
    assert_int_equal(R.version, 3);
}

static void test_a_replay_is_refused(void **st)
{
    board_t b = running_board();
    prx_reply_t o;
    uint8_t set[128];
    uint32_t n, v;
    (void)st;
    accept_version(&b, 3);
    b.safe = 1;
    for (v = 1; v <= 3; ++v) { /* an older set, and the same one again: both signed by the right key */
        n = make_set(set, v, KEY, (uint8_t)v);
        assert_int_equal(send_maint(&R, 1, &o), 1);
        send_data(&R, set, n);
        assert_int_equal(send_end(&R, n, &o), 1);
        assert_int_equal(o.code, PRX_NOT_NEWER);
        assert_int_equal(o.detail, 3);
        assert_true(staged_empty(&R));
    }
    assert_int_equal(b.applied, 1);
    assert_int_equal(R.version, 3);
    assert_int_equal(R.n.not_newer, 3);
}

static void test_a_wrong_tag_is_refused_before_the_file_is_read(void **st)
{
    board_t b = running_board();
    prx_reply_t o;
    uint8_t set[128], other[32];
    uint32_t n, i;
    (void)st;
    accept_version(&b, 3);
    b.safe = 1;
    for (i = 0; i < 32u; ++i) {
        other[i] = (uint8_t)(KEY[i] ^ (i == 31u ? 1u : 0u)); /* one bit of the key */
    }
    n = make_set(set, 9, other, 9);
    assert_int_equal(send_maint(&R, 1, &o), 1);
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_BAD_TAG);
    /* the right key's set with one byte of the file changed */
    n = make_set(set, 9, KEY, 9);
    set[PRX_HEAD + 5] ^= 0x80u;
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_BAD_TAG);
    /* and its version raised after signing */
    n = make_set(set, 9, KEY, 9);
    set[8] = 10;
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_BAD_TAG);
    assert_int_equal(b.applied, 1);
    assert_int_equal(R.version, 3);
    assert_int_equal(R.n.bad_tag, 3);
    assert_true(staged_empty(&R));
}

static void test_no_key_takes_no_set(void **st)
{
    board_t b;
    prx_reply_t o;
    uint8_t set[128], erased[32];
    uint32_t n;
    (void)st;
    memset(&b, 0, sizeof b);
    b.safe = 1;
    memset(erased, 0xFF, sizeof erased);
    param_rx_init(&R, erased, 32, 0, fake_safe, fake_apply, &b);
    assert_int_equal(R.key_len, 0);
    n = make_set(set, 1, erased, 1); /* even signed with the erased bytes as key */
    assert_int_equal(send_maint(&R, 1, &o), 1);
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_NO_KEY);
    assert_int_equal(b.applied, 0);
    param_rx_init(&R, KEY, 8, 0, fake_safe, fake_apply, &b); /* too short a key */
    assert_int_equal(R.key_len, 0);
}

static void test_a_refused_configuration_keeps_maintenance_and_leaving_resumes(void **st)
{
    board_t b = running_board();
    prx_reply_t o;
    uint8_t set[128];
    uint32_t n;
    (void)st;
    accept_version(&b, 3);
    b.safe = 1;
    b.refuse = PRX_CONFIG_REFUSED;
    n = make_set(set, 4, KEY, 4);
    assert_int_equal(send_maint(&R, 1, &o), 1);
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_CONFIG_REFUSED);
    assert_int_equal(o.detail, -7);
    assert_non_null(o.msg);
    assert_true(R.maintenance);
    assert_int_equal(R.version, 3); /* a refused set does not spend its version */
    assert_int_equal(send_maint(&R, 0, &o), 1);
    assert_int_equal(o.code, PRX_MAINT_LEFT);
    assert_false(R.maintenance);
    assert_int_equal(b.applied, 1);
}


/* what the store hook kept */
static uint8_t KEPT[128];
static uint32_t kept_len, kept_version, kept_calls;

static void fake_store(void *ctx, const uint8_t *set, uint32_t len, uint32_t version)
{
    (void)ctx;
    memcpy(KEPT, set, len < sizeof KEPT ? len : sizeof KEPT);
    kept_len = len;
    kept_version = version;
    kept_calls++;
}

static void test_only_an_accepted_set_is_kept(void **st)
{
    board_t b = running_board();
    prx_reply_t o;
    uint8_t set[128];
    uint32_t n;
    (void)st;
    kept_calls = 0u;
    param_rx_set_store(&R, fake_store);
    accept_version(&b, 4);
    assert_int_equal(kept_calls, 1);
    assert_int_equal(kept_version, 4);
    n = make_set(set, 4, KEY, 4);
    assert_int_equal(kept_len, n);
    assert_memory_equal(KEPT, set, n); /* the signed set as it came: header, file and tag */
    /* refused sets are not kept: a replay, a wrong tag, a configuration the board refuses */
    b.safe = 1;
    assert_int_equal(send_maint(&R, 1, &o), 1);
    n = make_set(set, 4, KEY, 9);
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_NOT_NEWER);
    set[PRX_HEAD] ^= 1u;
    n = make_set(set, 5, KEY, 9);
    set[PRX_HEAD + 3] ^= 0x40u;
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_BAD_TAG);
    b.refuse = PRX_CONFIG_REFUSED;
    n = make_set(set, 5, KEY, 9);
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_CONFIG_REFUSED);
    assert_int_equal(kept_calls, 1);
    param_rx_set_store(&R, NULL);
}

static void test_a_kept_set_boots_and_sets_the_version(void **st)
{
    board_t b;
    prx_reply_t o;
    uint8_t set[128], other[32];
    uint32_t n;
    (void)st;
    memset(&b, 0, sizeof b);
    param_rx_init(&R, KEY, 32, 0, fake_safe, fake_apply, &b);
    n = make_set(set, 6, KEY, 6);
    assert_int_equal(param_rx_boot(&R, set, n, &o), 0);
    assert_int_equal(b.applied, 1);
    assert_int_equal(b.file[0], 6);
    assert_int_equal(R.version, 6);
    assert_int_equal(R.n.booted, 1);
    assert_false(R.maintenance);
    /* after the boot an older or equal set is a replay */
    b.safe = 1;
    assert_int_equal(send_maint(&R, 1, &o), 1);
    n = make_set(set, 6, KEY, 1);
    send_data(&R, set, n);
    assert_int_equal(send_end(&R, n, &o), 1);
    assert_int_equal(o.code, PRX_NOT_NEWER);
    assert_int_equal(b.applied, 1);
    /* a kept set under another key (the device was re-provisioned), torn, or of version 0: not applied */
    memset(other, 0x5A, sizeof other);
    param_rx_init(&R, KEY, 32, 0, fake_safe, fake_apply, &b);
    n = make_set(set, 7, other, 7);
    assert_int_equal(param_rx_boot(&R, set, n, &o), PRX_BAD_TAG);
    n = make_set(set, 7, KEY, 7);
    set[n - 1] ^= 0x01u;
    assert_int_equal(param_rx_boot(&R, set, n, &o), PRX_BAD_TAG);
    n = make_set(set, 7, KEY, 7);
    assert_int_equal(param_rx_boot(&R, set, n - 1u, &o), PRX_FILE_REFUSED);
    n = make_set(set, 0, KEY, 7);
    assert_int_equal(param_rx_boot(&R, set, n, &o), PRX_FILE_REFUSED);
    assert_int_equal(b.applied, 1);
    assert_int_equal(R.version, 0);
    /* no key: nothing boots */
    param_rx_init(&R, NULL, 0, 0, fake_safe, fake_apply, &b);
    n = make_set(set, 7, KEY, 7);
    assert_int_equal(param_rx_boot(&R, set, n, &o), PRX_NO_KEY);
    assert_int_equal(b.applied, 1);
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_sha256_fips_examples),
        cmocka_unit_test(test_hmac_sha256_rfc4231),
        cmocka_unit_test(test_equal_ct),
        cmocka_unit_test(test_a_valid_set_in_maintenance_is_applied_once),
        cmocka_unit_test(test_param_end_mid_motion_changes_nothing),
        cmocka_unit_test(test_a_short_set_is_refused_and_the_buffer_cleared),
        cmocka_unit_test(test_a_repeated_param_end_applies_nothing),
        cmocka_unit_test(test_a_replay_is_refused),
        cmocka_unit_test(test_a_wrong_tag_is_refused_before_the_file_is_read),
        cmocka_unit_test(test_no_key_takes_no_set),
        cmocka_unit_test(test_a_refused_configuration_keeps_maintenance_and_leaving_resumes),
        cmocka_unit_test(test_only_an_accepted_set_is_kept),
        cmocka_unit_test(test_a_kept_set_boots_and_sets_the_version),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
