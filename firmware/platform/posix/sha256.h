/**
 * @file sha256.h
 * @brief SHA-256 (FIPS 180-4) and HMAC-SHA256 (RFC 2104, FIPS 198-1): the
 *        message authentication code of the board's parameter sets
 *        (param_rx.h). Plain C99, no heap, bounded loops, caller-owned
 *        state; the message is streamed in pieces of any length.
 *
 * Tested against FIPS 180-2's examples and RFC 4231's test cases
 * (tests/c/posix/test_param_rx.c) and against Python's hashlib/hmac on
 * random inputs (tests/python/test_param_path.py).
 */
#ifndef VDC_SHA256_H
#define VDC_SHA256_H
#include <stddef.h>
#include <stdint.h>

#define SHA256_BLOCK 64u
#define SHA256_DIGEST 32u

typedef struct {
    uint32_t h[8];               /* the chaining value H(i) */
    uint8_t block[SHA256_BLOCK]; /* the bytes of the block not yet compressed */
    uint32_t fill;               /* how many of them */
    uint64_t bytes;              /* the message length so far [bytes] */
} sha256_t;

void sha256_init(sha256_t *s);
void sha256_update(sha256_t *s, const uint8_t *data, size_t n);
void sha256_final(sha256_t *s, uint8_t digest[SHA256_DIGEST]);

typedef struct {
    sha256_t inner;
    uint8_t key_block[SHA256_BLOCK]; /* K0: the key, or its digest when longer than a block, zero-padded */
} hmac_sha256_t;

void hmac_sha256_init(hmac_sha256_t *m, const uint8_t *key, size_t key_len);
void hmac_sha256_update(hmac_sha256_t *m, const uint8_t *data, size_t n);
/** The tag; the key block is wiped after. */
void hmac_sha256_final(hmac_sha256_t *m, uint8_t tag[SHA256_DIGEST]);

/** 1 when the n bytes are equal; its time depends on n only, not on where they differ. */
int sha256_equal_ct(const uint8_t *a, const uint8_t *b, size_t n);
#endif
