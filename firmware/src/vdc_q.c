/* Q-format integer arithmetic (vdc_q.h). The magnitudes are shifted as unsigned values and the sign put
 * back, so that every rounding is to nearest with ties away from zero and no signed value is shifted. */
#include "vdc/vdc_q.h"

#include <stddef.h>

#define Q30_ONE ((uint64_t)1073741824u) /* 1 in Q2.30 */

static vdc_q_t saturated(int positive, uint32_t *sat)
{
    if (sat != NULL) {
        ++*sat;
    }
    return positive ? INT32_MAX : INT32_MIN;
}

vdc_q_t vdc_q_sat(int64_t v, uint32_t *sat)
{
    vdc_q_t r;
    if (v > (int64_t)INT32_MAX) {
        r = saturated(1, sat);
    } else if (v < (int64_t)INT32_MIN) {
        r = saturated(0, sat);
    } else {
        r = (vdc_q_t)v;
    }
    return r;
}

/* |v| of a value whose magnitude fits 63 bits */
static uint64_t magnitude(int64_t v)
{
    return (v < 0) ? ((uint64_t)0u - (uint64_t)v) : (uint64_t)v;
}

/* v / 2^n rounded to nearest, ties away from zero (n = 1 ... 63) */
static int64_t round_shift(int64_t v, int n)
{
    const uint32_t sh = (uint32_t)n;
    const uint32_t below = sh - 1u;
    const uint64_t half = (uint64_t)1u << below;
    const uint64_t r = (magnitude(v) + half) >> sh;
    return (v < 0) ? -(int64_t)r : (int64_t)r;
}

/* v 2^n (n > 0) or v / 2^-n rounded (n < 0; 0 below n = -63), saturated to int32 */
static vdc_q_t scale(int64_t v, int n, uint32_t *sat)
{
    vdc_q_t r;
    if (n > 0) {
        /* |v| 2^n beyond 2^31 saturates: compare before shifting, so nothing overflows */
        const uint64_t mag = magnitude(v);
        if ((n >= 32) ? (mag != 0u) : (mag > ((uint64_t)0x80000000u >> (uint32_t)n))) {
            r = saturated(v > 0, sat);
        } else {
            const uint64_t shifted = mag << (uint32_t)n;
            const int64_t m = (int64_t)shifted;
            r = vdc_q_sat((v < 0) ? -m : m, sat);
        }
    } else if (n == 0) {
        r = vdc_q_sat(v, sat);
    } else if (n < -63) {
        r = 0; /* below half of the result's least bit */
    } else {
        r = vdc_q_sat(round_shift(v, -n), sat);
    }
    return r;
}

vdc_q_t vdc_q_add(vdc_q_t a, vdc_q_t b, uint32_t *sat)
{
    return vdc_q_sat((int64_t)a + (int64_t)b, sat);
}

vdc_q_t vdc_q_sub(vdc_q_t a, vdc_q_t b, uint32_t *sat)
{
    return vdc_q_sat((int64_t)a - (int64_t)b, sat);
}

vdc_q_t vdc_q_shift(vdc_q_t a, int fa, int fr, uint32_t *sat)
{
    return scale((int64_t)a, fr - fa, sat);
}

vdc_q_t vdc_q_mul(vdc_q_t a, int fa, vdc_q_t b, int fb, int fr, uint32_t *sat)
{
    return scale((int64_t)a * (int64_t)b, fr - fa - fb, sat);
}

/* the leading zeros of a non-zero 32-bit value */
static uint32_t clz32(uint32_t v)
{
    uint32_t n = 0u;
    uint32_t w = v;
    while ((w & 0x80000000u) == 0u) { /* bounded: v != 0, at most 31 steps */
        w <<= 1u;
        ++n;
    }
    return n;
}

/* 1/m for |d| = u 2^-fd: m = u 2^z / 2^32 in [0.5, 1) (z = clz(u)), so that 1/|d| = x 2^-30 2^(z - 32 + fd)
 * with x = 1/m in Q2.30, in (2^30, 2^31] */
