// The fixed-point scalar's operations (vdc_qreal.h): Q31.32 in an int64_t. Magnitudes are worked on as unsigned
// integers and the sign put back, so every rounding is to nearest with ties away from zero. No floating point,
// no division instruction, every loop bounded; the same integer steps on the host and on every target.
#include "vdc/vdc_config.h"
#include "vdc/vdc_qreal.h"
extern "C" {
#include "vdc/vdc_q.h"
}

extern "C" {
uint32_t vdc_qreal_sat = 0u;
}

namespace {

constexpr int64_t QMAX = INT64_MAX;

struct u128 {
    uint64_t hi, lo;
};

uint64_t magnitude(int64_t v) { return (v < 0) ? (0u - (uint64_t)v) : (uint64_t)v; }

int64_t saturated(bool negative)
{
    ++vdc_qreal_sat;
    return negative ? -QMAX : QMAX;
}

// the signed value of magnitude m with the sign `negative`, saturated
int64_t with_sign(uint64_t m, bool negative)
{
    if (m > (uint64_t)QMAX) {
        return saturated(negative);
    }
    return negative ? -(int64_t)m : (int64_t)m;
}

// a b, the full 128 bits
u128 umul64(uint64_t a, uint64_t b)
{
    const uint64_t a0 = (uint32_t)a, a1 = a >> 32, b0 = (uint32_t)b, b1 = b >> 32;
    const uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    const uint64_t mid = (p00 >> 32) + (uint32_t)p01 + (uint32_t)p10;
    u128 r;
    r.lo = (mid << 32) | (uint32_t)p00;
    r.hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
    return r;
}

// a b with b < 2^32 (a of 128 bits; the product's bits beyond 128 are dropped: callers keep it below)
u128 umul128_32(u128 a, uint32_t b)
{
    const u128 lo = umul64(a.lo, b);
    u128 r;
    r.lo = lo.lo;
    r.hi = lo.hi + a.hi * b;
    return r;
}

u128 sub128(u128 a, u128 b)
{
    u128 r;
    r.lo = a.lo - b.lo;
    r.hi = a.hi - b.hi - ((a.lo < b.lo) ? 1u : 0u);
    return r;
}

// a >> n, n = 0 ... 127
u128 shr128(u128 a, uint32_t n)
{
    u128 r;
    if (n == 0u) {
        r = a;
    } else if (n < 64u) {
        r.lo = (a.lo >> n) | (a.hi << (64u - n));
        r.hi = a.hi >> n;
    } else {
        r.lo = a.hi >> (n - 64u);
        r.hi = 0u;
    }
    return r;
}

bool ge128(u128 a, u128 b) { return (a.hi > b.hi) || (a.hi == b.hi && a.lo >= b.lo); }

// the leading zeros of v != 0 (CLZ where the core has it, libgcc's routine where not)
uint32_t clz64(uint64_t v) { return (uint32_t)__builtin_clzll(v); }

// x ~ 2^61 / d31 for d31 in [2^30, 2^31) (the divisor's top 31 bits): the seed 48/17 - 32/17 m of m = d31 / 2^31
// in [0.5, 1) (relative error <= 1/17), then Newton x (2 - m x) three times, in Q2.30 (1/m in (1, 2]): relative
// error <= 2^-29, and the dropped last bit of d31 another 2^-30
uint32_t recip31(uint32_t d31)
{
    const uint64_t m = d31 >> 1;   // Q2.30: [2^29, 2^30)
    uint64_t x = 3031741621u - ((2021161081u * m) >> 30);
    for (int k = 0; k < 3; ++k) {
        const uint64_t mx = (m * x) >> 30;
        x = (x * (2147483648u - mx)) >> 30;
    }
    return (uint32_t)x;   // 1/m in Q2.30 = 2^61 / d31
}

}  // namespace

