/**
 * @file vdc_fastmath.h
 * @brief Single-precision sin, cos, atan2 and exp for the float build, written
 *        out in C (Cody-Waite range reduction, minimax polynomials of Cephes),
 *        so that the host's float build and every target compute the same bits
 *        and no libm code is needed on the target.
 *
 * Error bounds (tests/python/test_fastmath.py checks them against numpy in
 * double on dense grids):
 *   vdc_sinf, vdc_cosf: |err| <= 2.5e-7 for |x| <= 64 (the controller's angles
 *                       stay within +-4 pi); the reduction loses accuracy
 *                       beyond about 1e4
 *   vdc_atan2f:         |err| <= 3e-7 rad, every quadrant, signed zeros
 *   vdc_expf:           relative error <= 3e-7 for x in [-87, 88]; 0 below, +Inf above
 * NaN in gives NaN out (vdc_expf: NaN).
 */
#ifndef VDC_FASTMATH_H
#define VDC_FASTMATH_H

float vdc_sinf(float x);
float vdc_cosf(float x);
/** *s = vdc_sinf(x), *c = vdc_cosf(x), bit for bit, with one range reduction. */
void vdc_sincosf(float x, float *s, float *c);
float vdc_atan2f(float y, float x);
float vdc_expf(float x);

#endif
