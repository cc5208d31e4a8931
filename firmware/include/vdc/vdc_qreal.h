/**
 * @file vdc_qreal.h
 * @brief The fixed-point scalar of the law (-DVDC_REAL_Q): a signed Q31.32 value in an int64_t.
 *
 * A value x is the integer r = round(x 2^32): from -2^31 to 2^31 - 2^-32 in steps of 2^-32 (2.3e-10). The
 * measured ranges (docs/fixed-point.md) need at most 15 integer bits and the parameters' ranges and the law's
 * sentinels up to 1e9 (30 bits); the smallest steps that matter (the filter's covariance, the adaptation's
 * increments) need a resolution finer than a 32-bit word leaves beside those, and 2^-32 is 2^10 finer than the
 * finest 32-bit format of the table. One format thus serves every field, as IQmath's GLOBAL_Q does, and the
 * law's one source needs no format written at each operation.
 *
 * In C++ (the fixed-point build compiles the law's C sources as C++) vdc_real is the class below, with the
 * arithmetic operators of the law: the source reads as in the float and double builds. In C it is a struct
 * holding the raw integer, so that C code cannot do arithmetic on it unawares; both have one int64_t's layout.
 *
 * The operations (vdc_qreal.cpp; tests/python/test_fixed_point.py checks each against exact integer and
 * rational arithmetic):
 *   +, -, unary -:  exact, saturated;
 *   *:              rounded to nearest (ties up), saturated: error <= 1/2 LSB;
 *   /:              rounded to nearest (ties away from zero), saturated, from a Newton reciprocal and exact
 *                   corrections (no division instruction): error <= 1/2 LSB; x / 0 saturates with x's sign;
 *   vdc_sqrt:       rounded to nearest: error <= 1/2 LSB; x < 0 gives 0 (counted);
 *   vdc_exp:        relative error <= 2^-30 plus 1 LSB; beyond the format saturates;
 *   vdc_sin/cos:    error <= 4 LSB of Q1.30 (4e-9): the quarter-wave table of vdc_q.c on the phase in turns;
 *   comparisons:    exact.
 * A result beyond the format saturates to its limit and adds one to the saturation counter
 * (vdc_qreal_saturations(); the controller reports it in vdc_diag_t.q_sat). Literals come through VDC_R, which
 * the compiler evaluates (consteval): the image holds no floating-point code. The host side (and only it)
 * converts from and to double explicitly, rounding to nearest and saturating.
 */
#ifndef VDC_QREAL_H
#define VDC_QREAL_H

#ifndef VDC_CFFI
#include <stdint.h>
#endif


#ifdef __cplusplus
extern "C" {
#endif
/** Saturations of the fixed-point operations since the start (wraps at 2^32). */
uint32_t vdc_qreal_saturations(void);
/** a b 2^-32, rounded to nearest (ties up: floor(a b 2^-32 + 1/2)) and saturated (the raw integers of two
 *  values): every operand. vdc_qreal_mul (C++, inline) gives the same, faster where both are below 2^14. */
int64_t vdc_qreal_mul_full(int64_t a, int64_t b);
/** The operators' multiply (C++'s inline vdc_qreal_mul below), callable from C: the same result. */
int64_t vdc_qreal_mul_c(int64_t a, int64_t b);
/** The operators' add and subtract (inline in C++), callable from C. */
int64_t vdc_qreal_add_c(int64_t a, int64_t b);
int64_t vdc_qreal_sub_c(int64_t a, int64_t b);
/** a / n for an integer n = 1 ... 65536 as the operators divide by such a constant (vdc_qreal_div_small below):
 *  vdc_qreal_div(a, n 2^32)'s result. */
int64_t vdc_qreal_div_small_c(int64_t a, uint32_t n);
/** a 2^32 / b, rounded to nearest and saturated. */
int64_t vdc_qreal_div(int64_t a, int64_t b);
/** sqrt(x) of a raw value, rounded; 0 for x <= 0 (x < 0 counted). */
int64_t vdc_qreal_sqrt(int64_t x);
/** exp(x) of a raw value, saturated. */
int64_t vdc_qreal_exp(int64_t x);
/** sin and cos of a raw angle [rad]. */
void vdc_qreal_sincos(int64_t a, int64_t *s, int64_t *c);
/** The IEEE-754 single-precision bits of a raw value, rounded to nearest (ties to even), with integer operations
 *  only (the image's messages carry floats; the host converts the same way, so both send the same bits). */
uint32_t vdc_qreal_to_float_bits(int64_t r);
#if VDC_QREAL_HOST
/** The host's conversion of a double (vdc_qreal's explicit constructor), callable from C. */
int64_t vdc_qreal_from_double(double x);
#endif
/** The saturation counter (read it with vdc_qreal_saturations()). */
extern uint32_t vdc_qreal_sat;
#ifdef __cplusplus
}
#endif

