/**
 * @file vdc_bits.h
 * @brief A vdc_real's IEEE-754 bit pattern as an integer (internal): the finiteness test and the
 *        to-the-bit comparison of the input checks and monitors, without a floating-point compare.
 */
#ifndef VDC_BITS_H
#define VDC_BITS_H

#include <stdint.h>
#include <string.h>

#include "vdc/vdc_config.h"

#if defined(VDC_REAL_Q)
/* the fixed-point build: a value is its two's-complement integer, finite always, ordered as it reads */
typedef uint64_t vdc_bits_t;
static inline vdc_bits_t vdc_bits(vdc_real x) { return (vdc_bits_t)x.raw; }
static inline vdc_bits_t vdc_nonfinite_bits(vdc_real x) { (void)x; return 0u; }
static inline vdc_bits_t vdc_ordered(vdc_real x) { return (vdc_bits_t)x.raw; }
static inline vdc_bits_t vdc_abs_bits(vdc_real x) { return (x.raw < 0) ? ((vdc_bits_t)0u - (vdc_bits_t)x.raw) : (vdc_bits_t)x.raw; }
#define VDC_BITS_SIGN_SHIFT 63
#elif defined(VDC_REAL_DOUBLE)
typedef uint64_t vdc_bits_t;                  /* the size of vdc_real, by the same switch */
#define VDC_BITS_EXP 0x7FF0000000000000ull    /* the exponent field */
#define VDC_BITS_EXP_ONE 0x0010000000000000ull /* one in it */
#define VDC_BITS_SIGN_SHIFT 63
#else
typedef uint32_t vdc_bits_t;
#define VDC_BITS_EXP 0x7F800000u
#define VDC_BITS_EXP_ONE 0x00800000u
#define VDC_BITS_SIGN_SHIFT 31
#endif

#if !defined(VDC_REAL_Q)
/** x's bit pattern */
static inline vdc_bits_t vdc_bits(vdc_real x)
{
    vdc_bits_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

/** nonzero in the sign bit (>> VDC_BITS_SIGN_SHIFT) exactly when x is an infinity or a NaN: the exponent field
 *  all ones, and adding one to that field carries into the sign bit only then. OR-ed over the values checked. */
static inline vdc_bits_t vdc_nonfinite_bits(vdc_real x)
{
    return (vdc_bits(x) & VDC_BITS_EXP) + VDC_BITS_EXP_ONE;
}

/** x's bit pattern as an integer that orders as x does, two's complement read (the sign-magnitude pattern of a
 *  negative x with its magnitude bits flipped): a < b gives ordered(a) < ordered(b) for every a, b but -0 and +0
 *  (-0 orders below +0), and a NaN orders beyond the infinities of its sign. Compare as signed values, or test
 *  a range [lo, hi] as (vdc_bits_t)(ordered(x) - ordered(lo)) <= (vdc_bits_t)(ordered(hi) - ordered(lo)). */
static inline vdc_bits_t vdc_ordered(vdc_real x)
{
    const vdc_bits_t b = vdc_bits(x);
    return b ^ ((((vdc_bits_t)0u) - (b >> VDC_BITS_SIGN_SHIFT)) >> 1);
}

/** |x|'s bit pattern: for finite L >= 0, vdc_abs_bits(x) <= vdc_bits(L) exactly when |x| <= L (a NaN fails). */
static inline vdc_bits_t vdc_abs_bits(vdc_real x)
{
    return vdc_bits(x) & ((~((vdc_bits_t)0u)) >> 1);
}
#endif

#endif
