// The spatial closed chain (dp_spatial.h, docs/spatial.md "The 3-D plant").
#include "spatial_chain.hpp"

#include <cmath>
#include <new>

namespace dp {

namespace {

Mat3 skew(const Vec3 &v) {
    Mat3 S;
    S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return S;
}

// unit quaternion (w, x, y, z) -> rotation matrix
Mat3 quat_to_R(double w, double x, double y, double z) {
    Mat3 R;
    R << 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
         2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
         2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y);
    return R;
}

// rotation matrix -> unit quaternion (w >= 0), Shepperd's method
void R_to_quat(const Mat3 &R, double q[4]) {
    const double tr = R.trace();
    if (tr > 0.0) {
        const double s = 2.0 * std::sqrt(1.0 + tr);
        q[0] = 0.25 * s;
        q[1] = (R(2, 1) - R(1, 2)) / s;
        q[2] = (R(0, 2) - R(2, 0)) / s;
        q[3] = (R(1, 0) - R(0, 1)) / s;
    } else if (R(0, 0) > R(1, 1) && R(0, 0) > R(2, 2)) {
        const double s = 2.0 * std::sqrt(1.0 + R(0, 0) - R(1, 1) - R(2, 2));
        q[0] = (R(2, 1) - R(1, 2)) / s;
        q[1] = 0.25 * s;
        q[2] = (R(0, 1) + R(1, 0)) / s;
        q[3] = (R(0, 2) + R(2, 0)) / s;
    } else if (R(1, 1) > R(2, 2)) {
        const double s = 2.0 * std::sqrt(1.0 + R(1, 1) - R(0, 0) - R(2, 2));
        q[0] = (R(0, 2) - R(2, 0)) / s;
        q[1] = (R(0, 1) + R(1, 0)) / s;
        q[2] = 0.25 * s;
        q[3] = (R(1, 2) + R(2, 1)) / s;
    } else {
        const double s = 2.0 * std::sqrt(1.0 + R(2, 2) - R(0, 0) - R(1, 1));
        q[0] = (R(1, 0) - R(0, 1)) / s;
        q[1] = (R(0, 2) + R(2, 0)) / s;
        q[2] = (R(1, 2) + R(2, 1)) / s;
        q[3] = 0.25 * s;
    }
    if (q[0] < 0.0)
        for (int i = 0; i < 4; ++i) q[i] = -q[i];
}

// 0.5 vee(A - A^T) of A = R_1 R_2^T: sin(angle) times the axis of the rotation from R_2 to R_1
Vec3 rot_error(const Mat3 &R1, const Mat3 &R2) {
    const Mat3 A = R1 * R2.transpose();
    return 0.5 * Vec3(A(2, 1) - A(1, 2), A(0, 2) - A(2, 0), A(1, 0) - A(0, 1));
}

double rot_angle(const Mat3 &R1, const Mat3 &R2) {
    const Mat3 A = R1 * R2.transpose();
    const double s = rot_error(R1, R2).norm(), c = 0.5 * (A.trace() - 1.0);
    return std::atan2(s, c);
}

}  // namespace

SpatialChain::SpatialChain(const dp_spatial_params_t &p)
    : p_(p), arm_{ArmDynamics(p.arm[0]), ArmDynamics(p.arm[1])}, status_(DP_OK), rng_(p.seed) {
    status_ = validate();
    if (status_ != DP_OK) return;
    int o = 0;
    for (int k = 0; k < DP_NARMS; ++k) {
        n_[k] = p.arm[k].n_dof;
        oq_[k] = o;
        o += n_[k];
    }
    op_ = o;
    oquat_ = o + 3;
    const int npos = o + 7;
    for (int k = 0; k < DP_NARMS; ++k) ov_[k] = npos + (k == 0 ? 0 : n_[0]);
    ovo_ = npos + n_[0] + n_[1];
    owo_ = ovo_ + 3;
    nx_ = owo_ + 3;
    g_ = vec3(p.gravity);
    Ic_ = mat3(p.obj_inertia_c);
    for (int k = 0; k < DP_NARMS; ++k) {
        gp_[k] = vec3(p.grasp_p[k]);
        gR_[k] = mat3(p.grasp_R[k]);
    }
    status_ = initial_state();
    if (status_ == DP_OK) reset();
}