static uint64_t recip_mantissa(uint32_t u, uint32_t *z)
{
    const uint64_t m = ((uint64_t)u << clz32(u)) >> 2u;   /* Q2.30: [2^29, 2^30) */
    uint64_t x;
    int k;
    *z = clz32(u);
    /* the seed 48/17 - 32/17 m (relative error <= 1/17), then Newton x (2 - m x) three times: 2^-30 */
    x = 3031741621u - ((2021161081u * m) >> 30u);
    for (k = 0; k < 3; ++k) {
        const uint64_t mx = (m * x) >> 30u;
        x = (x * ((2u * Q30_ONE) - mx)) >> 30u;
    }
    return x;
}

vdc_q_t vdc_q_recip(vdc_q_t d, int fd, int fr, uint32_t *sat)
{
    const uint32_t u = (d < 0) ? ((uint32_t)0u - (uint32_t)d) : (uint32_t)d;
    vdc_q_t r;
    if (u == 0u) {
        r = saturated(1, sat);
    } else {
        uint32_t z;
        const int64_t x = (int64_t)recip_mantissa(u, &z);
        r = scale((d < 0) ? -x : x, (fr - 30) + ((int)z - 32) + fd, sat);
    }
    return r;
}

vdc_q_t vdc_q_div(vdc_q_t n, int fn, vdc_q_t d, int fd, int fr, uint32_t *sat)
{
    const uint32_t u = (d < 0) ? ((uint32_t)0u - (uint32_t)d) : (uint32_t)d;
    vdc_q_t r;
    if (u == 0u) {
        r = saturated(n >= 0, sat);
    } else {
        /* n / d = n x 2^-30 2^(z - 32 + fd) 2^-fn: the mantissa's 31 bits kept, one rounding at the end */
        uint32_t z;
        const int64_t x = (int64_t)recip_mantissa(u, &z);
        r = scale((int64_t)n * ((d < 0) ? -x : x), ((fr - fn) - 30) + ((int)z - 32) + fd, sat);
    }
    return r;
}

/* 1/sqrt(m) for x = u 2^-fx: m = u 2^z / 2^32 in [0.25, 1) (z = clz(u) rounded down to even), so that
 * 1/sqrt(x) = y 2^-30 2^-h with y = 1/sqrt(m) in Q2.30, times sqrt(2) when 32 - z - fx is odd */
static uint64_t rsqrt_mantissa(uint32_t u, int fx, int *h)
{
    const uint32_t z = clz32(u) - (clz32(u) % 2u);
    const uint64_t m = ((uint64_t)u << z) >> 2u;          /* Q2.30: [2^28, 2^30) */
    int e = (32 - (int)z) - fx;                           /* x = m 2^e */
    uint64_t y;
    int k;
    /* the seed 2.134 - 1.22 m (relative error <= 8.7 %), then Newton y (3 - m y^2) / 2 four times */
    y = 2291382223u - ((1309965025u * m) >> 30u);
    for (k = 0; k < 4; ++k) {
        const uint64_t my2 = (m * ((y * y) >> 30u)) >> 30u;
        y = (y * ((3u * Q30_ONE) - my2)) >> 31u;
    }
    if ((e % 2) != 0) {                                   /* 2^(-e/2) = 2^(-(e + 1)/2) sqrt(2) */
        y = (y * 1518500250u) >> 30u;                     /* sqrt(2) in Q1.30 */
        e += 1;
    }
    *h = e / 2;
    return y;
}

vdc_q_t vdc_q_rsqrt(vdc_q_t x, int fx, int fr, uint32_t *sat)
{
    vdc_q_t r;
    if (x <= 0) {
        r = saturated(1, sat);
    } else {
        int h;
        const int64_t y = (int64_t)rsqrt_mantissa((uint32_t)x, fx, &h);
        r = scale(y, (fr - 30) - h, sat);
    }
    return r;
}

vdc_q_t vdc_q_sqrt(vdc_q_t x, int fx, int fr, uint32_t *sat)
{
    vdc_q_t r = 0;
    if (x < 0) {
        (void)saturated(0, sat); /* no square root: 0, counted */
    } else if (x > 0) {
        /* sqrt(x) = x / sqrt(x) = u 2^-fx y 2^-30 2^-h */
        int h;
        const int64_t y = (int64_t)rsqrt_mantissa((uint32_t)x, fx, &h);
        r = scale((int64_t)x * y, ((fr - fx) - 30) - h, sat);
    } else {
        r = 0;
    }
    return r;
}

