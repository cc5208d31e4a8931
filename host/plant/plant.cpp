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
// an angle into [-pi, pi] (by whole turns: no transcendental function)
static double wrap(double a) {
    if (a >= -M_PI && a <= M_PI) return a;
    return a - 2.0 * M_PI * std::nearbyint(a * (0.5 / M_PI));
}
static double angle_z(const Mat3 &R) { return std::atan2(R(1, 0), R(0, 0)); }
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
    : p_(p),
      arm_{ArmDynamics(clamped(p.arm[0])), ArmDynamics(clamped(p.arm[1]))},
      parm_{PlanarArm(clamped(p.arm[0])), PlanarArm(clamped(p.arm[1]))},
      rng_(p.seed) {
    n_[0] = clamp_dof(p.arm[0].n_dof);
    n_[1] = clamp_dof(p.arm[1].n_dof);
    off_[0] = 0;
    off_[1] = n_[0];
    io_ = n_[0] + n_[1];
    nz_ = io_ + 3;
    g_ = vec3(p.gravity);
    for (int k = 0; k < DP_NARMS; ++k) grasp_phi_[k] = angle_z(mat3(p.grasp_R[k]));
    m_inv_ = 1.0 / p.obj_mass;
    izz_inv_ = 1.0 / p.obj_izz;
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
    if (!sensor_params_ok(p.noise_force, p.noise_moment, p.noise_contact, p.encoder_counts_per_rev)) return DP_ERR_NOISE;
    if (!integrator_params_ok(p.substeps, p.baumgarte_omega)) return DP_ERR_INTEGRATOR;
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
    enc_.reset();
    rng_.seed(p_.seed);
    if (!(prepare(t_, disturbance(t_), z_, zd_, pre_) && finish(pre_, tau_, last_))) pre_.valid = false;
}

void Plant::constraint_error(const VecZ &z, const Prepared &pr, double pos[DP_NARMS], double rot[DP_NARMS]) const {
    const double phi_o = z(io_ + 2);
    for (int k = 0; k < DP_NARMS; ++k) {
        const PlanarKin &kk = pr.kin[k];
        const double ex = kk.ex - z(io_) - pr.rx[k];
        const double ey = kk.ey - z(io_ + 1) - pr.ry[k];
        pos[k] = std::hypot(ex, ey);
        rot[k] = std::fabs(wrap(kk.eth - phi_o - grasp_phi_[k]));
    }
}