int32_t SpatialChain::validate() const {
    const dp_spatial_params_t &p = p_;
    for (int k = 0; k < DP_NARMS; ++k) {
        const dp_arm_t &a = p.arm[k];
        if (a.n_dof < 1 || a.n_dof > DP_MAX_DOF) return DP_ERR_DOF;
        for (int i = 0; i < a.n_dof; ++i)
            if (!(a.mass[i] > 0.0) || !std::isfinite(a.mass[i]) || !finite_all(a.inertia_c[i], 9) ||
                !finite_all(a.com[i], 3) || !finite_all(a.joint_p[i], 3) || !finite_all(a.joint_R[i], 9))
                return DP_ERR_MASS;
        if (!finite_all(a.base_p, 3) || !finite_all(a.base_R, 9) || !finite_all(a.tool_p, 3) ||
            !finite_all(a.tool_R, 9) || !finite_all(p.q0[k], a.n_dof) || !finite_all(p.grasp_p[k], 3) ||
            !finite_all(p.grasp_R[k], 9) || !finite_all(p.fric_coulomb[k], a.n_dof) ||
            !finite_all(p.fric_viscous[k], a.n_dof) || !finite_all(p.dis_joint_mask[k], a.n_dof))
            return DP_ERR_NONFINITE;
    }
    if (!finite_all(p.gravity, 3) || !finite_all(p.contact_point, 3) || !finite_all(p.f_dis, 3) ||
        !finite_all(p.dis_amp, 2) || !finite_all(p.dis_omega, 2) || !std::isfinite(p.f_dis_t0) ||
        !std::isfinite(p.f_dis_t1) || !std::isfinite(p.grasp_tol))
        return DP_ERR_NONFINITE;
    if (!(p.obj_mass > 0.0) || !std::isfinite(p.obj_mass) || !finite_all(p.obj_inertia_c, 9)) return DP_ERR_MASS;
    {
        const Mat3 I = mat3(p.obj_inertia_c);
        if ((I - I.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + I.cwiseAbs().maxCoeff())) return DP_ERR_MASS;
        Eigen::LLT<Mat3> llt(I);
        if (llt.info() != Eigen::Success) return DP_ERR_MASS;
    }
    if (p.env_enabled) {
        const Vec3 n = vec3(p.env_normal);
        if (!finite_all(p.env_point, 3) || !finite_all(p.env_normal, 3) || std::fabs(n.norm() - 1.0) > 1e-9 ||
            !(p.env_stiffness >= 0.0) || !(p.env_damping >= 0.0) || !std::isfinite(p.env_stiffness) ||
            !std::isfinite(p.env_damping))
            return DP_ERR_ENV;
    }
    if (!(p.fric_eps > 0.0) || !std::isfinite(p.fric_eps)) return DP_ERR_NONFINITE;
    if (!sensor_params_ok(p.noise_force, p.noise_moment, p.noise_contact, p.encoder_counts_per_rev)) return DP_ERR_NOISE;
    if (!integrator_params_ok(p.substeps, p.baumgarte_omega)) return DP_ERR_INTEGRATOR;
    return DP_OK;
}

// the box's pose from arm a's end-effector; arm b must then hold its grasp within grasp_tol
int32_t SpatialChain::initial_state() {
    x0_ = VecX::Zero(nx_);
    ArmKin K[DP_NARMS];
    for (int k = 0; k < DP_NARMS; ++k) {
        for (int i = 0; i < n_[k]; ++i) x0_(oq_[k] + i) = p_.q0[k][i];
        arm_[k].kinematics(p_.q0[k], K[k]);
    }
    const Mat3 Ro = K[0].R_ee * gR_[0].transpose();
    const Vec3 po = K[0].p_ee - Ro * gp_[0];
    x0_.segment<3>(op_) = po;
    double q[4];
    R_to_quat(Ro, q);
    for (int i = 0; i < 4; ++i) x0_(oquat_ + i) = q[i];
    const double tol = p_.grasp_tol > 0.0 ? p_.grasp_tol : 1e-6;
    const Vec3 pg = po + Ro * gp_[1];
    if ((K[1].p_ee - pg).norm() > tol || rot_angle(K[1].R_ee, Ro * gR_[1]) > tol) return DP_ERR_GRASP;
    return DP_OK;
}

void SpatialChain::reset() {
    x_ = x0_;
    t_ = 0.0;
    t_ns_ = 0;
    steps_ = 0;
    last_dt_ = 1e-3;
    enc_.reset();
    rng_.seed(p_.seed);
    for (auto &r : tau_)
        for (double &v : r) v = 0.0;
    evaluate(t_, x_, tau_, last_);
}

