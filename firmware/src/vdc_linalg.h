/**
 * @file vdc_linalg.h
 * @brief Small dense linear algebra (internal). Row-major, caller-owned
 *        storage, explicit dimensions, bounded loops, no allocation.
 */
#ifndef VDC_LINALG_H
#define VDC_LINALG_H

#include "vdc/vdc_config.h"
#include "vdc/vdc_math.h"

/* VDC_UNROLL, before a loop over the preset's fixed dimensions (arms, joints, task rows): GCC unrolls it
 * completely even at -Os. Only in a preset with fixed dimensions (VDC_FIXED_DIMS), where the bounds are
 * constants; elsewhere nothing, so a loop with a run-time bound is never unrolled with a remainder. Each use
 * was measured (docs/targets.md). */
#if VDC_FIXED_DIMS && defined(__GNUC__)
#define VDC_UNROLL _Pragma("GCC unroll 8")
#else
#define VDC_UNROLL
#endif

/* 3-vectors and 3x3 rotations (row-major R[3*r + c]) */
void vdc_m3_rotz(vdc_real c, vdc_real s, vdc_real out[9]);
void vdc_m3_identity(vdc_real out[9]);
/** 1 if R is orthonormal with det +1 within tol. */
int vdc_m3_is_rotation(const vdc_real R[9], vdc_real tol);
/** 0.5 * vee(A - A^T): orientation error of A = R_r R^T (small-angle). */
void vdc_m3_vee_skew(const vdc_real A[9], vdc_real out[3]);

/* general small matrices */
/** In-place Cholesky of SPD A (n x n, lower factor stored in A). Returns 0 on success, -1 if not SPD. */
int vdc_chol(vdc_real *A, int n);
/** Solve L L^T x = b with the factor from vdc_chol; b is overwritten with x. */
void vdc_chol_solve(const vdc_real *L, int n, vdc_real *b);
/** Solve A x = b by Gaussian elimination with partial pivoting (A and b overwritten). Returns 0, or -1 if a pivot is below tiny. */
int vdc_lu_solve(vdc_real *A, int n, vdc_real *b, vdc_real tiny);


/* The small 3-vector / 3x3 helpers are inline: they sit in every inner loop. */
static inline void vdc_v3_cross(const vdc_real a[3], const vdc_real b[3], vdc_real out[3])
{
    vdc_real x = a[1] * b[2] - a[2] * b[1];
    vdc_real y = a[2] * b[0] - a[0] * b[2];
    vdc_real z = a[0] * b[1] - a[1] * b[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

static inline vdc_real vdc_v3_dot(const vdc_real a[3], const vdc_real b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void vdc_m3_mul(const vdc_real A[9], const vdc_real B[9], vdc_real out[9])
{
    vdc_real t[9];
    int r, c;
    for (r = 0; r < 3; ++r) {
        for (c = 0; c < 3; ++c) {
            t[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
        }
    }
    for (r = 0; r < 9; ++r) {
        out[r] = t[r];
    }
}

static inline void vdc_m3_mul_tn(const vdc_real A[9], const vdc_real B[9], vdc_real out[9])
{
    vdc_real t[9];
    int r, c;
    for (r = 0; r < 3; ++r) {
        for (c = 0; c < 3; ++c) {
            t[3 * r + c] = A[r] * B[c] + A[3 + r] * B[3 + c] + A[6 + r] * B[6 + c];
        }
    }
    for (r = 0; r < 9; ++r) {
        out[r] = t[r];
    }
}

static inline void vdc_m3_mul_nt(const vdc_real A[9], const vdc_real B[9], vdc_real out[9])
{
    vdc_real t[9];
    int r, c;
    for (r = 0; r < 3; ++r) {
        for (c = 0; c < 3; ++c) {
            t[3 * r + c] = A[3 * r] * B[3 * c] + A[3 * r + 1] * B[3 * c + 1] + A[3 * r + 2] * B[3 * c + 2];
        }
    }
    for (r = 0; r < 9; ++r) {
        out[r] = t[r];
    }
}

static inline void vdc_m3_vec(const vdc_real A[9], const vdc_real x[3], vdc_real out[3])
{
    vdc_real a = A[0] * x[0] + A[1] * x[1] + A[2] * x[2];
    vdc_real b = A[3] * x[0] + A[4] * x[1] + A[5] * x[2];
    vdc_real c = A[6] * x[0] + A[7] * x[1] + A[8] * x[2];
    out[0] = a;
    out[1] = b;
    out[2] = c;
}

static inline void vdc_m3_tvec(const vdc_real A[9], const vdc_real x[3], vdc_real out[3])
{
    vdc_real a = A[0] * x[0] + A[3] * x[1] + A[6] * x[2];
    vdc_real b = A[1] * x[0] + A[4] * x[1] + A[7] * x[2];
    vdc_real c = A[2] * x[0] + A[5] * x[1] + A[8] * x[2];
    out[0] = a;
    out[1] = b;
    out[2] = c;
}

/** A B^T for A a rotation about z (A's entries 2, 5, 6, 7 zero, 8 one): vdc_m3_mul_nt less the products by
 *  those entries (the same values; a product by zero left out changes at most the sign of a zero sum) */
static inline void vdc_m3_mul_nt_rotz(const vdc_real A[9], const vdc_real B[9], vdc_real out[9])
{
    int c;
    for (c = 0; c < 3; ++c) {
        const vdc_real b0 = B[3 * c], b1 = B[3 * c + 1];
        out[c] = A[0] * b0 + A[1] * b1;
        out[3 + c] = A[3] * b0 + A[4] * b1;
        out[6 + c] = B[3 * c + 2];
    }
}

/** The gain of a first-order low-pass, backward Euler with time constant tau [s] over a step dt [s]: the filter is
 *  y += vdc_lowpass_gain(tau, dt) (x - y). In (0, 1] for tau >= 0 and dt > 0 (qd_tau, outer.d_tau). */
static inline vdc_real vdc_lowpass_gain(vdc_real tau, vdc_real dt)
{
    return dt / (tau + dt);
}

static inline vdc_real vdc_clamp(vdc_real x, vdc_real lo, vdc_real hi)
{
    if (x < lo) {
        return lo;
    }
    if (x > hi) {
        return hi;
    }
    return x;
}

/** t projected onto [lo, hi] (the adaptation laws (21) and line 11); *clamped set to 1 when it sat there. */
static inline vdc_real vdc_project(vdc_real t, vdc_real lo, vdc_real hi, uint32_t *clamped)
{
    if (t < lo) {
        *clamped = 1u;
        return lo;
    }
    if (t > hi) {
        *clamped = 1u;
        return hi;
    }
    return t;
}

static inline vdc_real vdc_sign_sat(vdc_real x, vdc_real eps)
{
    return vdc_clamp(x / eps, VDC_R(-1.0), VDC_R(1.0));
}

#endif
