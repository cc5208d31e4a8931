// The spatial closed chain (dp_spatial.h): two arms in 3-D, the free box they hold, the table.
#pragma once
#include <cstdint>

#include "arm_dynamics.hpp"
#include "dp_spatial.h"
#include "plant.hpp"

namespace dp {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat12 = Eigen::Matrix<double, 12, 12>;
using Vec12 = Eigen::Matrix<double, 12, 1>;
using VecX = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, DP_SPATIAL_NX_MAX, 1>;

// What one evaluation of the spatial dynamics gives.
struct SpatialEval {
    double qdd[DP_NARMS][DP_MAX_DOF] = {};
    Vec6 acc_o = Vec6::Zero();        // [a_o; wd_o], world
    Vec12 lambda = Vec12::Zero();     // wrench of the box on end-effector k, [f; n], world, at its origin
    double f_contact = 0.0, penetration = 0.0;
    double tau_dis[DP_NARMS][DP_MAX_DOF] = {};
    Vec3 f_dis = Vec3::Zero();
    double viol_pos[DP_NARMS] = {}, viol_rot[DP_NARMS] = {};
};

class SpatialChain {
public:
    explicit SpatialChain(const dp_spatial_params_t &p);
    int32_t status() const { return status_; }
    void reset();
    int32_t step(const double tau[DP_NARMS][DP_MAX_DOF], double dt);
    void measure(dp_meas_t &m);
    void truth(dp_truth_t &gt) const;
    int nx() const { return nx_; }
    int n(int k) const { return n_[k]; }
    const VecX &state() const { return x_; }
    int32_t set_state(const double *x);
    /** The torques held at the current state and time (the next step replaces them): the constraint forces,
     *  the wrist wrenches and the accelerations under them, without a step. */
    int32_t hold(const double tau[DP_NARMS][DP_MAX_DOF]);
    // x: the state layout of dp_spatial.h
    bool evaluate(double t, const VecX &x, const double tau[DP_NARMS][DP_MAX_DOF], SpatialEval &e) const;
    void normalise_quaternion(VecX &x) const;

private:
    int32_t validate() const;
    int32_t initial_state();
    double disturbance(double t) const;
    // the torques of step and hold into tau_ (0 beyond each arm's joints); false if one is not finite
    bool set_tau(const double tau[DP_NARMS][DP_MAX_DOF]);
    // dx/dt at (t, x) with torques tau; false if the constraint system is singular
    bool derivative(double t, const VecX &x, const double tau[DP_NARMS][DP_MAX_DOF], VecX &dx,
                    SpatialEval &e) const;
    double energy(const VecX &x, const SpatialEval &e) const;

    dp_spatial_params_t p_;
    ArmDynamics arm_[DP_NARMS];
    int n_[DP_NARMS];
    int oq_[DP_NARMS];   // offset of arm k's joints in x
    int ov_[DP_NARMS];   // offset of arm k's joint rates in x
    int op_, oquat_, ovo_, owo_;   // offsets of p_o, the quaternion, v_o, w_o
    int nx_;
    Vec3 g_;
    Mat3 Ic_;            // the box's inertia about its centre, box axes
    Vec3 gp_[DP_NARMS];  // grasp points in the box frame
    Mat3 gR_[DP_NARMS];  // grasp orientations in the box frame
    int32_t status_;
    // state
    double t_ = 0.0;
    int64_t t_ns_ = 0;
    double last_dt_ = 1e-3;
    uint64_t steps_ = 0;
    VecX x_, x0_;
    double tau_[DP_NARMS][DP_MAX_DOF] = {};
    Encoders enc_;
    SpatialEval last_;
    Rng rng_;
};

}  // namespace dp