int32_t SpatialChain::set_state(const double *x) {
    if (!finite_all(x, nx_)) return DP_ERR_NONFINITE;
    x_ = Eigen::Map<const VecX>(x, nx_);
    normalise_quaternion(x_);
    return evaluate(t_, x_, tau_, last_) ? DP_OK : DP_ERR_SINGULAR;
}

bool SpatialChain::set_tau(const double tau[DP_NARMS][DP_MAX_DOF]) {
    for (int k = 0; k < DP_NARMS; ++k)
        if (!finite_all(tau[k], n_[k])) return false;
    for (int k = 0; k < DP_NARMS; ++k)
        for (int i = 0; i < DP_MAX_DOF; ++i) tau_[k][i] = i < n_[k] ? tau[k][i] : 0.0;
    return true;
}

int32_t SpatialChain::hold(const double tau[DP_NARMS][DP_MAX_DOF]) {
    if (status_ != DP_OK) return status_;
    if (!set_tau(tau)) return DP_ERR_NONFINITE;
    return evaluate(t_, x_, tau_, last_) ? DP_OK : DP_ERR_SINGULAR;
}

double SpatialChain::disturbance(double t) const {
    return p_.dis_amp[0] * std::sin(p_.dis_omega[0] * t) + p_.dis_amp[1] * std::sin(p_.dis_omega[1] * t);
}

void SpatialChain::normalise_quaternion(VecX &x) const {
    const double n = x.segment<4>(oquat_).norm();
    x.segment<4>(oquat_) /= n;
}

