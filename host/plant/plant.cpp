#include "plant.hpp"

#include <cmath>

namespace dp {

// ------------------------------------------------------------------ noise
uint64_t Rng::next() {
    uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
double Rng::uniform() { return (static_cast<double>(next() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
double Rng::normal() {
    if (have_) {
        have_ = false;
        return spare_;
    }
    const double u1 = uniform(), u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1)), a = 2.0 * M_PI * u2;
    spare_ = r * std::sin(a);
    have_ = true;
    return r * std::cos(a);
}

// ------------------------------------------------------------------ helpers
static double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }
static double angle_z(const Mat3 &R) { return std::atan2(R(1, 0), R(0, 0)); }
static bool finite_all(const double *v, int n) {
    for (int i = 0; i < n; ++i)
        if (!std::isfinite(v[i])) return false;
    return true;
}
static bool rot_about_z(const double R[9]) {
    return std::fabs(R[2]) < 1e-12 && std::fabs(R[5]) < 1e-12 && std::fabs(R[6]) < 1e-12 &&
           std::fabs(R[7]) < 1e-12 && std::fabs(R[8] - 1.0) < 1e-12;
}
static int clamp_dof(int n) { return n < 1 ? 1 : (n > DP_MAX_DOF ? DP_MAX_DOF : n); }
static dp_arm_t clamped(const dp_arm_t &a) {
    dp_arm_t c = a;
    c.n_dof = clamp_dof(a.n_dof);
    return c;
}

Plant::Plant(const dp_plant_params_t &p)
    : p_(p), arm_{ArmDynamics(clamped(p.arm[0])), ArmDynamics(clamped(p.arm[1]))}, rng_(p.seed) {
    n_[0] = clamp_dof(p.arm[0].n_dof);
    n_[1] = clamp_dof(p.arm[1].n_dof);
    off_[0] = 0;
    off_[1] = n_[0];
    io_ = n_[0] + n_[1];
    nz_ = io_ + 3;
    g_ = vec3(p.gravity);
    for (int k = 0; k < DP_NARMS; ++k) grasp_phi_[k] = angle_z(mat3(p.grasp_R[k]));
    status_ = validate();
    if (status_ == DP_OK) reset();
}

int32_t Plant::validate() const {
    const dp_plant_params_t &p = p_;
    for (int k = 0; k < DP_NARMS; ++k) {
        const dp_arm_t &a = p.arm[k];
        if (a.n_dof < 1 || a.n_dof > DP_MAX_DOF) return DP_ERR_DOF;
        if (!finite_all(a.base_p, 3) || !finite_all(a.base_R, 9) || !finite_all(a.tool_p, 3) ||
            !finite_all(a.tool_R, 9) || !finite_all(p.q0[k], a.n_dof))
            return DP_ERR_NONFINITE;
        for (int i = 0; i < a.n_dof; ++i) {
            if (!finite_all(a.joint_p[i], 3) || !finite_all(a.joint_R[i], 9) || !finite_all(a.com[i], 3) ||
                !finite_all(a.inertia_c[i], 9))
                return DP_ERR_NONFINITE;
            if (!(a.mass[i] > 0.0) || !std::isfinite(a.mass[i])) return DP_ERR_MASS;
            Eigen::SelfAdjointEigenSolver<Mat3> es(mat3(a.inertia_c[i]));
            if (es.eigenvalues().minCoeff() < 0.0) return DP_ERR_MASS;
            if (!rot_about_z(a.joint_R[i]) || std::fabs(a.joint_p[i][2]) > 1e-12) return DP_ERR_NOT_PLANAR;
            if (!std::isfinite(p.fric_coulomb[k][i]) || !std::isfinite(p.fric_viscous[k][i]) ||
                !std::isfinite(p.dis_joint_mask[k][i]))
                return DP_ERR_NONFINITE;
        }
        if (!rot_about_z(a.base_R) || !rot_about_z(a.tool_R) || std::fabs(a.tool_p[2]) > 1e-12)
            return DP_ERR_NOT_PLANAR;
        if (!rot_about_z(p.grasp_R[k]) || !finite_all(p.grasp_r[k], 3)) return DP_ERR_NOT_PLANAR;
    }
    if (!(p.obj_mass > 0.0) || !(p.obj_izz > 0.0) || !std::isfinite(p.obj_mass) || !std::isfinite(p.obj_izz))
        return DP_ERR_MASS;
    if (!finite_all(p.gravity, 3) || !finite_all(p.contact_point, 3) || !finite_all(p.f_dis, 3) ||
        !finite_all(p.dis_amp, 2) || !finite_all(p.dis_omega, 2) || !std::isfinite(p.f_dis_t0) ||
        !std::isfinite(p.f_dis_t1))
        return DP_ERR_NONFINITE;
    if (p.env_enabled) {
        const Vec3 n = vec3(p.env_normal);
        if (!finite_all(p.env_point, 3) || !finite_all(p.env_normal, 3) || std::fabs(n.norm() - 1.0) > 1e-9 ||
            std::fabs(n.z()) > 1e-12 || !(p.env_stiffness >= 0.0) || !(p.env_damping >= 0.0) ||
            !std::isfinite(p.env_stiffness) || !std::isfinite(p.env_damping) || !(p.env_x_min <= p.env_x_max))
            return DP_ERR_ENV;
    }
    if (!(p.fric_eps > 0.0)) return DP_ERR_NONFINITE;
    if (!(p.noise_force >= 0.0) || !(p.noise_moment >= 0.0) || !(p.noise_contact >= 0.0) ||
        !(p.encoder_counts_per_rev >= 0.0) || !std::isfinite(p.noise_force) || !std::isfinite(p.noise_moment) ||
        !std::isfinite(p.noise_contact) || !std::isfinite(p.encoder_counts_per_rev))
        return DP_ERR_NOISE;
    if (p.substeps < 1 || p.substeps > 1000 || !(p.baumgarte_omega >= 0.0) || !std::isfinite(p.baumgarte_omega))
        return DP_ERR_INTEGRATOR;
    // the initial state must satisfy the grasp: the object pose from arm a, then check arm b
    ArmKin ka, kb;
    arm_[0].kinematics(p.q0[0], ka);
    arm_[1].kinematics(p.q0[1], kb);
    const double phi_o = angle_z(ka.R_ee) - grasp_phi_[0];
    const Mat3 Ro = rotz(phi_o);
    const Vec3 po = ka.p_ee - Ro * vec3(p.grasp_r[0]);
    const Vec3 pb = po + Ro * vec3(p.grasp_r[1]);
    if ((kb.p_ee - pb).head<2>().norm() > 1e-6 || std::fabs(wrap(angle_z(kb.R_ee) - phi_o - grasp_phi_[1])) > 1e-6)
        return DP_ERR_GRASP;
    return DP_OK;
}

void Plant::reset() {
    z_ = VecZ::Zero(nz_);
    zd_ = VecZ::Zero(nz_);
    for (int k = 0; k < DP_NARMS; ++k)
        for (int i = 0; i < n_[k]; ++i) z_(off_[k] + i) = p_.q0[k][i];
    ArmKin ka;
    arm_[0].kinematics(p_.q0[0], ka);
    const double phi_o = angle_z(ka.R_ee) - grasp_phi_[0];
    const Vec3 po = ka.p_ee - rotz(phi_o) * vec3(p_.grasp_r[0]);
    z_(io_) = po.x();
    z_(io_ + 1) = po.y();
    z_(io_ + 2) = phi_o;
    t_ = 0.0;
    t_ns_ = 0;
    last_dt_ = 1e-3;
    steps_ = 0;
    for (auto &row : tau_)
        for (double &v : row) v = 0.0;
    have_prev_enc_ = false;
    rng_.seed(p_.seed);
    evaluate(t_, z_, zd_, tau_, last_);
}

void Plant::constraint_error(const VecZ &z, double pos[DP_NARMS], double rot[DP_NARMS],
                             Eigen::Matrix<double, 6, 1> *phi) const {
    const double phi_o = z(io_ + 2);
    const Mat3 Ro = rotz(phi_o);
    const Vec3 po(z(io_), z(io_ + 1), 0.0);
    for (int k = 0; k < DP_NARMS; ++k) {
        ArmKin kk;
        arm_[k].kinematics(z.data() + off_[k], kk);
        const Vec3 e = kk.p_ee - po - Ro * vec3(p_.grasp_r[k]);
        const double er = wrap(angle_z(kk.R_ee) - phi_o - grasp_phi_[k]);
        if (pos) pos[k] = e.head<2>().norm();
        if (rot) rot[k] = std::fabs(er);
        if (phi) {
            (*phi)(3 * k) = e.x();
            (*phi)(3 * k + 1) = e.y();
            (*phi)(3 * k + 2) = er;
        }
    }
}

bool Plant::evaluate(double t, const VecZ &z, const VecZ &zd, const double tau[DP_NARMS][DP_MAX_DOF],
                     Eval &e) const {
    // Block form of the KKT system (M is block diagonal: arm a, arm b, object):
    //   M z'' = Q - h + G^T lambda,   G z'' = gamma
    // with G = [J_a 0 G_oa; 0 J_b G_ob]. Per arm X_k = M_k^-1 J_k^T, u_k = M_k^-1 (Q_k - h_k);
    //   A = G M^-1 G^T = diag(J_k X_k) + G_o M_o^-1 G_o^T  (6 x 6),  A lambda = gamma - G u.
    using Mat3N = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, DP_MAX_DOF>;
    using MatN3 = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, DP_MAX_DOF, 3>;
    using Mat6 = Eigen::Matrix<double, 6, 6>;
    e.zdd.resize(nz_);
    const double phi_o = z(io_ + 2), w_o = zd(io_ + 2);
    const double co = std::cos(phi_o), so = std::sin(phi_o);
    const Eigen::Vector3d vo(zd(io_), zd(io_ + 1), w_o);
    const double dis = p_.dis_amp[0] * std::sin(p_.dis_omega[0] * t) + p_.dis_amp[1] * std::sin(p_.dis_omega[1] * t);
    const double wb = p_.baumgarte_omega;

    Mat3N J[DP_NARMS];
    MatN3 X[DP_NARMS];
    VecN u[DP_NARMS];
    Mat3 Go[DP_NARMS];
    Vec6 gamma, Gu;
    Mat6 A = Mat6::Zero();
    for (int k = 0; k < DP_NARMS; ++k) {
        const int n = n_[k];
        const double *q = z.data() + off_[k];
        const double *qd = zd.data() + off_[k];
        ArmKin kk;
        arm_[k].kinematics(q, kk);
        Mat6N J6;
        arm_[k].jacobian(kk, J6);
        J[k].resize(3, n);
        J[k].row(0) = J6.row(0);
        J[k].row(1) = J6.row(1);
        J[k].row(2) = J6.row(5);
        double h[DP_MAX_DOF];
        Vec6 acc;
        arm_[k].rnea(kk, qd, nullptr, g_, h, &acc);
        MatN M;
        arm_[k].mass_matrix(kk, M);
        Eigen::LLT<MatN> llt(M);
        if (llt.info() != Eigen::Success) return false;
        VecN rhs(n);
        for (int i = 0; i < n; ++i) {
            const double fr = p_.fric_coulomb[k][i] * std::tanh(qd[i] / p_.fric_eps) + p_.fric_viscous[k][i] * qd[i];
            e.tau_dis[k][i] = -fr + p_.dis_joint_mask[k][i] * dis;   // (79), (80)
            rhs(i) = tau[k][i] + e.tau_dis[k][i] - h[i];
        }
        u[k] = llt.solve(rhs);
        X[k] = llt.solve(J[k].transpose());
        A.block<3, 3>(3 * k, 3 * k) = J[k] * X[k];
        // the object's columns: minus the grasp point's twist map [v + w x rr; w]
        const double rx = co * p_.grasp_r[k][0] - so * p_.grasp_r[k][1];
        const double ry = so * p_.grasp_r[k][0] + co * p_.grasp_r[k][1];
        Go[k] << -1.0, 0.0, ry, 0.0, -1.0, -rx, 0.0, 0.0, -1.0;
        // G' z' = Jdot qd - d/dt(w x rr)|_(w'=0) = Jdot qd + w^2 rr
        gamma(3 * k) = -(acc(0) + w_o * w_o * rx);
        gamma(3 * k + 1) = -(acc(1) + w_o * w_o * ry);
        gamma(3 * k + 2) = -acc(5);
        if (wb > 0.0) {   // Baumgarte: Phi'' + 2 w Phi' + w^2 Phi = 0
            const Eigen::Vector3d phi(kk.p_ee.x() - z(io_) - rx, kk.p_ee.y() - z(io_ + 1) - ry,
                                      wrap(angle_z(kk.R_ee) - phi_o - grasp_phi_[k]));
            Eigen::Map<const VecN> qdv(qd, n);
            const Eigen::Vector3d phid = J[k] * qdv + Go[k] * vo;
            gamma.segment<3>(3 * k) -= 2.0 * wb * phid + wb * wb * phi;
        }
    }
    // object: gravity, environment (50), disturbance (81)
    const Vec3 po(z(io_), z(io_ + 1), 0.0);
    Vec3 F = p_.obj_mass * g_;
    double Mz = 0.0;
    e.f_contact = 0.0;
    e.penetration = 0.0;
    if (p_.env_enabled) {
        const Vec3 n = vec3(p_.env_normal);
        const Vec3 rc(co * p_.contact_point[0] - so * p_.contact_point[1],
                      so * p_.contact_point[0] + co * p_.contact_point[1], 0.0);
        const Vec3 pc = po + rc;
        const double delta = (pc - vec3(p_.env_point)).dot(n);
        e.penetration = delta;
        if (delta > 0.0 && pc.x() >= p_.env_x_min && pc.x() <= p_.env_x_max) {
            const Vec3 vc(zd(io_) - w_o * rc.y(), zd(io_ + 1) + w_o * rc.x(), 0.0);
            double f = p_.env_stiffness * delta + p_.env_damping * vc.dot(n);
            if (f < 0.0) f = 0.0;
            e.f_contact = f;
            const Vec3 Fe = -f * n;
            F += Fe;
            Mz += rc.x() * Fe.y() - rc.y() * Fe.x();
        }
    }
    e.f_dis = (t >= p_.f_dis_t0 && t < p_.f_dis_t1) ? vec3(p_.f_dis) : Vec3::Zero();
    F += e.f_dis;
    const Eigen::Vector3d Moinv(1.0 / p_.obj_mass, 1.0 / p_.obj_mass, 1.0 / p_.obj_izz);
    const Eigen::Vector3d uo(F.x() * Moinv(0), F.y() * Moinv(1), Mz * Moinv(2));
    for (int k = 0; k < DP_NARMS; ++k) {
        for (int l = 0; l < DP_NARMS; ++l) A.block<3, 3>(3 * k, 3 * l) += Go[k] * Moinv.asDiagonal() * Go[l].transpose();
        Gu.segment<3>(3 * k) = J[k] * u[k] + Go[k] * uo;
    }
    Eigen::LLT<Mat6> la(A);
    if (la.info() != Eigen::Success) return false;
    e.lambda = la.solve(gamma - Gu);
    Eigen::Vector3d ao = uo;
    for (int k = 0; k < DP_NARMS; ++k) {
        e.zdd.segment(off_[k], n_[k]) = u[k] + X[k] * e.lambda.segment<3>(3 * k);
        ao += Moinv.asDiagonal() * (Go[k].transpose() * e.lambda.segment<3>(3 * k));
    }
    e.zdd.segment<3>(io_) = ao;
    return e.zdd.allFinite();
}

double Plant::energy(const VecZ &z, const VecZ &zd) const {
    double E = 0.0;
    for (int k = 0; k < DP_NARMS; ++k) {
        ArmKin kk;
        arm_[k].kinematics(z.data() + off_[k], kk);
        E += arm_[k].kinetic(kk, zd.data() + off_[k]) + arm_[k].potential(kk, g_);
    }
    const Vec3 po(z(io_), z(io_ + 1), 0.0);
    E += 0.5 * p_.obj_mass * (zd(io_) * zd(io_) + zd(io_ + 1) * zd(io_ + 1)) +
         0.5 * p_.obj_izz * zd(io_ + 2) * zd(io_ + 2) - p_.obj_mass * g_.dot(po);
    if (p_.env_enabled) {
        const Vec3 pc = po + rotz(z(io_ + 2)) * vec3(p_.contact_point);
        const double delta = (pc - vec3(p_.env_point)).dot(vec3(p_.env_normal));
        if (delta > 0.0 && pc.x() >= p_.env_x_min && pc.x() <= p_.env_x_max)
            E += 0.5 * p_.env_stiffness * delta * delta;
    }
    return E;
}

int32_t Plant::step(const double tau[DP_NARMS][DP_MAX_DOF], double dt) {
    if (status_ != DP_OK) return status_;
    if (!(dt > 0.0 && dt <= 1.0)) return DP_ERR_DT;
    for (int k = 0; k < DP_NARMS; ++k)
        if (!finite_all(tau[k], n_[k])) return DP_ERR_NONFINITE;
    for (int k = 0; k < DP_NARMS; ++k)
        for (int i = 0; i < DP_MAX_DOF; ++i) tau_[k][i] = i < n_[k] ? tau[k][i] : 0.0;
    const double h = dt / p_.substeps;
    const double t_start = t_;
    Eval e1, e2, e3, e4;
    for (int s = 0; s < p_.substeps; ++s) {
        const VecZ z0 = z_, v0 = zd_;
        if (!evaluate(t_, z0, v0, tau_, e1)) return DP_ERR_SINGULAR;
        const VecZ z2 = z0 + 0.5 * h * v0, v2 = v0 + 0.5 * h * e1.zdd;
        if (!evaluate(t_ + 0.5 * h, z2, v2, tau_, e2)) return DP_ERR_SINGULAR;
        const VecZ z3 = z0 + 0.5 * h * v2, v3 = v0 + 0.5 * h * e2.zdd;
        if (!evaluate(t_ + 0.5 * h, z3, v3, tau_, e3)) return DP_ERR_SINGULAR;
        const VecZ z4 = z0 + h * v3, v4 = v0 + h * e3.zdd;
        if (!evaluate(t_ + h, z4, v4, tau_, e4)) return DP_ERR_SINGULAR;
        z_ = z0 + (h / 6.0) * (v0 + 2.0 * v2 + 2.0 * v3 + v4);
        zd_ = v0 + (h / 6.0) * (e1.zdd + 2.0 * e2.zdd + 2.0 * e3.zdd + e4.zdd);
        t_ = t_start + (s + 1) * h;
    }
    // the clock counts whole nanoseconds, so that t_k = k dt exactly (no drift of a float sum)
    t_ns_ += static_cast<int64_t>(std::llround(dt * 1e9));
    t_ = static_cast<double>(t_ns_) * 1e-9;
    last_dt_ = dt;
    ++steps_;
    if (!evaluate(t_, z_, zd_, tau_, last_)) return DP_ERR_SINGULAR;
    return DP_OK;
}

void Plant::measure(dp_meas_t &m) {
    m = dp_meas_t{};
    m.t = t_;
    const double res = p_.encoder_counts_per_rev > 0.0 ? 2.0 * M_PI / p_.encoder_counts_per_rev : 0.0;
    for (int k = 0; k < DP_NARMS; ++k) {
        for (int i = 0; i < n_[k]; ++i) {
            const double q = z_(off_[k] + i);
            const double qe = res > 0.0 ? std::round(q / res) * res : q;
            m.q[k][i] = qe;
            if (p_.velocity_from_encoder)
                m.qd[k][i] = have_prev_enc_ ? (qe - q_enc_prev_[k][i]) / last_dt_ : 0.0;
            else
                m.qd[k][i] = zd_(off_[k] + i);
            q_enc_prev_[k][i] = qe;
        }
        // the wrench the end-effector exerts on the object is -lambda
        const double w[6] = {-last_.lambda(3 * k), -last_.lambda(3 * k + 1), 0.0, 0.0, 0.0, -last_.lambda(3 * k + 2)};
        for (int r = 0; r < 6; ++r) m.wrench[k][r] = w[r] + (r < 3 ? p_.noise_force : p_.noise_moment) * rng_.normal();
    }
    have_prev_enc_ = true;
    // a load cell: the true force plus noise, signed (clipping at 0 would bias the filtered force)
    m.f_contact = last_.f_contact + p_.noise_contact * rng_.normal();
}

void Plant::truth(dp_truth_t &gt) const {
    gt = dp_truth_t{};
    gt.t = t_;
    gt.steps = steps_;
    for (int k = 0; k < DP_NARMS; ++k) {
        for (int i = 0; i < n_[k]; ++i) {
            gt.q[k][i] = z_(off_[k] + i);
            gt.qd[k][i] = zd_(off_[k] + i);
            gt.qdd[k][i] = last_.zdd(off_[k] + i);
            gt.tau_applied[k][i] = tau_[k][i];
            gt.tau_disturbance[k][i] = last_.tau_dis[k][i];
        }
        gt.wrench[k][0] = -last_.lambda(3 * k);
        gt.wrench[k][1] = -last_.lambda(3 * k + 1);
        gt.wrench[k][5] = -last_.lambda(3 * k + 2);
    }
    gt.obj_p[0] = z_(io_);
    gt.obj_p[1] = z_(io_ + 1);
    const Mat3 R = rotz(z_(io_ + 2));
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) gt.obj_R[3 * r + c] = R(r, c);
    gt.obj_v[0] = zd_(io_);
    gt.obj_v[1] = zd_(io_ + 1);
    gt.obj_w[2] = zd_(io_ + 2);
    gt.f_contact = last_.f_contact;
    gt.penetration = last_.penetration;
    for (int j = 0; j < 3; ++j) gt.f_disturbance[j] = last_.f_dis(j);
    double pos[DP_NARMS], rot[DP_NARMS];
    constraint_error(z_, pos, rot, nullptr);
    gt.violation_pos = std::fmax(pos[0], pos[1]);
    gt.violation_rot = std::fmax(rot[0], rot[1]);
    gt.energy = energy(z_, zd_);
}

}  // namespace dp
