// The log messages both closed loops write from the plant's side: ground truth and the
// controller's reference (the in-process loop, host/sim, and the HIL plant host, host/hil).
#pragma once
#include <cstdint>

#include "dp_plant.h"
#include "dualarm/ground_truth_t.hpp"
#include "dualarm/setpoint_t.hpp"
extern "C" {
#include "vdc/vdc.h"
}

namespace dp {

template <class A, class B>
inline void copy_n(A *dst, const B *src, int n) {
    for (int i = 0; i < n; ++i) dst[i] = static_cast<A>(src[i]);
}

// Ground truth of cycle k; tau: the torques held over [t_k, t_k + dt). The first n joints of each
// arm are copied (the rest of the message stays 0).
inline dualarm::ground_truth_t truth_msg(int64_t k, int64_t utime, const dp_truth_t &g,
                                         const double tau[DP_NARMS][DP_MAX_DOF], int n) {
    dualarm::ground_truth_t m{};
    m.utime = utime;
    m.cycle = k;
    m.t = g.t;
    for (int a = 0; a < DP_NARMS; ++a) {
        copy_n(m.q[a], g.q[a], n);
        copy_n(m.qd[a], g.qd[a], n);
        copy_n(m.wrench[a], g.wrench[a], 6);
        copy_n(m.tau_applied[a], tau[a], n);
        copy_n(m.tau_disturbance[a], g.tau_disturbance[a], n);
    }
    copy_n(m.obj_p, g.obj_p, 3);
    copy_n(m.obj_R, g.obj_R, 9);
    copy_n(m.obj_v, g.obj_v, 3);
    copy_n(m.obj_w, g.obj_w, 3);
    m.f_contact = g.f_contact;
    copy_n(m.f_disturbance, g.f_disturbance, 3);
    m.constraint_violation = g.violation_pos;
    return m;
}

// The controller's internal reference of cycle k (vdc_ctrl_internal_setpoint) as a message.
inline dualarm::setpoint_t setpoint_msg(int64_t k, int64_t utime, const vdc_setpoint_t &sp) {
    dualarm::setpoint_t m{};
    m.utime = utime;
    m.cycle = k;
    copy_n(m.p, sp.p, 3);
    copy_n(m.v, sp.v, 3);
    copy_n(m.a, sp.a, 3);
    copy_n(m.R, sp.R, 9);
    copy_n(m.w, sp.w, 3);
    copy_n(m.wd, sp.wd, 3);
    m.f_env_d = static_cast<float>(sp.f_env_d);
    for (int a = 0; a < DP_NARMS; ++a) copy_n(m.f_int_d[a], sp.f_int_d[a], 6);
    return m;
}

}  // namespace dp