bool SpatialChain::evaluate(double t, const VecX &x, const double tau[DP_NARMS][DP_MAX_DOF],
                            SpatialEval &e) const {
    e = SpatialEval{};
    const double w_b = p_.baumgarte_omega;
    const Mat3 Ro = quat_to_R(x(oquat_), x(oquat_ + 1), x(oquat_ + 2), x(oquat_ + 3));
    const Vec3 po = x.segment<3>(op_), vo = x.segment<3>(ovo_), wo = x.segment<3>(owo_);
    const double dis = disturbance(t);

    // the box: M_o = diag(m I, I_w), its bias and the external wrench at its centre
    const Mat3 Iw = Ro * Ic_ * Ro.transpose();
    const Mat3 Iw_inv = Iw.inverse();
    const double m_inv = 1.0 / p_.obj_mass;
    Vec6 Qo;
    Qo.head<3>() = p_.obj_mass * g_;
    Qo.tail<3>() = -wo.cross(Iw * wo);
    if (p_.env_enabled) {
        const Vec3 n = vec3(p_.env_normal);
        const Vec3 rc = Ro * vec3(p_.contact_point);
        const double delta = (po + rc - vec3(p_.env_point)).dot(n);
        if (delta > 0.0) {
            const double ddelta = (vo + wo.cross(rc)).dot(n);
            const double fmag = std::fmax(0.0, p_.env_stiffness * delta + p_.env_damping * ddelta);
            const Vec3 F = -fmag * n;   /* (50): pushes the box out of the table, never pulls [N] */
            Qo.head<3>() += F;
            Qo.tail<3>() += rc.cross(F);
            e.f_contact = fmag;
        }
        e.penetration = delta;
    }
    if (t >= p_.f_dis_t0 && t < p_.f_dis_t1) {
        e.f_dis = vec3(p_.f_dis);   /* (81) */
        Qo.head<3>() += e.f_dis;
    }
    auto Minv_o = [&](const Vec6 &f) {
        Vec6 a;
        a.head<3>() = m_inv * f.head<3>();
        a.tail<3>() = Iw_inv * f.tail<3>();
        return a;
    };

    // per arm: X_k = M_k^-1 J_k^T, y_k = M_k^-1 (tau + tau_dis - h), the grasp map G_k, gamma_k
    Mat12 A = Mat12::Zero();
    Vec12 rhs;
    Eigen::Matrix<double, 12, 6> G;
    Eigen::Matrix<double, DP_MAX_DOF, 6> X[DP_NARMS];
    VecN y[DP_NARMS];
    for (int k = 0; k < DP_NARMS; ++k) {
        const int n = n_[k];
        double q[DP_MAX_DOF], qd[DP_MAX_DOF], h[DP_MAX_DOF];
        for (int i = 0; i < n; ++i) {
            q[i] = x(oq_[k] + i);
            qd[i] = x(ov_[k] + i);
        }
        ArmKin K;
        arm_[k].kinematics(q, K);
        Mat6N J;
        arm_[k].jacobian(K, J);
        MatN M;
        arm_[k].mass_matrix(K, M);
        Vec6 bias;   // J' q' (classical acceleration of the end-effector origin at q'' = 0)
        arm_[k].rnea(K, qd, nullptr, g_, h, &bias);
        VecN Q(n);
        for (int i = 0; i < n; ++i) {
            /* (79) friction with a smooth sign, (80) on the masked joints [N m] */
            const double td = -(p_.fric_coulomb[k][i] * std::tanh(qd[i] / p_.fric_eps) + p_.fric_viscous[k][i] * qd[i]) +
                              p_.dis_joint_mask[k][i] * dis;
            e.tau_dis[k][i] = td;
            Q(i) = tau[k][i] + td - h[i];
        }
        Eigen::LLT<MatN> llt(M);
        if (llt.info() != Eigen::Success) return false;
        X[k].setZero();
        X[k].topRows(n) = llt.solve(J.transpose());
        y[k] = llt.solve(Q);
        A.block<6, 6>(6 * k, 6 * k) = J * X[k].topRows(n);
        // the grasp frame on the box and the constraint error
        const Vec3 r = Ro * gp_[k];
        const Mat3 Rg = Ro * gR_[k];
        G.block<6, 6>(6 * k, 0).setIdentity();
        G.block<3, 3>(6 * k, 3) = -skew(r);
        Vec6 phi, phid, vq;
        phi.head<3>() = K.p_ee - (po + r);
        phi.tail<3>() = rot_error(K.R_ee, Rg);
        Eigen::Map<const VecN> qdv(qd, n);
        vq = J * qdv;
        phid.head<3>() = vq.head<3>() - (vo + wo.cross(r));
        phid.tail<3>() = vq.tail<3>() - wo;
        Vec6 gamma;
        gamma.head<3>() = -bias.head<3>() + wo.cross(wo.cross(r));
        gamma.tail<3>() = -bias.tail<3>();
        gamma += -2.0 * w_b * phid - w_b * w_b * phi;   /* Baumgarte */
        rhs.segment<6>(6 * k) = gamma - J * y[k];
        e.viol_pos[k] = phi.head<3>().norm();
        e.viol_rot[k] = rot_angle(K.R_ee, Rg);
    }
    // A = blockdiag(J_k M_k^-1 J_k^T) + G M_o^-1 G^T, rhs += G M_o^-1 Q_o
    Eigen::Matrix<double, 6, 12> MoGt;
    for (int c = 0; c < 12; ++c) MoGt.col(c) = Minv_o(G.row(c).transpose());
    A += G * MoGt;
    rhs += G * Minv_o(Qo);
    Eigen::LLT<Mat12> lltA(A);
    if (lltA.info() != Eigen::Success) return false;
    e.lambda = lltA.solve(rhs);
    if (!e.lambda.allFinite()) return false;
    for (int k = 0; k < DP_NARMS; ++k) {
        const VecN qdd = y[k] + X[k].topRows(n_[k]) * e.lambda.segment<6>(6 * k);
        for (int i = 0; i < n_[k]; ++i) e.qdd[k][i] = qdd(i);
    }
    e.acc_o = Minv_o(Qo - G.transpose() * e.lambda);
    return true;
}

bool SpatialChain::derivative(double t, const VecX &x, const double tau[DP_NARMS][DP_MAX_DOF], VecX &dx,
                              SpatialEval &e) const {
    if (!evaluate(t, x, tau, e)) return false;
    dx.resize(nx_);
    for (int k = 0; k < DP_NARMS; ++k)
        for (int i = 0; i < n_[k]; ++i) {
            dx(oq_[k] + i) = x(ov_[k] + i);
            dx(ov_[k] + i) = e.qdd[k][i];
        }
    dx.segment<3>(op_) = x.segment<3>(ovo_);
    // q' = 0.5 [0; w] (x) q, w in world axes
    const double qw = x(oquat_);
    const Vec3 qv = x.segment<3>(oquat_ + 1), w = x.segment<3>(owo_);
    dx(oquat_) = -0.5 * w.dot(qv);
    dx.segment<3>(oquat_ + 1) = 0.5 * (qw * w + w.cross(qv));
    dx.segment<3>(ovo_) = e.acc_o.head<3>();
    dx.segment<3>(owo_) = e.acc_o.tail<3>();
    return true;
}