/* sin of the phase i of 256 per turn (i = 0 ... 255), Q1.30, from the quarter wave */
static int64_t sin256(uint32_t i)
{
    /* sin(pi/2 j/64) in Q1.30, j = 0 ... 64: round(sin(.) 2^30) */
    static const int32_t QSIN[65] = {
        0, 26350943, 52686014, 78989349, 105245103, 131437462,
        157550647, 183568930, 209476638, 235258165, 260897982, 286380643,
        311690799, 336813204, 361732726, 386434353, 410903207, 435124548,
        459083786, 482766489, 506158392, 529245404, 552013618, 574449320,
        596538995, 618269338, 639627258, 660599890, 681174602, 701339000,
        721080937, 740388522, 759250125, 777654384, 795590213, 813046808,
        830013654, 846480531, 862437520, 877875009, 892783698, 907154608,
        920979082, 934248793, 946955747, 959092290, 970651112, 981625251,
        992008094, 1001793390, 1010975242, 1019548121, 1027506862, 1034846671,
        1041563127, 1047652185, 1053110176, 1057933813, 1062120190, 1065666786,
        1068571464, 1070832474, 1072448455, 1073418433, 1073741824
    };
    const uint32_t j = i % 64u;
    const uint32_t quadrant = (i / 64u) % 4u;
    const int64_t v = (int64_t)QSIN[((quadrant % 2u) == 0u) ? j : (64u - j)];
    return (quadrant < 2u) ? v : -v;
}

void vdc_q_sincos(vdc_q_t a, int fa, vdc_q_t *s, vdc_q_t *c)
{
    /* the phase in turns, Q0.32, taken modulo one turn by the wrap of uint32: a 2^-fa / (2 pi) 2^32 */
    const int64_t k_turn = 2734261102;                     /* round(2^34 / (2 pi)) */
    vdc_q_sincos_turn((uint32_t)(uint64_t)round_shift((int64_t)a * k_turn, fa + 2), s, c);
}

void vdc_q_sincos_turn(uint32_t ph, vdc_q_t *s, vdc_q_t *c)
{
    const uint32_t i = ph / 16777216u;                    /* the segment, 256 per turn */
    const uint32_t pos = (ph % 16777216u) * 64u;          /* the position in it, Q0.30 */
    const int64_t t = (int64_t)pos;
    /* cubic Hermite between the table's points, the derivatives from cos (the table a quarter on):
     * p(t) = h00 y0 + h10 H y0' + h01 y1 + h11 H y1', H = 2 pi / 256 */
    const int64_t step = 26353589;                         /* H = 2 pi / 256 in Q1.30 */
    const int64_t t2 = round_shift(t * t, 30);
    const int64_t t3 = round_shift(t2 * t, 30);
    const int64_t h00 = ((2 * t3) - (3 * t2)) + (int64_t)Q30_ONE;
    const int64_t h10 = (t3 - (2 * t2)) + t;
    const int64_t h01 = (3 * t2) - (2 * t3);
    const int64_t h11 = t3 - t2;
    const int64_t s0 = sin256(i);
    const int64_t s1 = sin256((i + 1u) % 256u);
    const int64_t c0 = sin256((i + 64u) % 256u);
    const int64_t c1 = sin256((i + 65u) % 256u);
    const int64_t ds0 = round_shift(step * c0, 30);
    const int64_t ds1 = round_shift(step * c1, 30);
    const int64_t dc0 = round_shift(step * s0, 30);
    const int64_t dc1 = round_shift(step * s1, 30);
    *s = (vdc_q_t)round_shift((((h00 * s0) + (h10 * ds0)) + (h01 * s1)) + (h11 * ds1), VDC_Q_SINCOS_FRAC);
    *c = (vdc_q_t)round_shift((((h00 * c0) - (h10 * dc0)) + (h01 * c1)) - (h11 * dc1), VDC_Q_SINCOS_FRAC);
}