bool Plant::evaluate_generic(double t, const VecZ &z, const VecZ &zd, const double tau[DP_NARMS][DP_MAX_DOF],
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

// The planar form of the same KKT system (planar_arm.hpp for the arm terms).
// With M_k = L_k L_k^T and Y_k = L_k^-1 J_k^T:
//   J_k M_k^-1 J_k^T = Y_k^T Y_k,   J_k M_k^-1 r = Y_k^T (L_k^-1 r),
//   q_k'' = L_k^-T (L_k^-1 (tau_k + tau_dis - h_k) + Y_k lambda_k).
// L_k^-1 (tau_k + tau_dis - h_k) is formed as v0_k + L_k^-1 tau_k, so that a
// stage finished from a cached preparation is bit for bit a fresh one.
double Plant::disturbance(double t) const {
    return p_.dis_amp[0] * std::sin(p_.dis_omega[0] * t) + p_.dis_amp[1] * std::sin(p_.dis_omega[1] * t);
}

bool Plant::prepare(double t, double dis, const VecZ &z, const VecZ &zd, Prepared &pr, const Prepared *near,
                    bool runtime_sizes) const {
    if (n_[0] == 3 && n_[1] == 3 && !runtime_sizes) return prepare_n<3>(t, dis, z, zd, pr, near);
    return prepare_n<0>(t, dis, z, zd, pr, near);
}

bool Plant::finish(const Prepared &pr, const double tau[DP_NARMS][DP_MAX_DOF], Eval &e, bool runtime_sizes) const {
    if (n_[0] == 3 && n_[1] == 3 && !runtime_sizes) return finish_n<3>(pr, tau, e);
    return finish_n<0>(pr, tau, e);
}

template <int N>
bool Plant::prepare_n(double t, double dis, const VecZ &z, const VecZ &zd, Prepared &pr, const Prepared *near) const {
    Eval &e = pr.e;
    pr.valid = false;
    const double phi_o = z(io_ + 2), w_o = zd(io_ + 2);
    double co, so;
    if (!(near && rotate_near(near->co, near->so, phi_o - near->phi_o, co, so))) {
        co = std::cos(phi_o);
        so = std::sin(phi_o);
    }
    pr.phi_o = phi_o;
    pr.co = co;
    pr.so = so;
    pr.in_contact = false;
    const double vo[3] = {zd(io_), zd(io_ + 1), w_o};
    const double wb = p_.baumgarte_omega;
    double (&A)[6][6] = pr.A;
    for (int k = 0; k < DP_NARMS; ++k) {
        const int n = N > 0 ? N : n_[k];
        const double *q = z.data() + off_[k];
        const double *qd = zd.data() + off_[k];
        PlanarKin &kk = pr.kin[k];
        parm_[k].kinematics<N>(q, kk, near ? &near->kin[k] : nullptr);
        double J[3][DP_MAX_DOF];
        parm_[k].jacobian<N>(kk, J);
        double h[DP_MAX_DOF], acc[2];
        parm_[k].bias<N>(kk, qd, g_.x(), g_.y(), h, acc);
        MatD &L = pr.L[k];
        parm_[k].mass_matrix<N>(kk, L);
        if (!cholesky_t<N>(L, n)) return false;
        for (int i = 0; i < n; ++i) {
            const double fr = p_.fric_coulomb[k][i] * std::tanh(qd[i] / p_.fric_eps) + p_.fric_viscous[k][i] * qd[i];
            e.tau_dis[k][i] = -fr + p_.dis_joint_mask[k][i] * dis;   // (79), (80)
            pr.v0[k][i] = e.tau_dis[k][i] - h[i];
        }
        forward_sub_t<N>(L, n, pr.v0[k]);
        for (int r = 0; r < 3; ++r) {
            for (int i = 0; i < n; ++i) pr.Y[k][r][i] = J[r][i];
            forward_sub_t<N>(L, n, pr.Y[k][r]);
        }
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c <= r; ++c) {
                double a = 0.0;
                for (int i = 0; i < n; ++i) a += pr.Y[k][r][i] * pr.Y[k][c][i];
                A[3 * k + r][3 * k + c] = a;
            }
        // the object's columns: minus the grasp point's twist map [v + w x rr; w]
        const double rx = co * p_.grasp_r[k][0] - so * p_.grasp_r[k][1];
        const double ry = so * p_.grasp_r[k][0] + co * p_.grasp_r[k][1];
        pr.rx[k] = rx;
        pr.ry[k] = ry;
        // G' z' = Jdot qd + w_o^2 rr (the end-effector's angular acceleration at q'' = 0 is 0)
        double *gm = pr.gamma + 3 * k;
        gm[0] = -(acc[0] + w_o * w_o * rx);
        gm[1] = -(acc[1] + w_o * w_o * ry);
        gm[2] = 0.0;
        if (wb > 0.0) {   // Baumgarte: Phi'' + 2 w Phi' + w^2 Phi = 0
            const double phi[3] = {kk.ex - z(io_) - rx, kk.ey - z(io_ + 1) - ry, wrap(kk.eth - phi_o - grasp_phi_[k])};
            double phid[3] = {-vo[0] + ry * vo[2], -vo[1] - rx * vo[2], -vo[2]};   // G_ok v_o, then + J_k q'
            for (int i = 0; i < n; ++i) {
                phid[0] += J[0][i] * qd[i];
                phid[1] += J[1][i] * qd[i];
                phid[2] += qd[i];
            }
            for (int r = 0; r < 3; ++r) gm[r] -= 2.0 * wb * phid[r] + wb * wb * phi[r];
        }
    }
    // object: gravity, environment (50), disturbance (81)
    double Fx = p_.obj_mass * g_.x(), Fy = p_.obj_mass * g_.y(), Mz = 0.0;
    e.f_contact = 0.0;
    e.penetration = 0.0;
    if (p_.env_enabled) {
        const double nx = p_.env_normal[0], ny = p_.env_normal[1];
        const double rcx = co * p_.contact_point[0] - so * p_.contact_point[1];
        const double rcy = so * p_.contact_point[0] + co * p_.contact_point[1];
        const double pcx = z(io_) + rcx, pcy = z(io_ + 1) + rcy;
        const double delta = (pcx - p_.env_point[0]) * nx + (pcy - p_.env_point[1]) * ny;
        e.penetration = delta;
        if (delta > 0.0 && pcx >= p_.env_x_min && pcx <= p_.env_x_max) {
            pr.in_contact = true;
            const double vcx = zd(io_) - w_o * rcy, vcy = zd(io_ + 1) + w_o * rcx;
            double f = p_.env_stiffness * delta + p_.env_damping * (vcx * nx + vcy * ny);
            if (f < 0.0) f = 0.0;
            e.f_contact = f;
            const double Fex = -f * nx, Fey = -f * ny;
            Fx += Fex;
            Fy += Fey;
            Mz += rcx * Fey - rcy * Fex;
        }
    }
    e.f_dis = (t >= p_.f_dis_t0 && t < p_.f_dis_t1) ? vec3(p_.f_dis) : Vec3::Zero();
    Fx += e.f_dis.x();
    Fy += e.f_dis.y();
    pr.uo[0] = Fx * m_inv_;
    pr.uo[1] = Fy * m_inv_;
    pr.uo[2] = Mz * izz_inv_;
    // A += G_o M_o^-1 G_o^T (lower triangle). With G_ok = -[[1, 0, -r_y], [0, 1, r_x], [0, 0, 1]]
    // (r = r_k) and M_o^-1 = diag(m, m, i): block (k, l) =
    //   [[m + i ry_k ry_l, -i ry_k rx_l, -i ry_k], [-i rx_k ry_l, m + i rx_k rx_l, i rx_k], [-i ry_l, i rx_l, i]]
    for (int k = 0; k < DP_NARMS; ++k)
        for (int l = 0; l <= k; ++l) {
            const double rxk = pr.rx[k], ryk = pr.ry[k], rxl = pr.rx[l], ryl = pr.ry[l];
            const double m = m_inv_, i = izz_inv_;
            const double B[3][3] = {{m + i * ryk * ryl, -i * ryk * rxl, -i * ryk},
                                    {-i * rxk * ryl, m + i * rxk * rxl, i * rxk},
                                    {-i * ryl, i * rxl, i}};
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c) {
                    if (k == l && c > r) continue;
                    if (k == l)
                        A[3 * k + r][3 * l + c] += B[r][c];
                    else
                        A[3 * k + r][3 * l + c] = B[r][c];
                }
        }
    if (!cholesky_n<6, 6>(A)) return false;
    pr.valid = true;
    return true;
}