int32_t SpatialChain::step(const double tau[DP_NARMS][DP_MAX_DOF], double dt) {
    if (status_ != DP_OK) return status_;
    if (!(dt > 0.0 && dt <= 1.0)) return DP_ERR_DT;
    if (!set_tau(tau)) return DP_ERR_NONFINITE;
    const int ns = p_.substeps;
    const double h = dt / ns, t_start = t_;
    SpatialEval e;
    VecX k1, k2, k3, k4, xs;
    for (int s = 0; s < ns; ++s) {
        const double ts = t_start + s * h;
        if (!derivative(ts, x_, tau_, k1, e)) return DP_ERR_SINGULAR;
        xs = x_ + 0.5 * h * k1;
        if (!derivative(ts + 0.5 * h, xs, tau_, k2, e)) return DP_ERR_SINGULAR;
        xs = x_ + 0.5 * h * k2;
        if (!derivative(ts + 0.5 * h, xs, tau_, k3, e)) return DP_ERR_SINGULAR;
        xs = x_ + h * k3;
        if (!derivative(ts + h, xs, tau_, k4, e)) return DP_ERR_SINGULAR;
        x_ += (h / 6.0) * (((k1 + 2.0 * k2) + 2.0 * k3) + k4);
        normalise_quaternion(x_);   // the rotation stays orthonormal to rounding
    }
    t_ns_ += static_cast<int64_t>(std::llround(dt * 1e9));
    t_ = static_cast<double>(t_ns_) * 1e-9;
    last_dt_ = dt;
    ++steps_;
    if (!evaluate(t_, x_, tau_, last_)) return DP_ERR_SINGULAR;
    return DP_OK;
}

void SpatialChain::measure(dp_meas_t &m) {
    m = dp_meas_t{};
    m.t = t_;
    for (int k = 0; k < DP_NARMS; ++k) {
        enc_.read(k, n_[k], x_.data() + oq_[k], x_.data() + ov_[k], p_.encoder_counts_per_rev,
                  p_.velocity_from_encoder != 0, last_dt_, m);
        for (int r = 0; r < 6; ++r)   // the wrench the end-effector exerts on the box is -lambda
            m.wrench[k][r] = -last_.lambda(6 * k + r) + (r < 3 ? p_.noise_force : p_.noise_moment) * rng_.normal();
    }
    enc_.next_reading();
    m.f_contact = last_.f_contact + p_.noise_contact * rng_.normal();
}

double SpatialChain::energy(const VecX &x, const SpatialEval &e) const {
    double E = 0.0;
    for (int k = 0; k < DP_NARMS; ++k) {
        const int n = n_[k];
        double q[DP_MAX_DOF];
        VecN qd(n);
        for (int i = 0; i < n; ++i) {
            q[i] = x(oq_[k] + i);
            qd(i) = x(ov_[k] + i);
        }
        ArmKin K;
        arm_[k].kinematics(q, K);
        MatN M;
        arm_[k].mass_matrix(K, M);
        E += 0.5 * qd.dot(M * qd);
        for (int i = 0; i < n; ++i) E -= p_.arm[k].mass[i] * g_.dot(K.c[i]);
    }
    const Mat3 Ro = quat_to_R(x(oquat_), x(oquat_ + 1), x(oquat_ + 2), x(oquat_ + 3));
    const Vec3 vo = x.segment<3>(ovo_), wo = x.segment<3>(owo_);
    E += 0.5 * p_.obj_mass * vo.squaredNorm() + 0.5 * wo.dot(Ro * Ic_ * Ro.transpose() * wo) -
         p_.obj_mass * g_.dot(x.segment<3>(op_));
    if (p_.env_enabled && e.penetration > 0.0) E += 0.5 * p_.env_stiffness * e.penetration * e.penetration;
    return E;
}

