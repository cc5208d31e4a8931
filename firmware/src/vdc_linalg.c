#include "vdc_linalg.h"








void vdc_m3_rotz(vdc_real c, vdc_real s, vdc_real out[9])
{
    out[0] = c;           out[1] = -s;          out[2] = VDC_R(0.0);
    out[3] = s;           out[4] = c;           out[5] = VDC_R(0.0);
    out[6] = VDC_R(0.0);  out[7] = VDC_R(0.0);  out[8] = VDC_R(1.0);
}

void vdc_m3_identity(vdc_real out[9])
{
    vdc_m3_rotz(VDC_R(1.0), VDC_R(0.0), out);
}

int vdc_m3_is_rotation(const vdc_real R[9], vdc_real tol)
{
    vdc_real RtR[9];
    vdc_real det;
    int i;
    for (i = 0; i < 9; ++i) {
        if (!vdc_isfinite(R[i])) {
            return 0;
        }
    }
    vdc_m3_mul_tn(R, R, RtR);
    for (i = 0; i < 9; ++i) {
        vdc_real e = RtR[i] - (((i % 4) == 0) ? VDC_R(1.0) : VDC_R(0.0));
        if (vdc_fabs(e) > tol) {
            return 0;
        }
    }
    det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
          R[2] * (R[3] * R[7] - R[4] * R[6]);
    return (vdc_fabs(det - VDC_R(1.0)) <= tol) ? 1 : 0;
}

void vdc_m3_vee_skew(const vdc_real A[9], vdc_real out[3])
{
    out[0] = VDC_R(0.5) * (A[7] - A[5]);
    out[1] = VDC_R(0.5) * (A[2] - A[6]);
    out[2] = VDC_R(0.5) * (A[3] - A[1]);
}

int vdc_chol(vdc_real *A, int n)
{
    int i, j, k;
    for (j = 0; j < n; ++j) {
        vdc_real d = A[j * n + j];
        for (k = 0; k < j; ++k) {
            d -= A[j * n + k] * A[j * n + k];
        }
        if (!(d > VDC_R(0.0)) || !vdc_isfinite(d)) {
            return -1;
        }
        d = vdc_sqrt(d);
        A[j * n + j] = d;
        for (i = j + 1; i < n; ++i) {
            vdc_real s = A[i * n + j];
            for (k = 0; k < j; ++k) {
                s -= A[i * n + k] * A[j * n + k];
            }
            A[i * n + j] = s / d;
        }
    }
    return 0;
}

void vdc_chol_solve(const vdc_real *L, int n, vdc_real *b)
{
    int i, k;
    for (i = 0; i < n; ++i) { /* L y = b */
        vdc_real s = b[i];
        for (k = 0; k < i; ++k) {
            s -= L[i * n + k] * b[k];
        }
        b[i] = s / L[i * n + i];
    }
    for (i = n - 1; i >= 0; --i) { /* L^T x = y */
        vdc_real s = b[i];
        for (k = i + 1; k < n; ++k) {
            s -= L[k * n + i] * b[k];
        }
        b[i] = s / L[i * n + i];
    }
}

int vdc_lu_solve(vdc_real *A, int n, vdc_real *b, vdc_real tiny)
{
    int i, j, k;
    for (k = 0; k < n; ++k) {
        int piv = k;
        vdc_real best = vdc_fabs(A[k * n + k]);
        for (i = k + 1; i < n; ++i) {
            vdc_real v = vdc_fabs(A[i * n + k]);
            if (v > best) {
                best = v;
                piv = i;
            }
        }
        if (!(best > tiny)) {
            return -1;
        }
        if (piv != k) {
            for (j = 0; j < n; ++j) {
                vdc_real t = A[k * n + j];
                A[k * n + j] = A[piv * n + j];
                A[piv * n + j] = t;
            }
            {
                vdc_real t = b[k];
                b[k] = b[piv];
                b[piv] = t;
            }
        }
        for (i = k + 1; i < n; ++i) {
            vdc_real f = A[i * n + k] / A[k * n + k];
            for (j = k; j < n; ++j) {
                A[i * n + j] -= f * A[k * n + j];
            }
            b[i] -= f * b[k];
        }
    }
    for (i = n - 1; i >= 0; --i) {
        vdc_real s = b[i];
        for (j = i + 1; j < n; ++j) {
            s -= A[i * n + j] * b[j];
        }
        b[i] = s / A[i * n + i];
    }
    return 0;
}


