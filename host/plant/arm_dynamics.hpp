// Rigid-body dynamics of one serial arm, written for the plant (independent
// of the firmware's VDC code and of Pinocchio, which test it).
//
// Recursive Newton-Euler in world axes (Craig / Featherstone, Ch. 5):
//   forward:  w_i = w_{i-1} + z_i qd_i
//             wd_i = wd_{i-1} + z_i qdd_i + w_{i-1} x z_i qd_i
//             a_i = a_{i-1} + wd_{i-1} x (p_i - p_{i-1}) + w_{i-1} x (w_{i-1} x (p_i - p_{i-1}))
//             a_0 = -g (gravity as a base acceleration)
//   backward: f_i = m_i a_ci + f_{i+1},  N_i = I_i wd_i + w_i x I_i w_i + r_ci x m_i a_ci + N_{i+1} + (p_{i+1} - p_i) x f_{i+1}
//             tau_i = z_i . N_i
// The mass matrix comes from the composite-rigid-body algorithm (CRBA).
#pragma once
#include <Eigen/Dense>

#include "dp_plant.h"

namespace dp {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, DP_MAX_DOF, 1>;
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, DP_MAX_DOF, DP_MAX_DOF>;
using Mat6N = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, DP_MAX_DOF>;

inline Mat3 mat3(const double r[9]) {
    Mat3 m;
    m << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
    return m;
}
inline Vec3 vec3(const double v[3]) { return Vec3(v[0], v[1], v[2]); }
inline Mat3 rotz(double a) {
    Mat3 m;
    const double c = std::cos(a), s = std::sin(a);
    m << c, -s, 0, s, c, 0, 0, 0, 1;
    return m;
}

// Kinematic quantities of one configuration, world axes.
struct ArmKin {
    int n = 0;
    Vec3 p[DP_MAX_DOF];   // joint origins [m]
    Mat3 R[DP_MAX_DOF];   // link orientations
    Vec3 z[DP_MAX_DOF];   // joint axes
    Vec3 c[DP_MAX_DOF];   // link centres of mass [m]
    Mat3 I[DP_MAX_DOF];   // inertia about the COM, world axes [kg m^2]
    Vec3 p_ee;            // end-effector origin [m]
    Mat3 R_ee;
};

class ArmDynamics {
public:
    explicit ArmDynamics(const dp_arm_t &a);
    int n() const { return n_; }

    void kinematics(const double *q, ArmKin &k) const;
    // Geometric Jacobian of the end-effector origin, rows [v; w], world axes.
    void jacobian(const ArmKin &k, Mat6N &J) const;
    // RNEA: tau = M qdd + h (gravity g). Also returns the classical
    // acceleration of the end-effector origin [a; wd] (with the -g offset removed).
    void rnea(const ArmKin &k, const double *qd, const double *qdd, const Vec3 &g, double *tau,
              Eigen::Matrix<double, 6, 1> *ee_acc) const;
    // CRBA: M(q).
    void mass_matrix(const ArmKin &k, MatN &M) const;

private:
    int n_;
    Vec3 base_p_, tool_p_;
    Mat3 base_R_, tool_R_;
    Vec3 jp_[DP_MAX_DOF], com_[DP_MAX_DOF];
    Mat3 jR_[DP_MAX_DOF], Ic_[DP_MAX_DOF];
    double m_[DP_MAX_DOF];
    bool jR_identity_[DP_MAX_DOF];
};

}  // namespace dp