void SpatialChain::truth(dp_truth_t &gt) const {
    gt = dp_truth_t{};
    gt.t = t_;
    gt.steps = steps_;
    for (int k = 0; k < DP_NARMS; ++k) {
        for (int i = 0; i < n_[k]; ++i) {
            gt.q[k][i] = x_(oq_[k] + i);
            gt.qd[k][i] = x_(ov_[k] + i);
            gt.qdd[k][i] = last_.qdd[k][i];
            gt.tau_applied[k][i] = tau_[k][i];
            gt.tau_disturbance[k][i] = last_.tau_dis[k][i];
        }
        for (int r = 0; r < 6; ++r) gt.wrench[k][r] = -last_.lambda(6 * k + r);
    }
    const Mat3 R = quat_to_R(x_(oquat_), x_(oquat_ + 1), x_(oquat_ + 2), x_(oquat_ + 3));
    for (int j = 0; j < 3; ++j) {
        gt.obj_p[j] = x_(op_ + j);
        gt.obj_v[j] = x_(ovo_ + j);
        gt.obj_w[j] = x_(owo_ + j);
        gt.f_disturbance[j] = last_.f_dis(j);
        for (int c = 0; c < 3; ++c) gt.obj_R[3 * j + c] = R(j, c);
    }
    gt.f_contact = last_.f_contact;
    gt.penetration = last_.penetration;
    gt.violation_pos = std::fmax(last_.viol_pos[0], last_.viol_pos[1]);
    gt.violation_rot = std::fmax(last_.viol_rot[0], last_.viol_rot[1]);
    gt.energy = energy(x_, last_);
}

}  // namespace dp

// ------------------------------------------------------------------ C API
struct dp_spatial {
    dp::SpatialChain chain;
    explicit dp_spatial(const dp_spatial_params_t &p) : chain(p) {}
};

extern "C" {

int32_t dp_spatial_create(const dp_spatial_params_t *p, dp_spatial_t **out) {
    if (!p || !out) return DP_ERR_NULL;
    *out = nullptr;
    auto *pl = new (std::nothrow) dp_spatial(*p);
    if (!pl) return DP_ERR_NULL;
    const int32_t st = pl->chain.status();
    if (st != DP_OK) {
        delete pl;
        return st;
    }
    *out = pl;
    return DP_OK;
}

void dp_spatial_destroy(dp_spatial_t *pl) { delete pl; }
void dp_spatial_reset(dp_spatial_t *pl) {
    if (pl) pl->chain.reset();
}
int32_t dp_spatial_step(dp_spatial_t *pl, const double tau[DP_NARMS][DP_MAX_DOF], double dt) {
    if (!pl || !tau) return DP_ERR_NULL;
    return pl->chain.step(tau, dt);
}
void dp_spatial_measure(dp_spatial_t *pl, dp_meas_t *m) {
    if (pl && m) pl->chain.measure(*m);
}
void dp_spatial_truth(const dp_spatial_t *pl, dp_truth_t *gt) {
    if (pl && gt) pl->chain.truth(*gt);
}
int32_t dp_spatial_state(const dp_spatial_t *pl, double *x) {
    if (!pl) return DP_ERR_NULL;
    const dp::VecX &s = pl->chain.state();
    if (x)
        for (int i = 0; i < pl->chain.nx(); ++i) x[i] = s(i);
    return pl->chain.nx();
}
int32_t dp_spatial_set_state(dp_spatial_t *pl, const double *x) {
    if (!pl || !x) return DP_ERR_NULL;
    return pl->chain.set_state(x);
}
int32_t dp_spatial_hold(dp_spatial_t *pl, const double tau[DP_NARMS][DP_MAX_DOF]) {
    if (!pl || !tau) return DP_ERR_NULL;
    return pl->chain.hold(tau);
}
int32_t dp_spatial_evaluate(const dp_spatial_t *pl, double t, const double *x,
                            const double tau[DP_NARMS][DP_MAX_DOF], double *qdd, double acc_o[6],
                            double lambda[12]) {
    if (!pl || !x || !tau || !qdd || !acc_o || !lambda) return DP_ERR_NULL;
    const dp::SpatialChain &c = pl->chain;
    for (int i = 0; i < c.nx(); ++i)
        if (!std::isfinite(x[i])) return DP_ERR_NONFINITE;
    if (!std::isfinite(t)) return DP_ERR_NONFINITE;
    dp::VecX xs = Eigen::Map<const dp::VecX>(x, c.nx());
    c.normalise_quaternion(xs);
    dp::SpatialEval e;
    if (!c.evaluate(t, xs, tau, e)) return DP_ERR_SINGULAR;
    int j = 0;
    for (int k = 0; k < DP_NARMS; ++k)
        for (int i = 0; i < c.n(k); ++i) qdd[j++] = e.qdd[k][i];
    for (int i = 0; i < 6; ++i) acc_o[i] = e.acc_o(i);
    for (int i = 0; i < 12; ++i) lambda[i] = e.lambda(i);
    return DP_OK;
}

}  // extern "C"
