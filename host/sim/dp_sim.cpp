// The in-process lockstep loop (dp_sim.h).
#include "dp_sim.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <new>
#include <string>
#include <vector>

#include "dualarm/command_t.hpp"
#include "dualarm/diagnostics_t.hpp"
#include "dualarm/ground_truth_t.hpp"
#include "dualarm/plant_state_t.hpp"
#include "dualarm/run_info_t.hpp"
#include "dualarm/setpoint_t.hpp"
#include "lcm_log.hpp"
#include "log_msgs.hpp"
extern "C" {
#include "vdc/vdc.h"
}

using dp::copy_n;

// the controller build's dimensions (its preset, vdc_config.h) against the messages' (7 joints, 6 rows, 10
// link parameters): a planar3 build fills the first of them, the rest stays 0
constexpr int ND = VDC_MAX_DOF < 7 ? VDC_MAX_DOF : 7;
constexpr int NT = VDC_TASK_MAX < 6 ? VDC_TASK_MAX : 6;
constexpr int NP = VDC_LINK_NP_MAX < 10 ? VDC_LINK_NP_MAX : 10;

// a measurement as the controller gets it: the float and the fixed-point build as the wire carries it (STATE's
// floats, then the build's scalar), so that the loop in process hands them what their controller process receives
// over LCM; the double build, the reference, the plant's double itself
#if defined(VDC_REAL_DOUBLE)
inline vdc_real meas_value(double x) { return x; }
#else
inline vdc_real meas_value(double x) { return static_cast<vdc_real>(static_cast<float>(x)); }
#endif
// a torque as the plant gets it: as COMMAND carries it (a float) from the float and the fixed-point build, the
// double build's own
#if defined(VDC_REAL_DOUBLE)
inline double command_value(vdc_real x) { return x; }
#else
inline double command_value(vdc_real x) { return static_cast<double>(static_cast<float>(x)); }
#endif
template <typename A>
inline void copy_meas(A *dst, const double *src, int n) {
    for (int i = 0; i < n; ++i) dst[i] = meas_value(src[i]);
}

namespace {
int64_t now_ns() {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
int64_t median(std::vector<int64_t> v) {
    if (v.empty()) return 0;
    const size_t m = v.size() / 2;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(m), v.end());
    return v[m];
}
}  // namespace

struct dp_sim {
    dp_plant_t *plant = nullptr;
    vdc_ctrl_params_t p;
    vdc_ctrl_t c;
    double dt = 1e-3;
    int64_t k = 0;
    std::string prefix = "DUALARM_";
    dp::LcmLogWriter log;
    std::vector<int64_t> cycle_ns, plant_ns;
    dp_sim_sample_t *samples = nullptr;
    int64_t samples_cap = 0;
    dp_sim_stats_t st{};
    double tau[DP_NARMS][DP_MAX_DOF] = {};
    dp_sim_opts_t watch{};   // the range watch's arrays (opts), when watch.watch_min is set
    std::vector<double> watch_prev;   // region 0's watched scalars of the cycle before (watch_dhist)
};

namespace {
// the range watch: every watched scalar of the three regions into the caller's extremes
int magnitude_bin(double v) {
    return v == 0.0 ? 0 : std::clamp(std::ilogb(v) + 64, 1, DP_SIM_WATCH_BINS - 1);
}

void watch_ranges(dp_sim_opts_t &w, std::vector<double> &prev, const vdc_ctrl_t &c, const vdc_output_t &out,
                  const vdc_diag_t &dg) {
    const vdc_real *region[3] = {reinterpret_cast<const vdc_real *>(&c), reinterpret_cast<const vdc_real *>(&out),
                                 reinterpret_cast<const vdc_real *>(&dg)};
    int64_t j = 0;
    for (int r = 0; r < 3; ++r)
        for (int32_t i = 0; i < w.watch_n[r]; ++i, ++j) {
            const double v = static_cast<double>(region[r][w.watch_idx[r][i]]);
            if (!std::isfinite(v)) {
                ++*w.watch_nonfinite;
                continue;
            }
            if (v < w.watch_min[j]) w.watch_min[j] = v;
            if (v > w.watch_max[j]) w.watch_max[j] = v;
            ++w.watch_hist[j * DP_SIM_WATCH_BINS + magnitude_bin(v)];
            if (r == 0 && w.watch_dhist && !prev.empty())   // the change from the cycle before (region 0: j == i)
                ++w.watch_dhist[j * DP_SIM_WATCH_BINS + magnitude_bin(v - prev[size_t(i)])];
        }
    if (w.watch_dhist) {   // this cycle's region 0, for the next one's changes
        prev.resize(size_t(w.watch_n[0]));
        for (int32_t i = 0; i < w.watch_n[0]; ++i) prev[size_t(i)] = static_cast<double>(region[0][w.watch_idx[0][i]]);
    }
}
}  // namespace