template <int N>
bool Plant::finish_n(const Prepared &pr, const double tau[DP_NARMS][DP_MAX_DOF], Eval &e) const {
    e.zdd.resize(nz_);
    e.f_contact = pr.e.f_contact;
    e.penetration = pr.e.penetration;
    e.f_dis = pr.e.f_dis;
    double v[DP_NARMS][DP_MAX_DOF];
    double lam[6];
    for (int k = 0; k < DP_NARMS; ++k) {
        const int n = N > 0 ? N : n_[k];
        double lt[DP_MAX_DOF];
        for (int i = 0; i < n; ++i) {
            e.tau_dis[k][i] = pr.e.tau_dis[k][i];
            lt[i] = tau[k][i];
        }
        forward_sub_t<N>(pr.L[k], n, lt);
        for (int i = 0; i < n; ++i) v[k][i] = pr.v0[k][i] + lt[i];
        // lambda's right-hand side: gamma - G M^-1 (Q - h); G_ok u_o = [-u_x + r_y u_w, -u_y - r_x u_w, -u_w]
        const double rx = pr.rx[k], ry = pr.ry[k];
        const double gu[3] = {-pr.uo[0] + ry * pr.uo[2], -pr.uo[1] - rx * pr.uo[2], -pr.uo[2]};
        for (int r = 0; r < 3; ++r) {
            double a = 0.0;
            for (int i = 0; i < n; ++i) a += pr.Y[k][r][i] * v[k][i];
            lam[3 * k + r] = pr.gamma[3 * k + r] - (a + gu[r]);
        }
    }
    forward_sub_n<6, 6>(pr.A, lam);
    backward_sub_n<6, 6>(pr.A, lam);
    for (int i = 0; i < 6; ++i) e.lambda(i) = lam[i];
    double ao[3] = {pr.uo[0], pr.uo[1], pr.uo[2]};
    for (int k = 0; k < DP_NARMS; ++k) {
        const int n = N > 0 ? N : n_[k];
        const double *l = lam + 3 * k;
        double x[DP_MAX_DOF];
        for (int i = 0; i < n; ++i) x[i] = v[k][i] + pr.Y[k][0][i] * l[0] + pr.Y[k][1][i] * l[1] + pr.Y[k][2][i] * l[2];
        backward_sub_t<N>(pr.L[k], n, x);
        for (int i = 0; i < n; ++i) e.zdd(off_[k] + i) = x[i];
        // G_ok^T lambda_k = [-l_x, -l_y, r_y l_x - r_x l_y - l_w]
        ao[0] += m_inv_ * -l[0];
        ao[1] += m_inv_ * -l[1];
        ao[2] += izz_inv_ * (pr.ry[k] * l[0] - pr.rx[k] * l[1] - l[2]);
    }
    for (int c = 0; c < 3; ++c) e.zdd(io_ + c) = ao[c];
    return e.zdd.allFinite();
}

