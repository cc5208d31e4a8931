// The closed chain: two arms, the rigid object they hold, the environment.
// Generalised coordinates z = [q_a, q_b, x_o, y_o, phi_o]; see dp_plant.h.
#pragma once
#include <cmath>
#include <cstdint>

#include "arm_dynamics.hpp"
#include "planar_arm.hpp"

namespace dp {

constexpr int kMaxZ = 2 * DP_MAX_DOF + 3;
using VecZ = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxZ, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

inline bool finite_all(const double *v, int n) {
    for (int i = 0; i < n; ++i)
        if (!std::isfinite(v[i])) return false;
    return true;
}

// the sensors' parameters of both plants: noise levels and encoder resolution finite and not negative
inline bool sensor_params_ok(double noise_force, double noise_moment, double noise_contact, double counts_per_rev) {
    return noise_force >= 0.0 && noise_moment >= 0.0 && noise_contact >= 0.0 && counts_per_rev >= 0.0 &&
           std::isfinite(noise_force) && std::isfinite(noise_moment) && std::isfinite(noise_contact) &&
           std::isfinite(counts_per_rev);
}

// the integrator's parameters of both plants: 1 to 1000 RK4 sub-steps a period, a Baumgarte rate finite and >= 0
inline bool integrator_params_ok(int32_t substeps, double baumgarte_omega) {
    return substeps >= 1 && substeps <= 1000 && baumgarte_omega >= 0.0 && std::isfinite(baumgarte_omega);
}

// The joint encoders of both plants: positions quantised to 2 pi / counts_per_rev (0: not quantised);
// velocities the backward difference of the quantised positions over the last period (0 at the first
// reading after a reset), or the true rates.
class Encoders {
public:
    void reset() { have_prev_ = false; }
    // arm k's n joints at q, qd into m.q[k], m.qd[k]; then next_reading() once all arms are read
    void read(int k, int n, const double *q, const double *qd, double counts_per_rev, bool from_encoder, double dt,
              dp_meas_t &m) {
        const double res = counts_per_rev > 0.0 ? 2.0 * M_PI / counts_per_rev : 0.0;
        for (int i = 0; i < n; ++i) {
            const double qe = res > 0.0 ? std::round(q[i] / res) * res : q[i];
            m.q[k][i] = qe;
            m.qd[k][i] = from_encoder ? (have_prev_ ? (qe - prev_[k][i]) / dt : 0.0) : qd[i];
            prev_[k][i] = qe;
        }
    }
    void next_reading() { have_prev_ = true; }

private:
    double prev_[DP_NARMS][DP_MAX_DOF] = {};
    bool have_prev_ = false;
};

// Deterministic normal variates (splitmix64 + Box-Muller): identical on every platform.
class Rng {
public:
    explicit Rng(uint64_t seed = 1) : s_(seed) {}
    void seed(uint64_t s) { s_ = s; have_ = false; }
    uint64_t next();
    double uniform();   // (0, 1)
    double normal();

private:
    uint64_t s_;
    bool have_ = false;
    double spare_ = 0.0;
};

// Everything the dynamics evaluation produces at one state.
struct Eval {
    VecZ zdd;                         // generalised accelerations
    Eigen::Matrix<double, 6, 1> lambda;  // [arm a (fx, fy, mz); arm b]: wrench the object exerts on each end-effector
    double f_contact = 0.0, penetration = 0.0;
    double tau_dis[DP_NARMS][DP_MAX_DOF] = {};
    Vec3 f_dis = Vec3::Zero();
};

// The part of an evaluation that does not depend on the motor torques (the
// state's kinematics, mass matrices, constraint system and its factor): a
// step's first RK4 stage starts at the state the last step ended in, where
// only the torques are new, so it reuses this from the post-step evaluation.
struct Prepared {
    bool valid = false;
    double L[DP_NARMS][DP_MAX_DOF][DP_MAX_DOF];   // Cholesky factor of M_k
    double Y[DP_NARMS][3][DP_MAX_DOF];            // rows: L_k^-1 J_k^T
    double v0[DP_NARMS][DP_MAX_DOF];              // L_k^-1 (tau_dis - h)
    double A[6][6];                               // Cholesky factor of G M^-1 G^T
    double gamma[6];
    double rx[DP_NARMS], ry[DP_NARMS];            // grasp point k from the object's centre, world [m]:
                                                  // G_ok = -[[1, 0, -ry], [0, 1, rx], [0, 0, 1]]
    double uo[3];                                 // object: M_o^-1 F_ext
    Eval e;                                       // the torque-free fields of the result
    PlanarKin kin[DP_NARMS];                      // the state's kinematics (for the ground truth)
    double phi_o = 0.0, co = 1.0, so = 0.0;       // the object's angle, its cos and sin
    bool in_contact = false;                      // the environment's spring is compressed
};

class Plant {
public:
    explicit Plant(const dp_plant_params_t &p);
    int32_t status() const { return status_; }
    void reset();
    int32_t step(const double tau[DP_NARMS][DP_MAX_DOF], double dt);
    void measure(dp_meas_t &m);
    void truth(dp_truth_t &gt) const;

private:
    int32_t validate() const;
    // z'' and lambda at (t, z, z'), motor torques tau: the planar form in two parts
    // (evaluate_planar below), and the general 3-D form it is checked against (evaluate_generic)
    // near: a preparation at a nearby state (the step's start) whose sin/cos
    // the stage's are rotated from; nullptr: libm throughout
    // runtime_sizes: the run-time-sized form even where a compile-time one
    // exists (both arms with 3 joints: prepare_n<3>); the two are bit for bit equal
    bool prepare(double t, double dis, const VecZ &z, const VecZ &zd, Prepared &pr,
                 const Prepared *near = nullptr, bool runtime_sizes = false) const;
    template <int N>
    bool prepare_n(double t, double dis, const VecZ &z, const VecZ &zd, Prepared &pr, const Prepared *near) const;
    template <int N>
    bool finish_n(const Prepared &pr, const double tau[DP_NARMS][DP_MAX_DOF], Eval &e) const;
    double disturbance(double t) const;   // the joint torque disturbance (80) at t [N m]
    bool finish(const Prepared &pr, const double tau[DP_NARMS][DP_MAX_DOF], Eval &e, bool runtime_sizes = false) const;

public:
    bool evaluate_generic(double t, const VecZ &z, const VecZ &zd, const double tau[DP_NARMS][DP_MAX_DOF],
                          Eval &e) const;
    bool evaluate_planar(double t, const VecZ &z, const VecZ &zd, const double tau[DP_NARMS][DP_MAX_DOF], Eval &e,
                         bool runtime_sizes = false) const {
        Prepared pr;
        return prepare(t, disturbance(t), z, zd, pr, nullptr, runtime_sizes) && finish(pr, tau, e, runtime_sizes);
    }
    int nz() const { return nz_; }

private:
    // at the state pr was prepared at (z, z')
    void constraint_error(const VecZ &z, const Prepared &pr, double pos[DP_NARMS], double rot[DP_NARMS]) const;
    double energy(const VecZ &z, const VecZ &zd, const Prepared &pr) const;

    dp_plant_params_t p_;
    ArmDynamics arm_[DP_NARMS];   // general 3-D form: the reference
    PlanarArm parm_[DP_NARMS];    // planar form: the working path
    int n_[DP_NARMS];
    int off_[DP_NARMS];   // offset of arm k's joints in z
    int io_;              // offset of the object's coordinates in z
    int nz_;
    double grasp_phi_[DP_NARMS];
    double m_inv_, izz_inv_;   // the object's M_o^-1 = diag(m_inv_, m_inv_, izz_inv_)
    Vec3 g_;
    int32_t status_;
    // state
    double t_ = 0.0;
    int64_t t_ns_ = 0;
    double last_dt_ = 1e-3;
    uint64_t steps_ = 0;
    VecZ z_, zd_;
    double tau_[DP_NARMS][DP_MAX_DOF] = {};
    Encoders enc_;
    Eval last_;           // evaluation at the current state with the held torques
    Prepared pre_;        // its torque-free part, for the next step's first stage
    Rng rng_;
};

}  // namespace dp