#ifndef __cplusplus
typedef struct {
    int64_t raw; /**< round(x 2^32) */
} vdc_qreal_c;
#else
extern "C++" {

/* the operators inline at every optimisation level (-Os would call them, a call costing as much as an add) */
#define VDC_QREAL_INLINE inline __attribute__((always_inline))

/* the integer types a vdc_qreal converts to (no <type_traits>: a bare-metal toolchain may ship no C++ library) */
template <typename T> struct vdc_qreal_int { static constexpr bool value = false; };
template <> struct vdc_qreal_int<signed char> { static constexpr bool value = true; };
template <> struct vdc_qreal_int<unsigned char> { static constexpr bool value = true; };
template <> struct vdc_qreal_int<short> { static constexpr bool value = true; };
template <> struct vdc_qreal_int<unsigned short> { static constexpr bool value = true; };
template <> struct vdc_qreal_int<int> { static constexpr bool value = true; };
template <> struct vdc_qreal_int<unsigned> { static constexpr bool value = true; };
template <> struct vdc_qreal_int<long> { static constexpr bool value = true; };
template <> struct vdc_qreal_int<unsigned long> { static constexpr bool value = true; };
template <> struct vdc_qreal_int<long long> { static constexpr bool value = true; };
template <> struct vdc_qreal_int<unsigned long long> { static constexpr bool value = true; };
template <bool B> struct vdc_qreal_enable {};
template <> struct vdc_qreal_enable<true> { typedef int type; };

/** a + b, saturated */
VDC_QREAL_INLINE int64_t vdc_qreal_add(int64_t a, int64_t b)
{
    int64_t r;
    if (__builtin_add_overflow(a, b, &r)) {
        ++vdc_qreal_sat;
        r = (a < 0) ? -INT64_MAX : INT64_MAX;
    }
    return r;
}
/** a b 2^-32 as vdc_qreal_mul_full: inline where |a|, |b| < 2^14 (the product below 2^28 cannot saturate; the
 *  measured ranges need at most 2^12, docs/fixed-point.md), the full routine otherwise */
inline int64_t vdc_qreal_mul(int64_t a, int64_t b)
{
    const int32_t ah = (int32_t)(a >> 32), bh = (int32_t)(b >> 32);
    const uint32_t al = (uint32_t)a, bl = (uint32_t)b;
    if ((((uint32_t)ah + 0x4000u) | ((uint32_t)bh + 0x4000u)) >= 0x8000u) {
        return vdc_qreal_mul_full(a, b);
    }
    /* a b = ah bh 2^64 + (ah bl + al bh) 2^32 + al bl; + 2^31, then the bits from 32 on (arithmetic shift) */
    const uint64_t low = (uint64_t)al * bl + 0x80000000u;
    return (int64_t)((uint64_t)(int64_t)(ah * bh) << 32) + (int64_t)ah * (int64_t)bl + (int64_t)bh * (int64_t)al +
           (int64_t)(low >> 32);
}

/** a / n, n = 1 ... 65536 (a raw, n an integer): vdc_qreal_div(a, n 2^32) exactly (rounded to nearest, ties away
 *  from zero), by a multiply with floor((2^64 - 1) / n) and at most three corrections; for a constant n the
 *  compiler folds the reciprocal, and a power of two is a shift */
inline int64_t vdc_qreal_div_small(int64_t a, uint32_t n)
{
    const uint64_t x = (a < 0) ? ((uint64_t)0u - (uint64_t)a) : (uint64_t)a;
    uint64_t q, r;
    if ((n & (n - 1u)) == 0u) {
        const uint32_t k = (uint32_t)__builtin_ctz(n);
        q = x >> k;
        r = x & ((uint64_t)n - 1u);
    } else {
        const uint64_t m = UINT64_MAX / n;   /* floor((2^64 - 1) / n) <= 2^64 / n: q below starts at most 2 under */
        const uint64_t x0 = (uint32_t)x, x1 = x >> 32, m0 = (uint32_t)m, m1 = m >> 32;
        const uint64_t mid = ((x0 * m0) >> 32) + (uint32_t)(x0 * m1) + (uint32_t)(x1 * m0);
        q = x1 * m1 + ((x0 * m1) >> 32) + ((x1 * m0) >> 32) + (mid >> 32);   /* floor(x m 2^-64) */
        r = x - q * n;
        for (int i = 0; i < 3 && r >= n; ++i) {
            ++q;
            r -= n;
        }
    }
    q += (r >= (uint64_t)n - r) ? 1u : 0u;   /* 2 r >= n: away from zero */
    if (q > (uint64_t)INT64_MAX) {            /* only a = -2^63 over 1: beyond the format, as vdc_qreal_div */
        ++vdc_qreal_sat;
        return (a < 0) ? -INT64_MAX : INT64_MAX;
    }
    return (a < 0) ? -(int64_t)q : (int64_t)q;
}

/** a - b, saturated */
VDC_QREAL_INLINE int64_t vdc_qreal_sub(int64_t a, int64_t b)
{
    int64_t r;
    if (__builtin_sub_overflow(a, b, &r)) {
        ++vdc_qreal_sat;
        r = (a < 0) ? -INT64_MAX : INT64_MAX;
    }
    return r;
}

/** The literal x as a raw Q31.32 integer, rounded to nearest; the compiler evaluates it. */
consteval int64_t vdc_qreal_lit(double x)
{
    const double s = x * 4294967296.0;
    const double h = (s < 0.0) ? (s - 0.5) : (s + 0.5);
    int64_t beyond_q31_32 = 1;
    if (!(h < 9223372036854775807.0 && h > -9223372036854775807.0)) {
        beyond_q31_32 = 0;   /* the division below is then no constant expression: the literal does not compile */
    }
    return (int64_t)h / beyond_q31_32;
}

class vdc_qreal {
public:
    int64_t raw; /**< round(x 2^32) */

    vdc_qreal() = default;
    /** an integer: exact (|n| < 2^31), saturated beyond */
    constexpr vdc_qreal(int n) : raw(from_int((int64_t)n)) {}
    constexpr vdc_qreal(unsigned n) : raw(from_int((int64_t)n)) {}
    constexpr vdc_qreal(long n) : raw(from_int((int64_t)n)) {}
    constexpr vdc_qreal(unsigned long n) : raw(from_int((int64_t)n)) {}
    constexpr vdc_qreal(long long n) : raw(from_int((int64_t)n)) {}
    constexpr vdc_qreal(unsigned long long n) : raw(from_int((n > 0x7FFFFFFFull) ? (int64_t)0x80000000 : (int64_t)n)) {}

    static constexpr vdc_qreal from_raw(int64_t r)
    {
        vdc_qreal q{};
        q.raw = r;
        return q;
    }
#if VDC_QREAL_HOST
    /** host only (the plant's side of the interface): round to nearest (ties away from zero), saturate; NaN to
     *  the format's limit, which every input range of the controller refuses (a NaN sensor value is not lost) */
    explicit vdc_qreal(double x) : raw(from_double(x)) {}
    explicit vdc_qreal(float x) : raw(from_double((double)x)) {}
    explicit operator double() const { return (double)raw * (1.0 / 4294967296.0); }
    static int64_t from_double(double x)
    {
        const double s = x * 4294967296.0;
        if (!(s == s)) {
            return INT64_MAX;
        }
        if (s >= 9223372036854775807.0) {
            return INT64_MAX;
        }
        if (s <= -9223372036854775807.0) {
            return -INT64_MAX;
        }
        return (int64_t)((s < 0.0) ? (s - 0.5) : (s + 0.5));
    }
#endif
    /** to float, rounded to nearest (ties to even) by integer operations (vdc_qreal_to_float_bits): on the host
     *  as on a core with no FPU, where a float is a 32-bit word moved, never computed */
    explicit operator float() const
    {
        const uint32_t b = vdc_qreal_to_float_bits(raw);
        float f;
        __builtin_memcpy(&f, &b, sizeof f);
        return f;
    }
    /** to an integer type: truncated toward zero, as C converts a float */
    template <typename T, typename vdc_qreal_enable<vdc_qreal_int<T>::value>::type = 0>
    explicit constexpr operator T() const
    {
        const uint64_t m = (raw < 0) ? ((uint64_t)0u - (uint64_t)raw) : (uint64_t)raw;
        return (T)((raw < 0) ? -(int64_t)(m >> 32) : (int64_t)(m >> 32));
    }
    explicit constexpr operator bool() const { return raw != 0; }

    VDC_QREAL_INLINE vdc_qreal &operator+=(vdc_qreal b) { raw = vdc_qreal_add(raw, b.raw); return *this; }
    VDC_QREAL_INLINE vdc_qreal &operator-=(vdc_qreal b) { raw = vdc_qreal_sub(raw, b.raw); return *this; }
    vdc_qreal &operator*=(vdc_qreal b) { raw = vdc_qreal_mul(raw, b.raw); return *this; }
    VDC_QREAL_INLINE vdc_qreal &operator/=(vdc_qreal b) { raw = vdc_qreal_div(raw, b.raw); return *this; }

private:
    static constexpr int64_t from_int(int64_t n)
    {
        return (n > 0x7FFFFFFF) ? INT64_MAX : ((n < -0x7FFFFFFF) ? -INT64_MAX : (int64_t)((uint64_t)n << 32));
    }
};

VDC_QREAL_INLINE vdc_qreal operator+(vdc_qreal a, vdc_qreal b) { return vdc_qreal::from_raw(vdc_qreal_add(a.raw, b.raw)); }
VDC_QREAL_INLINE vdc_qreal operator-(vdc_qreal a, vdc_qreal b) { return vdc_qreal::from_raw(vdc_qreal_sub(a.raw, b.raw)); }
inline vdc_qreal operator*(vdc_qreal a, vdc_qreal b) { return vdc_qreal::from_raw(vdc_qreal_mul(a.raw, b.raw)); }
VDC_QREAL_INLINE vdc_qreal operator/(vdc_qreal a, vdc_qreal b)
{
    /* a constant whole divisor (the law's / VDC_R(2.0), / VDC_R(3.0)): vdc_qreal_div_small, the same result */
    if (__builtin_constant_p(b.raw) && b.raw > 0 && (b.raw & 0xFFFFFFFF) == 0 && b.raw <= ((int64_t)65536 << 32)) {
        return vdc_qreal::from_raw(vdc_qreal_div_small(a.raw, (uint32_t)(b.raw >> 32)));
    }
    return vdc_qreal::from_raw(vdc_qreal_div(a.raw, b.raw));
}
VDC_QREAL_INLINE constexpr vdc_qreal operator-(vdc_qreal a) { return vdc_qreal::from_raw((a.raw == INT64_MIN) ? INT64_MAX : -a.raw); }
inline constexpr vdc_qreal operator+(vdc_qreal a) { return a; }
VDC_QREAL_INLINE constexpr bool operator<(vdc_qreal a, vdc_qreal b) { return a.raw < b.raw; }
VDC_QREAL_INLINE constexpr bool operator>(vdc_qreal a, vdc_qreal b) { return a.raw > b.raw; }
VDC_QREAL_INLINE constexpr bool operator<=(vdc_qreal a, vdc_qreal b) { return a.raw <= b.raw; }
VDC_QREAL_INLINE constexpr bool operator>=(vdc_qreal a, vdc_qreal b) { return a.raw >= b.raw; }
VDC_QREAL_INLINE constexpr bool operator==(vdc_qreal a, vdc_qreal b) { return a.raw == b.raw; }
VDC_QREAL_INLINE constexpr bool operator!=(vdc_qreal a, vdc_qreal b) { return a.raw != b.raw; }

VDC_QREAL_INLINE vdc_qreal vdc_qreal_fabs(vdc_qreal x) { return (x.raw < 0) ? -x : x; }
inline vdc_qreal vdc_qreal_sqrt_q(vdc_qreal x) { return vdc_qreal::from_raw(vdc_qreal_sqrt(x.raw)); }
inline vdc_qreal vdc_qreal_exp_q(vdc_qreal x) { return vdc_qreal::from_raw(vdc_qreal_exp(x.raw)); }
inline void vdc_qreal_sincos_q(vdc_qreal a, vdc_qreal *s, vdc_qreal *c) { vdc_qreal_sincos(a.raw, &s->raw, &c->raw); }
inline vdc_qreal vdc_qreal_sin_q(vdc_qreal a)
{
    vdc_qreal s, c;
    vdc_qreal_sincos(a.raw, &s.raw, &c.raw);
    return s;
}
inline vdc_qreal vdc_qreal_cos_q(vdc_qreal a)
{
    vdc_qreal s, c;
    vdc_qreal_sincos(a.raw, &s.raw, &c.raw);
    return c;
}

} /* extern "C++" */
#endif /* __cplusplus */

#endif /* VDC_QREAL_H */