double Plant::energy(const VecZ &z, const VecZ &zd, const Prepared &pr) const {
    double E = 0.0;
    for (int k = 0; k < DP_NARMS; ++k) {
        const int n = n_[k];
        const double *qd = zd.data() + off_[k];
        // T_k = |L_k^T q'|^2 / 2 (M_k = L_k L_k^T; the factor's diagonal holds 1 / L_ii)
        double T = 0.0;
        for (int i = 0; i < n; ++i) {
            double v = qd[i] / pr.L[k][i][i];
            for (int r = i + 1; r < n; ++r) v += pr.L[k][r][i] * qd[r];
            T += v * v;
        }
        E += 0.5 * T + parm_[k].potential(pr.kin[k], g_.x(), g_.y());
    }
    E += 0.5 * p_.obj_mass * (zd(io_) * zd(io_) + zd(io_ + 1) * zd(io_ + 1)) +
         0.5 * p_.obj_izz * zd(io_ + 2) * zd(io_ + 2) - p_.obj_mass * (g_.x() * z(io_) + g_.y() * z(io_ + 1));
    if (pr.in_contact) E += 0.5 * p_.env_stiffness * pr.e.penetration * pr.e.penetration;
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
    Prepared pr;
    // the stages' sin/cos are rotated from the step's start (prepare's near)
    const Prepared *near = pre_.valid ? &pre_ : nullptr;
    const auto stage = [&](double t, double dis, const VecZ &z, const VecZ &zd, Eval &e) {
        return prepare(t, dis, z, zd, pr, near) && finish(pr, tau_, e);
    };
    const int nz = nz_;
    VecZ z0(nz), v0(nz), z2(nz), v2(nz), z3(nz), v3(nz), z4(nz), v4(nz);
    for (int s = 0; s < p_.substeps; ++s) {
        z0 = z_;
        v0 = zd_;
        const double dis_mid = disturbance(t_ + 0.5 * h);   // (80) at the two middle stages
        const double hh = 0.5 * h, h6 = h / 6.0;
        // the first stage of the first sub-step is the state the last step ended in
        if (s == 0 && pre_.valid) {
            if (!finish(pre_, tau_, e1)) return DP_ERR_SINGULAR;
        } else if (!stage(t_, disturbance(t_), z0, v0, e1)) {
            return DP_ERR_SINGULAR;
        }
        // the stage states element by element, in the order the vector expressions evaluated them
        for (int i = 0; i < nz; ++i) {
            z2(i) = z0(i) + hh * v0(i);
            v2(i) = v0(i) + hh * e1.zdd(i);
        }
        if (!stage(t_ + 0.5 * h, dis_mid, z2, v2, e2)) return DP_ERR_SINGULAR;
        for (int i = 0; i < nz; ++i) {
            z3(i) = z0(i) + hh * v2(i);
            v3(i) = v0(i) + hh * e2.zdd(i);
        }
        if (!stage(t_ + 0.5 * h, dis_mid, z3, v3, e3)) return DP_ERR_SINGULAR;
        for (int i = 0; i < nz; ++i) {
            z4(i) = z0(i) + h * v3(i);
            v4(i) = v0(i) + h * e3.zdd(i);
        }
        if (!stage(t_ + h, disturbance(t_ + h), z4, v4, e4)) return DP_ERR_SINGULAR;
        for (int i = 0; i < nz; ++i) {
            z_(i) = z0(i) + h6 * (((v0(i) + 2.0 * v2(i)) + 2.0 * v3(i)) + v4(i));
            zd_(i) = v0(i) + h6 * (((e1.zdd(i) + 2.0 * e2.zdd(i)) + 2.0 * e3.zdd(i)) + e4.zdd(i));
        }
        t_ = t_start + (s + 1) * h;
    }
    // the clock counts whole nanoseconds, so that t_k = k dt exactly (no drift of a float sum)
    t_ns_ += static_cast<int64_t>(std::llround(dt * 1e9));
    t_ = static_cast<double>(t_ns_) * 1e-9;
    last_dt_ = dt;
    ++steps_;
    if (!prepare(t_, disturbance(t_), z_, zd_, pre_) || !finish(pre_, tau_, last_)) {
        pre_.valid = false;
        return DP_ERR_SINGULAR;
    }
    return DP_OK;
}

