/* SHA-256 (FIPS 180-4, section 6.2) and HMAC (FIPS 198-1) over it. Names follow the standard:
 * W the message schedule, a..h the working variables, K the round constants, H the chaining value. */
#include "sha256.h"

#include <string.h>

/* FIPS 180-4 4.2.2: the first 32 bits of the fractional parts of the cube roots of the first 64 primes */
static const uint32_t K[64] = {
    0x428a2f98u, 0x71374491u, 0xb5c0fbcfu, 0xe9b5dba5u, 0x3956c25bu, 0x59f111f1u, 0x923f82a4u, 0xab1c5ed5u,
    0xd807aa98u, 0x12835b01u, 0x243185beu, 0x550c7dc3u, 0x72be5d74u, 0x80deb1feu, 0x9bdc06a7u, 0xc19bf174u,
    0xe49b69c1u, 0xefbe4786u, 0x0fc19dc6u, 0x240ca1ccu, 0x2de92c6fu, 0x4a7484aau, 0x5cb0a9dcu, 0x76f988dau,
    0x983e5152u, 0xa831c66du, 0xb00327c8u, 0xbf597fc7u, 0xc6e00bf3u, 0xd5a79147u, 0x06ca6351u, 0x14292967u,
    0x27b70a85u, 0x2e1b2138u, 0x4d2c6dfcu, 0x53380d13u, 0x650a7354u, 0x766a0abbu, 0x81c2c92eu, 0x92722c85u,
    0xa2bfe8a1u, 0xa81a664bu, 0xc24b8b70u, 0xc76c51a3u, 0xd192e819u, 0xd6990624u, 0xf40e3585u, 0x106aa070u,
    0x19a4c116u, 0x1e376c08u, 0x2748774cu, 0x34b0bcb5u, 0x391c0cb3u, 0x4ed8aa4au, 0x5b9cca4fu, 0x682e6ff3u,
    0x748f82eeu, 0x78a5636fu, 0x84c87814u, 0x8cc70208u, 0x90befffau, 0xa4506cebu, 0xbef9a3f7u, 0xc67178f2u};

static uint32_t rotr(uint32_t x, unsigned n)
{
    return (x >> n) | (x << (32u - n));
}

/* FIPS 180-4 6.2.2: one 512-bit block into H */
static void compress(uint32_t H[8], const uint8_t blk[SHA256_BLOCK])
{
    uint32_t W[64], a, b, c, d, e, f, g, h, T1, T2;
    unsigned t;
    for (t = 0; t < 16u; ++t) {
        W[t] = ((uint32_t)blk[4u * t] << 24) | ((uint32_t)blk[4u * t + 1u] << 16) | ((uint32_t)blk[4u * t + 2u] << 8) |
               (uint32_t)blk[4u * t + 3u];
    }
    for (t = 16; t < 64u; ++t) {
        const uint32_t s0 = rotr(W[t - 15u], 7) ^ rotr(W[t - 15u], 18) ^ (W[t - 15u] >> 3);   /* sigma0 (4.6) */
        const uint32_t s1 = rotr(W[t - 2u], 17) ^ rotr(W[t - 2u], 19) ^ (W[t - 2u] >> 10);    /* sigma1 (4.7) */
        W[t] = s1 + W[t - 7u] + s0 + W[t - 16u];
    }
    a = H[0];
    b = H[1];
    c = H[2];
    d = H[3];
    e = H[4];
    f = H[5];
    g = H[6];
    h = H[7];
    for (t = 0; t < 64u; ++t) {
        const uint32_t S1 = rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25);   /* Sigma1 (4.5) */
        const uint32_t ch = (e & f) ^ (~e & g);                     /* Ch (4.2) */
        const uint32_t S0 = rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22);   /* Sigma0 (4.4) */
        const uint32_t maj = (a & b) ^ (a & c) ^ (b & c);           /* Maj (4.3) */
        T1 = h + S1 + ch + K[t] + W[t];
        T2 = S0 + maj;
        h = g;
        g = f;
        f = e;
        e = d + T1;
        d = c;
        c = b;
        b = a;
        a = T1 + T2;
    }
    H[0] += a;
    H[1] += b;
    H[2] += c;
    H[3] += d;
    H[4] += e;
    H[5] += f;
    H[6] += g;
    H[7] += h;
}

