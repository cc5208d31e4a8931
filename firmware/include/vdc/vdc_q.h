/**
 * @file vdc_q.h
 * @brief Q-format integer arithmetic for a core with no FPU: the operations a
 *        fixed-point build of the law is written with (docs/fixed-point.md).
 *
 * A value x of format Qi.f is the int32_t round(x 2^f), i + f = 31: from -2^i to
 * 2^i - 2^-f in steps of 2^-f. Each operation takes the fractional bits of its
 * operands and of its result (f, 0 ... 31) and rounds to nearest (ties away from
 * zero). A result beyond its format saturates to the format's limit and adds
 * one to *sat (sat may be NULL). No floating point, no division instruction, no
 * heap; every loop is bounded.
 *
 * Error bounds (tests/python/test_q.py checks them against exact integer
 * arithmetic and numpy in double, LSB = 2^-f of the result):
 *   vdc_q_mul, vdc_q_shift, vdc_q_add, vdc_q_sub: exact (the rounded result);
 *   vdc_q_recip: relative error <= 2^-28 of 1/d, plus one LSB of rounding;
 *   vdc_q_div:   vdc_q_recip's, then one rounding of the product;
 *   vdc_q_rsqrt: relative error <= 2^-28 of 1/sqrt(x), plus one LSB; x <= 0 saturates (counted);
 *   vdc_q_sqrt:  relative error <= 2^-27, plus one LSB; 0 for x = 0;
 *   vdc_q_sincos: |err| <= 3 + |a| / 8 LSB of Q1.30 (|a| in rad): the cubic interpolation's and the
 *                 roundings' 3 LSB, and the reduction modulo 2 pi (a 34-bit constant 1/(2 pi)),
 *                 whose error grows with the angle: 4 LSB (3.7e-9) at 8 rad.
 */
#ifndef VDC_Q_H
#define VDC_Q_H
#ifndef VDC_CFFI
#include <stdint.h>
#endif

typedef int32_t vdc_q_t;

#define VDC_Q_SINCOS_FRAC 30 /**< vdc_q_sincos's outputs are Q1.30 */

/** v saturated to int32 (counted in *sat when it saturates). */
vdc_q_t vdc_q_sat(int64_t v, uint32_t *sat);
/** a + b (both and the result in one format), saturated. */
vdc_q_t vdc_q_add(vdc_q_t a, vdc_q_t b, uint32_t *sat);
/** a - b, saturated. */
vdc_q_t vdc_q_sub(vdc_q_t a, vdc_q_t b, uint32_t *sat);
/** a of fa fractional bits in fr fractional bits, rounded, saturated. */
vdc_q_t vdc_q_shift(vdc_q_t a, int fa, int fr, uint32_t *sat);
/** a b: a of fa and b of fb fractional bits, the result of fr (fr <= fa + fb), rounded, saturated. */
vdc_q_t vdc_q_mul(vdc_q_t a, int fa, vdc_q_t b, int fb, int fr, uint32_t *sat);
/** 1 / d: d of fd fractional bits, the result of fr; d = 0 saturates (to the largest, with the sign of +0). */
vdc_q_t vdc_q_recip(vdc_q_t d, int fd, int fr, uint32_t *sat);
/** n / d in fr fractional bits: n times vdc_q_recip(d) (no division instruction). */
vdc_q_t vdc_q_div(vdc_q_t n, int fn, vdc_q_t d, int fd, int fr, uint32_t *sat);
/** 1 / sqrt(x): x of fx fractional bits, the result of fr; x <= 0 saturates. */
vdc_q_t vdc_q_rsqrt(vdc_q_t x, int fx, int fr, uint32_t *sat);
/** sqrt(x) in fr fractional bits; x <= 0 gives 0 (x < 0 counted in *sat). */
vdc_q_t vdc_q_sqrt(vdc_q_t x, int fx, int fr, uint32_t *sat);
/** *s = sin(a), *c = cos(a) in Q1.30, a [rad] of fa fractional bits. */
void vdc_q_sincos(vdc_q_t a, int fa, vdc_q_t *s, vdc_q_t *c);
/** *s = sin(2 pi ph 2^-32), *c = cos(.) in Q1.30: the phase ph in turns (Q0.32); |err| <= 3 LSB. */
void vdc_q_sincos_turn(uint32_t ph, vdc_q_t *s, vdc_q_t *c);

#endif
