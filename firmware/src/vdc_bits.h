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

#ifdef VDC_REAL_DOUBLE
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

#endif