void sha256_init(sha256_t *s)
{
    /* FIPS 180-4 5.3.3: H(0), the fractional parts of the square roots of the first 8 primes */
    static const uint32_t H0[8] = {0x6a09e667u, 0xbb67ae85u, 0x3c6ef372u, 0xa54ff53au,
                                   0x510e527fu, 0x9b05688cu, 0x1f83d9abu, 0x5be0cd19u};
    memcpy(s->h, H0, sizeof H0);
    s->fill = 0u;
    s->bytes = 0u;
}

void sha256_update(sha256_t *s, const uint8_t *data, size_t n)
{
    size_t i = 0;
    s->bytes += (uint64_t)n;
    while (i < n) {
        size_t take = SHA256_BLOCK - s->fill;
        if (take > n - i) {
            take = n - i;
        }
        memcpy(s->block + s->fill, data + i, take);
        s->fill += (uint32_t)take;
        i += take;
        if (s->fill == SHA256_BLOCK) {
            compress(s->h, s->block);
            s->fill = 0u;
        }
    }
}

void sha256_final(sha256_t *s, uint8_t digest[SHA256_DIGEST])
{
    /* FIPS 180-4 5.1.1: a 1 bit, zeros to 448 mod 512, the length in bits as 64 bits big-endian */
    const uint64_t bits = s->bytes * 8u;
    unsigned i;
    s->block[s->fill++] = 0x80u;
    if (s->fill > SHA256_BLOCK - 8u) {
        memset(s->block + s->fill, 0, SHA256_BLOCK - s->fill);
        compress(s->h, s->block);
        s->fill = 0u;
    }
    memset(s->block + s->fill, 0, SHA256_BLOCK - 8u - s->fill);
    for (i = 0; i < 8u; ++i) {
        s->block[SHA256_BLOCK - 1u - i] = (uint8_t)(bits >> (8u * i));
    }
    compress(s->h, s->block);
    for (i = 0; i < 8u; ++i) {
        digest[4u * i] = (uint8_t)(s->h[i] >> 24);
        digest[4u * i + 1u] = (uint8_t)(s->h[i] >> 16);
        digest[4u * i + 2u] = (uint8_t)(s->h[i] >> 8);
        digest[4u * i + 3u] = (uint8_t)s->h[i];
    }
    memset(s, 0, sizeof *s);
}

/* FIPS 198-1: HMAC(K, m) = H((K0 ^ opad) || H((K0 ^ ipad) || m)) */
void hmac_sha256_init(hmac_sha256_t *m, const uint8_t *key, size_t key_len)
{
    uint8_t pad[SHA256_BLOCK];
    unsigned i;
    memset(m->key_block, 0, sizeof m->key_block);
    if (key_len > SHA256_BLOCK) {
        sha256_init(&m->inner);
        sha256_update(&m->inner, key, key_len);
        sha256_final(&m->inner, m->key_block);
    } else if (key_len > 0u) {
        memcpy(m->key_block, key, key_len);
    }
    for (i = 0; i < SHA256_BLOCK; ++i) {
        pad[i] = (uint8_t)(m->key_block[i] ^ 0x36u);
    }
    sha256_init(&m->inner);
    sha256_update(&m->inner, pad, sizeof pad);
    memset(pad, 0, sizeof pad);
}

void hmac_sha256_update(hmac_sha256_t *m, const uint8_t *data, size_t n)
{
    sha256_update(&m->inner, data, n);
}

void hmac_sha256_final(hmac_sha256_t *m, uint8_t tag[SHA256_DIGEST])
{
    uint8_t pad[SHA256_BLOCK], ih[SHA256_DIGEST];
    sha256_t outer;
    unsigned i;
    sha256_final(&m->inner, ih);
    for (i = 0; i < SHA256_BLOCK; ++i) {
        pad[i] = (uint8_t)(m->key_block[i] ^ 0x5cu);
    }
    sha256_init(&outer);
    sha256_update(&outer, pad, sizeof pad);
    sha256_update(&outer, ih, sizeof ih);
    sha256_final(&outer, tag);
    memset(pad, 0, sizeof pad);
    memset(m->key_block, 0, sizeof m->key_block);
}

int sha256_equal_ct(const uint8_t *a, const uint8_t *b, size_t n)
{
    uint8_t diff = 0u;
    size_t i;
    for (i = 0; i < n; ++i) {
        diff = (uint8_t)(diff | (a[i] ^ b[i]));
    }
    return diff == 0u;
}
