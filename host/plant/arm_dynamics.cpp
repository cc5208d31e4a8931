#include "arm_dynamics.hpp"

namespace dp {

ArmDynamics::ArmDynamics(const dp_arm_t &a) : n_(a.n_dof) {
    base_p_ = vec3(a.base_p);
    base_R_ = mat3(a.base_R);
    tool_p_ = vec3(a.tool_p);
    tool_R_ = mat3(a.tool_R);
    for (int i = 0; i < n_; ++i) {
        jp_[i] = vec3(a.joint_p[i]);
        jR_[i] = mat3(a.joint_R[i]);
        jR_identity_[i] = jR_[i].isIdentity(0.0);
        com_[i] = vec3(a.com[i]);
        Ic_[i] = mat3(a.inertia_c[i]);
        m_[i] = a.mass[i];
    }
}

void ArmDynamics::kinematics(const double *q, ArmKin &k) const {
    k.n = n_;
    Vec3 p = base_p_;
    Mat3 R = base_R_;
    for (int i = 0; i < n_; ++i) {
        p = p + R * jp_[i];
        if (!jR_identity_[i]) R = R * jR_[i];
        // R * RotZ(q): only the first two columns change
        const double c = std::cos(q[i]), s = std::sin(q[i]);
        const Vec3 c0 = R.col(0), c1 = R.col(1);
        R.col(0) = c * c0 + s * c1;
        R.col(1) = c * c1 - s * c0;
        k.p[i] = p;
        k.R[i] = R;
        k.z[i] = R.col(2);
        k.c[i] = p + R * com_[i];
        k.I[i] = R * Ic_[i] * R.transpose();
    }
    k.p_ee = p + R * tool_p_;
    k.R_ee = R * tool_R_;
}

void ArmDynamics::jacobian(const ArmKin &k, Mat6N &J) const {
    J.resize(6, n_);
    for (int i = 0; i < n_; ++i) {
        J.col(i).head<3>() = k.z[i].cross(k.p_ee - k.p[i]);
        J.col(i).tail<3>() = k.z[i];
    }
}

void ArmDynamics::rnea(const ArmKin &k, const double *qd, const double *qdd, const Vec3 &g, double *tau,
                       Eigen::Matrix<double, 6, 1> *ee_acc) const {
    Vec3 w[DP_MAX_DOF], wd[DP_MAX_DOF], ac[DP_MAX_DOF];
    // forward pass
    Vec3 w_prev = Vec3::Zero(), wd_prev = Vec3::Zero(), a_prev = -g, p_prev = base_p_;
    for (int i = 0; i < n_; ++i) {
        const Vec3 d = k.p[i] - p_prev;
        const Vec3 a_i = a_prev + wd_prev.cross(d) + w_prev.cross(w_prev.cross(d));   // origin of link i
        w[i] = w_prev + k.z[i] * qd[i];
        wd[i] = wd_prev + k.z[i] * (qdd ? qdd[i] : 0.0) + w_prev.cross(k.z[i] * qd[i]);
        const Vec3 rc = k.c[i] - k.p[i];
        ac[i] = a_i + wd[i].cross(rc) + w[i].cross(w[i].cross(rc));
        w_prev = w[i];
        wd_prev = wd[i];
        a_prev = a_i;
        p_prev = k.p[i];
    }
    if (ee_acc) {
        const Vec3 d = k.p_ee - p_prev;
        const Vec3 a_ee = a_prev + wd_prev.cross(d) + w_prev.cross(w_prev.cross(d)) + g;
        ee_acc->head<3>() = a_ee;
        ee_acc->tail<3>() = wd_prev;
    }
    if (!tau) return;
    // backward pass: force f and moment N (about p_i) that link i-1 exerts on link i
    Vec3 f_next = Vec3::Zero(), N_next = Vec3::Zero(), p_next = k.p_ee;
    for (int i = n_ - 1; i >= 0; --i) {
        const Vec3 F = m_[i] * ac[i];
        const Vec3 Nc = k.I[i] * wd[i] + w[i].cross(k.I[i] * w[i]);
        const Vec3 f = F + f_next;
        const Vec3 N = Nc + (k.c[i] - k.p[i]).cross(F) + N_next + (p_next - k.p[i]).cross(f_next);
        tau[i] = k.z[i].dot(N);
        f_next = f;
        N_next = N;
        p_next = k.p[i];
    }
}

void ArmDynamics::mass_matrix(const ArmKin &k, MatN &M) const {
    // CRBA in world axes: composite body of links i..n-1 with mass mc,
    // first moment hc (about the world origin) and inertia Ic about the world origin.
    M.resize(n_, n_);
    double mc = 0.0;
    Vec3 hc = Vec3::Zero();
    Mat3 Ic = Mat3::Zero();
    // spatial force of the composite body moved with unit rate about joint j
    for (int i = n_ - 1; i >= 0; --i) {
        const Vec3 &c = k.c[i];
        Mat3 S;
        S << 0, -c.z(), c.y(), c.z(), 0, -c.x(), -c.y(), c.x(), 0;
        mc += m_[i];
        hc += m_[i] * c;
        Ic += k.I[i] - m_[i] * S * S;   // parallel axes to the world origin
        // composite body i..n-1 rotating about joint i's axis through p_i:
        // velocity of a point r: z x (r - p_i); world-origin twist: w = z, v0 = -z x p_i = p_i x z
        const Vec3 wz = k.z[i];
        const Vec3 v0 = k.p[i].cross(wz);
        // spatial momentum about the world origin: l = mc v0 + w x hc, L = Ic w + hc x v0
        const Vec3 l = mc * v0 + wz.cross(hc);
        const Vec3 L = Ic * wz + hc.cross(v0);
        for (int j = 0; j <= i; ++j) {
            // M_ji = S_j^T (momentum): joint j's unit twist at the origin (v0_j = p_j x z_j, w_j = z_j)
            const Vec3 v0j = k.p[j].cross(k.z[j]);
            const double mji = v0j.dot(l) + k.z[j].dot(L);
            M(j, i) = mji;
            M(i, j) = mji;
        }
    }
}

}  // namespace dp
