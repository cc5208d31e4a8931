#include "planar_arm.hpp"

#include <cmath>

namespace dp {

// angle of a rotation about z given row-major: atan2(R_10, R_00)
static double angle_of(const double R[9]) { return std::atan2(R[3], R[0]); }

PlanarArm::PlanarArm(const dp_arm_t &a) : n_(a.n_dof) {
    const double thb = angle_of(a.base_R);
    bx_ = a.base_p[0];
    by_ = a.base_p[1];
    bc_ = std::cos(thb);
    bs_ = std::sin(thb);
    tx_ = a.tool_p[0];
    ty_ = a.tool_p[1];
    alpha_tool_ = angle_of(a.tool_R);
    for (int i = 0; i < n_; ++i) {
        jx_[i] = a.joint_p[i][0];
        jy_[i] = a.joint_p[i][1];
        alpha_[i] = angle_of(a.joint_R[i]);
        comx_[i] = a.com[i][0];
        comy_[i] = a.com[i][1];
        m_[i] = a.mass[i];
        // I_zz in world axes = the link's I_zz, since the link rotates about z
        izz_[i] = a.inertia_c[i][8];
    }
    // the base angle enters as an angle sum; keep it as one
    alpha_[0] += thb;
}





double PlanarArm::potential(const PlanarKin &k, double gx, double gy) const {
    double V = 0.0;
    for (int i = 0; i < n_; ++i) V -= m_[i] * (gx * k.cx[i] + gy * k.cy[i]);
    return V;
}

}  // namespace dp
