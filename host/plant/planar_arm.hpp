// Rigid-body dynamics of one planar serial arm (all joint axes along world z),
// the plant's working path. The general 3-D ArmDynamics (arm_dynamics.hpp)
// stays the reference: the plant's evaluation in both forms agrees to
// rounding (tests/python/test_plant.py, dp_plant_eval with generic = 1).
//
// In the plane every rotation is an angle, so one configuration costs one
// sin/cos pair per joint and no 3x3 products:
//   theta_i = theta_{i-1} + alpha_i + q_i          (alpha_i: the fixed joint rotation)
//   p_i     = p_{i-1} + R(theta_{i-1}) p_i^{i-1}   (joint origin) [m]
//   c_i     = p_i + R(theta_i) c_i^i               (centre of mass) [m]
// Jacobian of the end-effector (rows x, y, theta): column j = [-(y_e - y_j), x_e - x_j, 1].
// Mass matrix (CRBA): M_ji = I_i + h_i . (p_i - p_j) for j <= i, with I_i and h_i the
// composite inertia and first moment of links i..n-1 about p_i, carried from the tip
// by the parallel-axis rule (local quantities only, no large cancelling sums).
// Bias h = C(q, q') q' + g(q) (RNEA with q'' = 0): the angular accelerations are zero,
//   a_i = a_{i-1} - w_{i-1}^2 (p_i - p_{i-1}),  a_0 = -g,   a_ci = a_i - w_i^2 (c_i - p_i)
//   f_i = m_i a_ci + f_{i+1},  n_i = (c_i - p_i) x m_i a_ci + n_{i+1} + (p_{i+1} - p_i) x f_{i+1},  h_i = n_i
// Only I_zz of each link and the in-plane gravity enter: the out-of-plane parts
// produce moments about x and y that the joints do not see.
#pragma once

#include <cmath>

#include "dp_plant.h"

