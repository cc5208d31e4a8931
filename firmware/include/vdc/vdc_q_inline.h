/**
 * @file vdc_q_inline.h
 * @brief The Q-format multiply and add of vdc_q.h inline, with the shift a
 *        compile-time constant: the form a fixed-point law is written in, so
 *        that the compiler folds the format out of each operation
 *        (docs/fixed-point.md). Rounding: half up (add 2^(n - 1), then an
 *        arithmetic shift; GCC and Clang define >> of a negative value so);
 *        saturation as vdc_q.h, counted in *sat.
 */
#ifndef VDC_Q_INLINE_H
#define VDC_Q_INLINE_H
#include "vdc_q.h"

/** a b / 2^n, n = 1 ... 62 a constant, rounded half up, saturated */
static inline vdc_q_t vdc_q_mul_n(vdc_q_t a, vdc_q_t b, int n, uint32_t *sat)
{
    const int64_t r = (((int64_t)a * (int64_t)b) + ((int64_t)1 << (n - 1))) >> n;
    if (r > (int64_t)INT32_MAX || r < (int64_t)INT32_MIN) {
        ++*sat;
        return (r > 0) ? INT32_MAX : INT32_MIN;
    }
    return (vdc_q_t)r;
}

/** a + b, saturated */
static inline vdc_q_t vdc_q_add_n(vdc_q_t a, vdc_q_t b, uint32_t *sat)
{
    const int64_t r = (int64_t)a + (int64_t)b;
    if (r > (int64_t)INT32_MAX || r < (int64_t)INT32_MIN) {
        ++*sat;
        return (r > 0) ? INT32_MAX : INT32_MIN;
    }
    return (vdc_q_t)r;
}
#endif