extern "C" {

uint32_t dp_sim_ctrl_params_size(void) { return sizeof(vdc_ctrl_params_t); }
uint32_t dp_sim_real_size(void) { return sizeof(vdc_real); }

int32_t dp_sim_create(const dp_plant_params_t *plant, const void *ctrl_params, uint32_t ctrl_params_size,
                      const dp_sim_opts_t *opts, dp_sim_t **out) {
    if (!plant || !ctrl_params || !opts || !out) return DP_ERR_NULL;
    *out = nullptr;
    if (ctrl_params_size != sizeof(vdc_ctrl_params_t)) return DP_ERR_NULL;
    if (!(opts->dt > 0.0 && opts->dt <= 0.01)) return DP_ERR_DT;
    auto *s = new (std::nothrow) dp_sim;
    if (!s) return DP_ERR_NULL;
    std::memcpy(&s->p, ctrl_params, sizeof s->p);
    s->dt = opts->dt;
    if (opts->channel_prefix) s->prefix = opts->channel_prefix;
    s->samples = opts->samples;
    s->samples_cap = opts->samples ? opts->samples_cap : 0;
    if (opts->watch_min) {   // every index inside its region, every array given: else refused
        const size_t size[3] = {sizeof(vdc_ctrl_t), sizeof(vdc_output_t), sizeof(vdc_diag_t)};
        bool ok = opts->watch_max && opts->watch_hist && opts->watch_nonfinite;
        for (int r = 0; ok && r < 3; ++r) {
            ok = opts->watch_n[r] >= 0 && (opts->watch_n[r] == 0 || opts->watch_idx[r]);
            for (int32_t i = 0; ok && i < opts->watch_n[r]; ++i)
                ok = opts->watch_idx[r][i] >= 0 && size_t(opts->watch_idx[r][i]) < size[r] / sizeof(vdc_real);
        }
        if (!ok) {
            delete s;
            return DP_ERR_NULL;
        }
        s->watch = *opts;
    }
    int32_t st = dp_plant_create(plant, &s->plant);
    if (st != DP_OK) {
        delete s;
        return st;
    }
    std::memset(&s->c, 0, sizeof s->c);   // no field the init leaves alone holds what the heap held
    const vdc_status_t cs = vdc_ctrl_init(&s->p, &s->c, nullptr);
    if (cs != VDC_OK) {
        dp_plant_destroy(s->plant);
        delete s;
        return -1000 + static_cast<int32_t>(cs);
    }
    if (opts->log_path && !s->log.open(opts->log_path)) {
        dp_plant_destroy(s->plant);
        delete s;
        return DP_ERR_NULL;
    }
    if (s->log.is_open()) {  // the log's first event: who wrote it, in which version
        dualarm::run_info_t info;
        info.utime = 0;
        info.version = vdc_version();
        info.writer = "dp_sim";
        s->log.write(s->prefix + "RUN", 0, info);
    }
    *out = s;
    return DP_OK;
}

int64_t dp_sim_run(dp_sim_t *s, int64_t n) {
    if (!s) return 0;
    const int nd[2] = {s->p.arm[0].n_dof, s->p.arm[1].n_dof};
    int64_t done = 0;
    for (; done < n; ++done) {
        const int64_t k = s->k;
        const int64_t utime = std::llround(static_cast<double>(k) * s->dt * 1e6);
        dp_meas_t pm;
        dp_plant_measure(s->plant, &pm);
        dp_truth_t gt;
        dp_plant_truth(s->plant, &gt);
        vdc_meas_t m;
        std::memset(&m, 0, sizeof m);
        for (int a = 0; a < 2; ++a) {
            copy_meas(m.q[a], pm.q[a], nd[a]);
            copy_meas(m.qd[a], pm.qd[a], nd[a]);
            copy_meas(m.wrench[a], pm.wrench[a], 6);
        }
        m.f_contact = meas_value(pm.f_contact);
        vdc_output_t out;
        vdc_diag_t dg;
        std::memset(&dg, 0, sizeof dg);
        const int64_t t0 = now_ns();
        const vdc_status_t cst = vdc_ctrl_step(&s->p, &s->c, &m, nullptr, static_cast<vdc_real>(s->dt), &out, &dg);
        const int64_t t1 = now_ns();
        if (s->watch.watch_min) watch_ranges(s->watch, s->watch_prev, s->c, out, dg);
        s->cycle_ns.push_back(t1 - t0);
        if (cst != VDC_OK) ++s->st.faults;
        s->st.last_status = cst;
        double tau_applied[2][DP_MAX_DOF];   // what the plant applied over the last period (the state's readback)
        copy_n(&tau_applied[0][0], &s->tau[0][0], 2 * DP_MAX_DOF);
        for (int a = 0; a < 2; ++a)
            for (int i = 0; i < DP_MAX_DOF; ++i) {
                s->tau[a][i] = i < nd[a] ? command_value(out.tau[a][i]) : 0.0;
                s->st.max_abs_tau = std::max(s->st.max_abs_tau, std::fabs(s->tau[a][i]));
            }
        s->st.max_violation_pos = std::max(s->st.max_violation_pos, gt.violation_pos);

        const bool sample = k < s->samples_cap;
        vdc_setpoint_t sp;   // the internal reference of this cycle, for the records and the log
        if (sample || s->log.is_open()) vdc_ctrl_internal_setpoint(&s->p, dg.t, &sp);
        if (sample) {   // the metrics' values, as the messages below carry them (the same casts)
            dp_sim_sample_t &r = s->samples[k];
            r.cycle = k;
            r.t = gt.t;
            r.f_contact = gt.f_contact;
            copy_n(r.obj_p, gt.obj_p, 2);
            for (int a = 0; a < 2; ++a) {
                copy_n(r.tau_dis[a], gt.tau_disturbance[a], 3);
                copy_n(r.f_int[a], dg.f_int[a], NT);
                copy_n(r.f_int_d[a], dg.f_int_d[a], NT);
                copy_n(r.tau[a], out.tau[a], 3);
            }
            r.violation = gt.violation_pos;
            r.f_env_d = static_cast<float>(sp.f_env_d);
            copy_n(r.p_d, sp.p, 2);
            r.psi = static_cast<float>(dg.psi);
            r.d = static_cast<float>(dg.d);
            r.cycle_ns = t1 - t0;
            r.status = out.status;
            r.q_sat = dg.q_sat;
        }

        if (s->log.is_open()) {
            dualarm::plant_state_t ps{};
            ps.utime = utime;
            ps.cycle = k;
            ps.n_dof = static_cast<int8_t>(nd[0]);
            for (int a = 0; a < 2; ++a) {
                copy_n(ps.q[a], pm.q[a], DP_MAX_DOF);
                copy_n(ps.qd[a], pm.qd[a], DP_MAX_DOF);
                copy_n(ps.wrench[a], pm.wrench[a], 6);
            }
            ps.f_contact = static_cast<float>(pm.f_contact);
            ps.applied_cycle = k - 1;   // in process: every command is applied in its own period
            for (int a = 0; a < 2; ++a)
                for (int i = 0; i < DP_MAX_DOF; ++i) ps.tau_applied[a][i] = static_cast<float>(tau_applied[a][i]);
            dualarm::command_t cm{};
            cm.utime = utime;
            cm.cycle = k;
            for (int a = 0; a < 2; ++a) copy_n(cm.tau[a], out.tau[a], ND);
            cm.status = out.status;
            cm.flags = static_cast<int32_t>(out.flags);
            cm.bad_index = out.bad_index;
            const dualarm::setpoint_t sm = dp::setpoint_msg(k, utime, sp);
            dualarm::diagnostics_t d{};
            d.utime = utime;
            d.cycle = k;
            d.t = static_cast<float>(dg.t);
            copy_n(d.x_obj, dg.x_obj, 3);
            copy_n(d.x_obj_d, dg.x_obj_d, 3);
            copy_n(d.x_obj_r, dg.x_obj_r, 3);
            for (int a = 0; a < 2; ++a) {
                copy_n(d.f_int[a], dg.f_int[a], NT);
                copy_n(d.f_ext[a], dg.f_ext[a], NT);
                copy_n(d.f_int_d[a], dg.f_int_d[a], NT);
                copy_n(d.inner_e[a], dg.inner_e[a], NT);
                copy_n(d.x_err[a], dg.x_err[a], NT);
                copy_n(d.qd_r[a], dg.qd_r[a], ND);
                copy_n(d.qdd_r[a], dg.qdd_r[a], ND);
                copy_n(d.tau_link[a], dg.tau_link[a], ND);
                copy_n(d.tau_joint[a], dg.tau_joint[a], ND);
                copy_n(d.tau_f[a], dg.tau_f[a], ND);
                for (int i = 0; i < ND; ++i) {
                    copy_n(d.theta_link[a][i], dg.theta_link[a][i], NP);
                    copy_n(d.theta_joint[a][i], dg.theta_joint[a][i], 4);
                }
                d.manipulability[a] = static_cast<float>(dg.manipulability[a]);
            }
            d.f_env = static_cast<float>(dg.f_env);
            d.f_env_d = static_cast<float>(dg.f_env_d);
            d.psi = static_cast<float>(dg.psi);
            d.d = static_cast<float>(dg.d);
            d.D_o = static_cast<float>(dg.D_o);
            d.dx_o = static_cast<float>(dg.dx_o);
            d.cycle_ns = t1 - t0;
            d.fresh = static_cast<int8_t>(dg.fresh);
            d.q_sat = static_cast<int32_t>(dg.q_sat);
            const dualarm::ground_truth_t g = dp::truth_msg(k, utime, gt, s->tau, DP_MAX_DOF);
            s->log.write(s->prefix + "STATE", utime, ps);
            s->log.write(s->prefix + "COMMAND", utime, cm);
            s->log.write(s->prefix + "SETPOINT", utime, sm);
            s->log.write(s->prefix + "DIAG", utime, d);
            s->log.write(s->prefix + "TRUTH", utime, g);
        }
        const int64_t t2 = now_ns();
        const int32_t ps = dp_plant_step(s->plant, s->tau, s->dt);
        s->plant_ns.push_back(now_ns() - t2);
        s->st.plant_status = ps;
        ++s->k;
        if (ps != DP_OK) {
            ++done;
            break;
        }
    }
    s->st.cycles = s->k;
    return done;
}

void dp_sim_stats(const dp_sim_t *s, dp_sim_stats_t *st) {
    if (!s || !st) return;
    *st = s->st;
    st->cycle_ns_median = median(s->cycle_ns);
    st->cycle_ns_max = s->cycle_ns.empty() ? 0 : *std::max_element(s->cycle_ns.begin(), s->cycle_ns.end());
    st->plant_ns_median = median(s->plant_ns);
    st->plant_ns_max = s->plant_ns.empty() ? 0 : *std::max_element(s->plant_ns.begin(), s->plant_ns.end());
    st->log_events = s->log.events();
    st->log_bytes = s->log.bytes();
    st->log_errors = s->log.errors();
}

void dp_sim_destroy(dp_sim_t *s) {
    if (!s) return;
    s->log.close();
    dp_plant_destroy(s->plant);
    delete s;
}

}  // extern "C"
