/**
 * @file vdc_math.h
 * @brief The only place where the controller calls libm.
 *
 * Double build: libm. Float build: our own single-precision sin, cos, atan2
 * and exp (vdc_fastmath.h: stated error bounds, the same bits on the host
 * and on every target, no libm code on the target), and sqrtf, which the
 * targets compile to the FPU's VSQRT (-fno-math-errno). VDC_MATH_LIBM
 * selects libm's single-precision functions instead; VDC_MATH_CUSTOM a
 * target's own (vdc_math_custom.h). No double-precision code is linked in
 * the float build (checked with nm by `make firmware-check`).
 */
#ifndef VDC_MATH_H
#define VDC_MATH_H

#include "vdc_config.h"

#ifndef VDC_CFFI
#if defined(VDC_REAL_Q)
/* the fixed-point build: vdc_qreal.h's integer functions */
#define vdc_sin(x) vdc_qreal_sin_q(x)
#define vdc_cos(x) vdc_qreal_cos_q(x)
#define vdc_sincos(x, s, c) vdc_qreal_sincos_q((x), (s), (c))
#define vdc_sqrt(x) vdc_qreal_sqrt_q(x)
#define vdc_exp(x) vdc_qreal_exp_q(x)
#define vdc_fabs(x) vdc_qreal_fabs(x)
#else
#include <math.h>
#endif

#if defined(VDC_REAL_Q)
#elif defined(VDC_MATH_CUSTOM)
#include "vdc_math_custom.h"
#elif defined(VDC_REAL_DOUBLE)
#define vdc_sin(x) sin(x)
#define vdc_cos(x) cos(x)
#define vdc_sincos(x, s, c) (*(s) = sin(x), *(c) = cos(x))
#define vdc_sqrt(x) sqrt(x)
#define vdc_exp(x) exp(x)
#define vdc_fabs(x) fabs(x)
#define vdc_atan2(y, x) atan2((y), (x))
#elif defined(VDC_MATH_LIBM)
#define vdc_sin(x) sinf(x)
#define vdc_cos(x) cosf(x)
#define vdc_sincos(x, s, c) (*(s) = sinf(x), *(c) = cosf(x))
#define vdc_sqrt(x) sqrtf(x)
#define vdc_exp(x) expf(x)
#define vdc_fabs(x) fabsf(x)
#define vdc_atan2(y, x) atan2f((y), (x))
#else
#include "vdc_fastmath.h"
#define vdc_sin(x) vdc_sinf(x)
#define vdc_cos(x) vdc_cosf(x)
#define vdc_sincos(x, s, c) vdc_sincosf((x), (s), (c))
#define vdc_sqrt(x) sqrtf(x)
#define vdc_exp(x) vdc_expf(x)
#define vdc_fabs(x) fabsf(x)
#define vdc_atan2(y, x) vdc_atan2f((y), (x))
#endif
/* the saturated fixed-point operations so far, and since a count `base` of them: none in float and double */
#if defined(VDC_REAL_Q)
#define vdc_saturations() vdc_qreal_saturations()
#define vdc_saturations_since(base) (vdc_qreal_saturations() - (base))
#else
#define vdc_saturations() 0u
#define vdc_saturations_since(base) 0u
#endif
#ifndef vdc_sincos /* a custom math header without its own */
#define vdc_sincos(x, s, c) (*(s) = vdc_sin(x), *(c) = vdc_cos(x))
#endif

/** 1 if x is neither NaN nor +-Inf. Works without libm calls. */
#define vdc_isfinite(x) (((x) == (x)) && (((x) - (x)) == VDC_R(0.0)))

#define VDC_PI VDC_R(3.14159265358979323846)
/** 2 pi as its own literal: in fixed point 2 VDC_PI can lie one step off round(2 pi 2^32), the parameter table's
 *  bound (in float and double the two are the same bits) */
#define VDC_TWO_PI VDC_R(6.28318530717958647692)
#endif /* VDC_CFFI */

#endif /* VDC_MATH_H */