void Plant::measure(dp_meas_t &m) {
    m = dp_meas_t{};
    m.t = t_;
    for (int k = 0; k < DP_NARMS; ++k) {
        enc_.read(k, n_[k], z_.data() + off_[k], zd_.data() + off_[k], p_.encoder_counts_per_rev,
                  p_.velocity_from_encoder != 0, last_dt_, m);
        // the wrench the end-effector exerts on the object is -lambda
        const double w[6] = {-last_.lambda(3 * k), -last_.lambda(3 * k + 1), 0.0, 0.0, 0.0, -last_.lambda(3 * k + 2)};
        for (int r = 0; r < 6; ++r) m.wrench[k][r] = w[r] + (r < 3 ? p_.noise_force : p_.noise_moment) * rng_.normal();
    }
    enc_.next_reading();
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
    // the kinematics of the current state, from its preparation
    Prepared fresh;
    const Prepared *pr = &pre_;
    if (!pre_.valid) {
        prepare(t_, disturbance(t_), z_, zd_, fresh);
        pr = &fresh;
    }
    double pos[DP_NARMS], rot[DP_NARMS];
    constraint_error(z_, *pr, pos, rot);
    gt.violation_pos = std::fmax(pos[0], pos[1]);
    gt.violation_rot = std::fmax(rot[0], rot[1]);
    gt.energy = energy(z_, zd_, *pr);
}

}  // namespace dp