extern "C" {

uint32_t vdc_qreal_saturations(void) { return vdc_qreal_sat; }

int64_t vdc_qreal_mul_full(int64_t a, int64_t b)
{
    // floor(a b 2^-32 + 1/2) from the magnitude m = |a b|: (m + 2^31) >> 32 for a positive product,
    // -((m + 2^31 - 1) >> 32) for a negative one (its ties go up, toward zero)
    const bool negative = (a < 0) != (b < 0);
    u128 p = umul64(magnitude(a), magnitude(b));
    const uint64_t half = negative ? 0x7FFFFFFFu : 0x80000000u;
    p.hi += (p.lo + half < p.lo) ? 1u : 0u;
    p.lo += half;
    if ((p.hi >> 31) != 0u) {
        return saturated(negative);
    }
    return with_sign((p.hi << 32) | (p.lo >> 32), negative);
}

int64_t vdc_qreal_mul_c(int64_t a, int64_t b) { return vdc_qreal_mul(a, b); }
int64_t vdc_qreal_add_c(int64_t a, int64_t b) { return vdc_qreal_add(a, b); }
#if VDC_QREAL_HOST
int64_t vdc_qreal_from_double(double x) { return vdc_qreal(x).raw; }
#endif
int64_t vdc_qreal_sub_c(int64_t a, int64_t b) { return vdc_qreal_sub(a, b); }

uint32_t vdc_qreal_to_float_bits(int64_t r)
{
    // |r| 2^-32 = m 2^(p - 32) with m's top bit at p (0 ... 63): every value is a normal float (2^-32 ... 2^31)
    const uint64_t m = magnitude(r);
    uint32_t p, sh, exp_biased;
    uint64_t frac;
    if (m == 0u) {
        return 0u;
    }
    p = 63u - clz64(m);
    if (p <= 23u) {
        frac = m << (23u - p);       // exact: the 24-bit significand holds every bit
    } else {
        // round the significand to 24 bits, to nearest with ties to even (as a float conversion rounds)
        const uint64_t rest_mask = ((uint64_t)1u << (p - 23u)) - 1u;
        const uint64_t half = (uint64_t)1u << (p - 24u);
        sh = p - 23u;
        frac = m >> sh;
        if ((m & rest_mask) > half || ((m & rest_mask) == half && (frac & 1u) != 0u)) {
            ++frac;
            if (frac == ((uint64_t)1u << 24)) { // rounded up to the next power of two
                frac >>= 1;
                ++p;
            }
        }
    }
    exp_biased = p - 32u + 127u;
    return ((r < 0) ? 0x80000000u : 0u) | (exp_biased << 23) | (uint32_t)(frac & 0x7FFFFFu);
}

int64_t vdc_qreal_div_small_c(int64_t a, uint32_t n) { return vdc_qreal_div_small(a, n); }

int64_t vdc_qreal_div(int64_t a, int64_t b)
{
    const bool negative = (a < 0) != (b < 0);
    const uint64_t ua = magnitude(a), ub = magnitude(b);
    if (ub == 0u) {
        return saturated(a < 0);
    }
    // the quotient of N = |a| 2^32 by D = |b| reaches 2^63 exactly when |a| >= |b| 2^31
    if (ub < 0x100000000ull && ua >= (ub << 31)) {
        return saturated(negative);
    }
    // x ~ 2^61 / d31, d31 = the top 31 bits of D normalised (D = Dn 2^-s, Dn = d31 2^33 + rest), by recip31
    // (relative error <= 2^-28.4 with the truncations, 11 units of x at most); lowered by 32 so that
    // 1/D >= x 2^(s - 94): each step below then takes at most the remaining quotient, never more
    const uint32_t s = clz64(ub);
    const uint64_t dn = ub << s;
    const uint32_t x = recip31((uint32_t)(dn >> 33)) - 32u;
    u128 R;
    R.hi = ua >> 32;
    R.lo = ua << 32;
    uint64_t q = 0u;
    // each step takes all but a 2^-24.5 share of the remainder: 2^63 quotient units, then 2^39, then 2^15, then < 2
    const u128 D = {0u, ub};
    for (int k = 0; k < 3 && ge128(R, D); ++k) {   // fewer steps for a smaller quotient
        const uint64_t dq = shr128(umul128_32(R, x), 94u - s).lo;
        q += dq;
        R = sub128(R, umul64(dq, ub));
    }
    for (int k = 0; k < 4 && ge128(R, D); ++k) {   // the last units: R < D after
        ++q;
        R = sub128(R, D);
    }
    if (R.lo >= ub - R.lo) {   // 2 R >= D: round up (R < D < 2^64)
        ++q;
    }
    return with_sign(q, negative);
}

int64_t vdc_qreal_sqrt(int64_t x)
{
    if (x <= 0) {
        if (x < 0) {
            ++vdc_qreal_sat;
        }
        return 0;
    }
    // r = round(sqrt(M)), M = x 2^32. Seed: vdc_q.c's 32-bit square root of M's top bits, M = m 4^k with
    // m in [2^29, 2^31) (relative error <= 2^-27); one Newton step r = (r + M / r) / 2 (M / r = x / r in
    // Q31.32: vdc_qreal_div), then the last units by comparing r^2 with M
    const uint32_t bits = 96u - clz64((uint64_t)x);   // M's bit length, 33 ... 95
    const uint32_t k = (bits > 31u) ? ((bits - 30u) / 2u) : 0u;
    const u128 M = {(uint64_t)x >> 32, (uint64_t)x << 32};
    const int32_t m = (int32_t)shr128(M, 2u * k).lo;
    uint64_t r = ((uint64_t)(uint32_t)vdc_q_sqrt(m, 0, 15, nullptr)) << k >> 15;
    if (r == 0u) {
        r = 1u;
    }
    r = (r + (uint64_t)vdc_qreal_div(x, (int64_t)r)) / 2u;
    for (int i = 0; i < 4 && !ge128(M, umul64(r, r)); ++i) {   // r^2 > M: down
        --r;
    }
    for (int i = 0; i < 4 && ge128(M, umul64(r + 1u, r + 1u)); ++i) {   // (r + 1)^2 <= M: up
        ++r;
    }
    // round: M >= (r + 1/2)^2 = r^2 + r + 1/4 exactly when M - r^2 > r
    const u128 rest = sub128(M, umul64(r, r));
    if (rest.hi != 0u || rest.lo > r) {
        ++r;
    }
    return (int64_t)r;
}

int64_t vdc_qreal_exp(int64_t x)
{
    // exp(x) = 2^y, y = x log2(e) = n + f: 2^f = T[i] e^(z), i the top 4 bits of f, z = the rest times ln 2
    static const uint64_t T[16] = {   // round(2^(i/16) 2^32)
        4294967296u, 4485121744u, 4683695048u, 4891059943u, 5107605667u, 5333738689u, 5569883475u, 5816483285u,
        6074001000u, 6342919999u, 6623745059u, 6917003306u, 7223245206u, 7543045592u, 7877004752u, 8225749546u};
    const uint64_t LOG2E = 6653256548922161246u;   // round(log2(e) 2^62): y's error stays 1/2 LSB at every x
    const uint64_t LN2 = 2977044472u;               // round(ln(2) 2^32)
    if (x >= (int64_t)22 << 32) {   // e^22 > 2^31
        return saturated(false);
    }
    if (x < -((int64_t)24 << 32)) {   // e^-24 < 2^-33: below half an LSB
        return 0;
    }
    const u128 yp = umul64(magnitude(x), LOG2E);   // |x| < 2^37: the product below 2^100
    const uint64_t ym = ((yp.hi << 2) | (yp.lo >> 62)) + ((yp.lo >> 61) & 1u);
    const int64_t y = (x < 0) ? -(int64_t)ym : (int64_t)ym;
    const int64_t n = y >> 32;   // floor(y): -35 ... 31
    if (n >= 31) {
        return saturated(false);
    }
    if (n < -34) {
        return 0;
    }
    const uint64_t f = (uint64_t)y & 0xFFFFFFFFu;
    const uint64_t z = (((f & 0x0FFFFFFFu) * LN2) + 0x80000000u) >> 32;   // Q0.32, < ln(2) / 16
    // e^z by its Taylor polynomial to z^5 (remainder <= z^6 / 720 < 1e-11), Horner in Q0.32
    static const uint64_t C[6] = {4294967296u, 4294967296u, 2147483648u, 715827883u, 178956971u, 35791394u};
    uint64_t p = C[5];
    for (int k = 4; k >= 0; --k) {
        p = C[k] + (((z * p) + 0x80000000u) >> 32);
    }
    const u128 tp = umul64(T[f >> 28], p);
    const uint64_t mant = ((tp.hi << 32) | (tp.lo >> 32)) + ((tp.lo >> 31) & 1u);   // 2^f, Q31.32: [2^32, 2^33)
    if (n >= 0) {
        if (mant > ((uint64_t)QMAX >> (uint32_t)n)) {
            return saturated(false);
        }
        return (int64_t)(mant << (uint32_t)n);
    }
    const uint32_t sh = (uint32_t)(-n);
    return (int64_t)((mant + ((uint64_t)1u << (sh - 1u))) >> sh);
}

void vdc_qreal_sincos(int64_t a, int64_t *s, int64_t *c)
{
    // the phase in turns, Q0.32 modulo one turn: |a| 2^-32 / (2 pi) 2^32 = |a| K 2^-64, K = round(2^64 / (2 pi))
    const uint64_t K = 2935890503282001226ull;
    const u128 p = umul64(magnitude(a), K);
    uint32_t ph = (uint32_t)p.hi + (uint32_t)(p.lo >> 63);
    if (a < 0) {
        ph = 0u - ph;
    }
    vdc_q_t sq, cq;
    vdc_q_sincos_turn(ph, &sq, &cq);
    *s = (int64_t)sq * 4;   // Q1.30 to Q31.32
    *c = (int64_t)cq * 4;
}

}  // extern "C"
