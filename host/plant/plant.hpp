// The closed chain: two arms, the rigid object they hold, the environment.
// Generalised coordinates z = [q_a, q_b, x_o, y_o, phi_o]; see dp_plant.h.
#pragma once
#include <cstdint>

#include "arm_dynamics.hpp"

namespace dp {

constexpr int kMaxZ = 2 * DP_MAX_DOF + 3;
using VecZ = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxZ, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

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
    // z'' and lambda at (t, z, z'), motor torques tau
    bool evaluate(double t, const VecZ &z, const VecZ &zd, const double tau[DP_NARMS][DP_MAX_DOF], Eval &e) const;
    void constraint_error(const VecZ &z, double pos[DP_NARMS], double rot[DP_NARMS], Eigen::Matrix<double, 6, 1> *phi) const;
    double energy(const VecZ &z, const VecZ &zd) const;

    dp_plant_params_t p_;
    ArmDynamics arm_[DP_NARMS];
    int n_[DP_NARMS];
    int off_[DP_NARMS];   // offset of arm k's joints in z
    int io_;              // offset of the object's coordinates in z
    int nz_;
    double grasp_phi_[DP_NARMS];
    Vec3 g_;
    int32_t status_;
    // state
    double t_ = 0.0;
    int64_t t_ns_ = 0;
    double last_dt_ = 1e-3;
    uint64_t steps_ = 0;
    VecZ z_, zd_;
    double tau_[DP_NARMS][DP_MAX_DOF] = {};
    double q_enc_prev_[DP_NARMS][DP_MAX_DOF] = {};
    bool have_prev_enc_ = false;
    Eval last_;           // evaluation at the current state with the held torques
    Rng rng_;
};

}  // namespace dp
