#include "vdc/vdc_fsep.h"
#include "vdc_linalg.h"

vdc_status_t vdc_fsep_step(uint8_t m_, const vdc_real *Joa, const vdc_real *Job, const vdc_real *F, vdc_real *FE,
                           vdc_real *FI)
{
    const int m = (int)m_;
    vdc_real A[VDC_TASK_MAX * VDC_TASK_MAX]; /* J_o^T J_o */
    vdc_real y[VDC_TASK_MAX];                /* J_o^T F, then (J_o^T J_o)^{-1} J_o^T F */
    int r, c, k;
    if (Joa == NULL || Job == NULL || F == NULL || FE == NULL || FI == NULL) {
        return VDC_ERR_NULL;
    }
    if (m < 1 || m > VDC_TASK_MAX) {
        return VDC_ERR_DIM;
    }
    for (r = 0; r < m; ++r) {
        vdc_real acc = VDC_R(0.0);
        for (c = 0; c < m; ++c) {
            vdc_real a = VDC_R(0.0);
            for (k = 0; k < m; ++k) {
                a += Joa[k * m + r] * Joa[k * m + c] + Job[k * m + r] * Job[k * m + c];
            }
            A[r * m + c] = a;
        }
        for (k = 0; k < m; ++k) {
            acc += Joa[k * m + r] * F[k] + Job[k * m + r] * F[m + k];
        }
        y[r] = acc;
    }
    if (vdc_chol(A, m) != 0) {
        return VDC_ERR_SINGULAR;
    }
    vdc_chol_solve(A, m, y);
    for (r = 0; r < m; ++r) { /* Eq. (18), (17) */
        vdc_real ea = VDC_R(0.0), eb = VDC_R(0.0);
        for (c = 0; c < m; ++c) {
            ea += Joa[r * m + c] * y[c];
            eb += Job[r * m + c] * y[c];
        }
        FE[r] = ea;
        FE[m + r] = eb;
        FI[r] = F[r] - ea;
        FI[m + r] = F[m + r] - eb;
    }
    return VDC_OK;
}

vdc_status_t vdc_fsep_planar(const vdc_real R_obj[9], const vdc_real r_a[3], const vdc_real r_b[3], const vdc_real *F,
                             vdc_real *FE, vdc_real *FI)
{
    /* J_o,k = [1 0 a_k; 0 1 b_k; 0 0 1] with (a_k, b_k) = (-y, x) of R_obj r_k (Eqs. (7)-(8), rows x, y, theta_z) */
    vdc_real a[2], b[2], A13, A23, x0, x1, x2;
    const vdc_real *r[2];
    int k;
    if (R_obj == NULL || r_a == NULL || r_b == NULL || F == NULL || FE == NULL || FI == NULL) {
        return VDC_ERR_NULL;
    }
    r[0] = r_a;
    r[1] = r_b;
    VDC_UNROLL
    for (k = 0; k < 2; ++k) {
        a[k] = -(R_obj[3] * r[k][0] + R_obj[4] * r[k][1] + R_obj[5] * r[k][2]);
        b[k] = R_obj[0] * r[k][0] + R_obj[1] * r[k][1] + R_obj[2] * r[k][2];
    }
    /* J_o^T J_o = [2 0 A13; 0 2 A23; A13 A23 A33] and y = J_o^T F; eliminating x0, x1 leaves
     * (A33 - (A13^2 + A23^2) / 2) x2 = y2 - (A13 y0 + A23 y1) / 2, whose factor is
     * 2 + ((a_a - a_b)^2 + (b_a - b_b)^2) / 2 >= 2: no singular case */
    A13 = a[0] + a[1];
    A23 = b[0] + b[1];
    {
        const vdc_real y0 = F[0] + F[3], y1 = F[1] + F[4];
        const vdc_real y2 = a[0] * F[0] + b[0] * F[1] + F[2] + a[1] * F[3] + b[1] * F[4] + F[5];
        const vdc_real da = a[0] - a[1], db = b[0] - b[1];
        const vdc_real den = VDC_R(2.0) + VDC_R(0.5) * (da * da + db * db);
        x2 = (y2 - VDC_R(0.5) * (A13 * y0 + A23 * y1)) / den;
        x0 = VDC_R(0.5) * (y0 - A13 * x2);
        x1 = VDC_R(0.5) * (y1 - A23 * x2);
    }
    VDC_UNROLL
    for (k = 0; k < 2; ++k) { /* Eq. (18): F_E,k = J_o,k x; (19): F_I = F - F_E */
        FE[3 * k] = x0 + a[k] * x2;
        FE[3 * k + 1] = x1 + b[k] * x2;
        FE[3 * k + 2] = x2;
        FI[3 * k] = F[3 * k] - FE[3 * k];
        FI[3 * k + 1] = F[3 * k + 1] - FE[3 * k + 1];
        FI[3 * k + 2] = F[3 * k + 2] - FE[3 * k + 2];
    }
    return VDC_OK;
}