namespace dp {

struct PlanarKin {
    double th[DP_MAX_DOF], c[DP_MAX_DOF], s[DP_MAX_DOF];   // link angles theta_i (not wrapped), cos, sin
    double px[DP_MAX_DOF], py[DP_MAX_DOF];   // joint origins [m]
    double cx[DP_MAX_DOF], cy[DP_MAX_DOF];   // centres of mass [m]
    double ex = 0.0, ey = 0.0, eth = 0.0;    // end-effector origin [m] and angle [rad] (not wrapped)
};

class PlanarArm {
public:
    explicit PlanarArm(const dp_arm_t &a);
    int n() const { return n_; }
    // N: the number of joints when known at compile time (the loops unroll),
    // 0: n() at run time. The same operations in the same order either way.
    // near: the kinematics of a nearby configuration (an RK4 stage's step
    // start), whose sin/cos the new angles are rotated from (rotate_near)
    template <int N = 0>
    void kinematics(const double *q, PlanarKin &k, const PlanarKin *near = nullptr) const;
    // J (3 x n, row-major with stride DP_MAX_DOF): rows x, y, theta
    template <int N = 0>
    void jacobian(const PlanarKin &k, double J[3][DP_MAX_DOF]) const;
    // h = C q' + g(q) [N m]; acc: the end-effector origin's acceleration at q'' = 0 [m/s^2]
    template <int N = 0>
    void bias(const PlanarKin &k, const double *qd, double gx, double gy, double *h, double acc[2]) const;
    template <int N = 0>
    void mass_matrix(const PlanarKin &k, double M[DP_MAX_DOF][DP_MAX_DOF]) const;
    double potential(const PlanarKin &k, double gx, double gy) const;   // [J], up to a constant

private:
    int n_;
    double bx_, by_, bc_, bs_;                       // base origin, cos/sin of its angle
    double tx_, ty_, alpha_tool_;                    // tool origin in the last frame, its angle
    double jx_[DP_MAX_DOF], jy_[DP_MAX_DOF], alpha_[DP_MAX_DOF];
    double comx_[DP_MAX_DOF], comy_[DP_MAX_DOF];
    double m_[DP_MAX_DOF], izz_[DP_MAX_DOF];         // [kg], [kg m^2]
};

// cos and sin of th0 + delta from c0 = cos th0, s0 = sin th0 when |delta| is
// small (an RK4 stage moves the angles by h q' from the step's start, a few
// milliradians): cos/sin of delta by their series to the terms delta^8 and
// delta^7, whose remainders at |delta| <= 1/64 are below 2^-66 relative, then
// one rotation. A few ulp from a libm sincos at a fraction of its cost
// (tests/python/test_plant.py bounds the difference). Larger steps (a joint
// faster than 15 rad/s) take the libm path. Returns false when it did not apply.
inline bool rotate_near(double c0, double s0, double delta, double &c, double &s) {
    if (!(delta >= -0.015625 && delta <= 0.015625)) return false;
    const double d2 = delta * delta;
    const double cd = 1.0 - d2 * (1.0 / 2 - d2 * (1.0 / 24 - d2 * (1.0 / 720 - d2 * (1.0 / 40320))));
    const double sd = delta * (1.0 - d2 * (1.0 / 6 - d2 * (1.0 / 120 - d2 * (1.0 / 5040))));
    c = c0 * cd - s0 * sd;
    s = s0 * cd + c0 * sd;
    return true;
}

// Dense Cholesky of small symmetric positive definite matrices, lower triangle
// in place, in a fixed stride S. The size N is a template parameter so that
// every loop has a known trip count (the compiler unrolls them); the runtime-n
// forms dispatch to it. The same operations in the same order for every N, so
// the results do not depend on which form is called. The diagonal holds the
// reciprocals 1 / L_jj: the solves multiply, and a division's latency chain
// is paid once per column, not once per entry.
template <int N, int S>
inline bool cholesky_n(double (&M)[S][S]) {
    for (int j = 0; j < N; ++j) {
        double d = M[j][j];
        for (int k = 0; k < j; ++k) d -= M[j][k] * M[j][k];
        if (!(d > 0.0)) return false;
        const double r = 1.0 / std::sqrt(d);
        M[j][j] = r;
        for (int i = j + 1; i < N; ++i) {
            double v = M[i][j];
            for (int k = 0; k < j; ++k) v -= M[i][k] * M[j][k];
            M[i][j] = v * r;
        }
    }
    return true;
}
// x <- L^-1 x
template <int N, int S>
inline void forward_sub_n(const double (&L)[S][S], double *x) {
    for (int i = 0; i < N; ++i) {
        double v = x[i];
        for (int k = 0; k < i; ++k) v -= L[i][k] * x[k];
        x[i] = v * L[i][i];
    }
}
// x <- L^-T x
template <int N, int S>
inline void backward_sub_n(const double (&L)[S][S], double *x) {
    for (int i = N - 1; i >= 0; --i) {
        double v = x[i];
        for (int k = i + 1; k < N; ++k) v -= L[k][i] * x[k];
        x[i] = v * L[i][i];
    }
}

using MatD = double[DP_MAX_DOF][DP_MAX_DOF];
#define DP_DISPATCH_N(call)        \
    switch (n) {                   \
        case 1: return call(1);    \
        case 2: return call(2);    \
        case 3: return call(3);    \
        case 4: return call(4);    \
        case 5: return call(5);    \
        case 6: return call(6);    \
        default: return call(7);   \
    }
inline bool cholesky(MatD &M, int n) {
#define DP_CALL(N) cholesky_n<N, DP_MAX_DOF>(M)
    DP_DISPATCH_N(DP_CALL)
#undef DP_CALL
}
inline void forward_sub(const MatD &L, int n, double *x) {
#define DP_CALL(N) forward_sub_n<N, DP_MAX_DOF>(L, x)
    DP_DISPATCH_N(DP_CALL)
#undef DP_CALL
}
inline void backward_sub(const MatD &L, int n, double *x) {
#define DP_CALL(N) backward_sub_n<N, DP_MAX_DOF>(L, x)
    DP_DISPATCH_N(DP_CALL)
#undef DP_CALL
}
#undef DP_DISPATCH_N
// N > 0: the compile-time size; N = 0: n at run time
template <int N>
inline bool cholesky_t(MatD &M, int n) {
    if constexpr (N > 0) return cholesky_n<N, DP_MAX_DOF>(M);
    else return cholesky(M, n);
}
template <int N>
inline void forward_sub_t(const MatD &L, int n, double *x) {
    if constexpr (N > 0) forward_sub_n<N, DP_MAX_DOF>(L, x);
    else forward_sub(L, n, x);
}
template <int N>
inline void backward_sub_t(const MatD &L, int n, double *x) {
    if constexpr (N > 0) backward_sub_n<N, DP_MAX_DOF>(L, x);
    else backward_sub(L, n, x);
}

// ---- the arm terms (templates, so that they inline into the plant's evaluation)

template <int N>
inline void PlanarArm::kinematics(const double *q, PlanarKin &k, const PlanarKin *near) const {
    const int n = N > 0 ? N : n_;
    double x = bx_, y = by_, c = bc_, s = bs_, th = 0.0;
    for (int i = 0; i < n; ++i) {
        x += c * jx_[i] - s * jy_[i];   // p_i = p_{i-1} + R(theta_{i-1}) p_i^{i-1}
        y += s * jx_[i] + c * jy_[i];
        th += alpha_[i] + q[i];         // theta_i
        if (!(near && rotate_near(near->c[i], near->s[i], th - near->th[i], c, s))) {
            c = std::cos(th);
            s = std::sin(th);
        }
        k.th[i] = th;
        k.c[i] = c;
        k.s[i] = s;
        k.px[i] = x;
        k.py[i] = y;
        k.cx[i] = x + c * comx_[i] - s * comy_[i];
        k.cy[i] = y + s * comx_[i] + c * comy_[i];
    }
    k.ex = x + c * tx_ - s * ty_;
    k.ey = y + s * tx_ + c * ty_;
    k.eth = th + alpha_tool_;
}

template <int N>
inline void PlanarArm::jacobian(const PlanarKin &k, double J[3][DP_MAX_DOF]) const {
    const int n = N > 0 ? N : n_;
    for (int j = 0; j < n; ++j) {
        J[0][j] = -(k.ey - k.py[j]);
        J[1][j] = k.ex - k.px[j];
        J[2][j] = 1.0;
    }
}

template <int N>
inline void PlanarArm::bias(const PlanarKin &k, const double *qd, double gx, double gy, double *h, double acc[2]) const {
    const int n = N > 0 ? N : n_;
    double acx[DP_MAX_DOF], acy[DP_MAX_DOF];
    // forward: accelerations of the joint origins and the centres of mass (q'' = 0)
    double ax = -gx, ay = -gy, w = 0.0, xp = bx_, yp = by_;
    for (int i = 0; i < n; ++i) {
        const double w2 = w * w;
        ax -= w2 * (k.px[i] - xp);
        ay -= w2 * (k.py[i] - yp);
        w += qd[i];
        acx[i] = ax - w * w * (k.cx[i] - k.px[i]);
        acy[i] = ay - w * w * (k.cy[i] - k.py[i]);
        xp = k.px[i];
        yp = k.py[i];
    }
    acc[0] = ax - w * w * (k.ex - xp) + gx;
    acc[1] = ay - w * w * (k.ey - yp) + gy;
    // backward: force f and moment n (about p_i) from link i-1 on link i
    double fx = 0.0, fy = 0.0, nz = 0.0, xn = k.ex, yn = k.ey;
    for (int i = n - 1; i >= 0; --i) {
        const double Fx = m_[i] * acx[i], Fy = m_[i] * acy[i];
        const double rx = k.cx[i] - k.px[i], ry = k.cy[i] - k.py[i];
        const double dx = xn - k.px[i], dy = yn - k.py[i];
        nz += (rx * Fy - ry * Fx) + (dx * fy - dy * fx);
        fx += Fx;
        fy += Fy;
        h[i] = nz;
        xn = k.px[i];
        yn = k.py[i];
    }
}

template <int N>
inline void PlanarArm::mass_matrix(const PlanarKin &k, double M[DP_MAX_DOF][DP_MAX_DOF]) const {
    const int n = N > 0 ? N : n_;
    // composite body of links i..n-1: mass mc, first moment (hx, hy) and inertia I about p_i
    double mc = 0.0, hx = 0.0, hy = 0.0, I = 0.0;
    for (int i = n - 1; i >= 0; --i) {
        if (i < n - 1) {   // move from p_{i+1} to p_i: d = p_{i+1} - p_i
            const double dx = k.px[i + 1] - k.px[i], dy = k.py[i + 1] - k.py[i];
            I += 2.0 * (hx * dx + hy * dy) + mc * (dx * dx + dy * dy);
            hx += mc * dx;
            hy += mc * dy;
        }
        const double rx = k.cx[i] - k.px[i], ry = k.cy[i] - k.py[i];
        mc += m_[i];
        hx += m_[i] * rx;
        hy += m_[i] * ry;
        I += izz_[i] + m_[i] * (rx * rx + ry * ry);
        for (int j = 0; j <= i; ++j) {
            const double m_ji = I + hx * (k.px[i] - k.px[j]) + hy * (k.py[i] - k.py[j]);
            M[j][i] = m_ji;
            M[i][j] = m_ji;
        }
    }
}

}  // namespace dp
