// make bench: timings on this machine, in one process, printed as JSON.
//
//   bench PLANT_PARAMS.bin CTRL_PARAMS.bin MODEL.xml [cycles]
//
// The parameter blobs are the raw dp_plant_params_t and vdc_ctrl_params_t
// (float build) that host/dualarm_vdc/bench.py builds from the scenario; the
// MJCF is the MuJoCo twin of the same closed chain (mujoco_model.py).
// Timed (clock_gettime, median over repetitions, each repetition a batch so
// that the clock's own cost is negligible):
//   - one controller cycle, both arms (vdc_ctrl_step) on the inputs of a closed-loop run
//   - Pinocchio RNEA for both arms (pinocchio::rnea, C++ templates, same arms)
//   - one plant step (one 1 ms control period)
//   - one MuJoCo mj_step of the MJCF with timestep = 1 ms, and 4 steps of 0.25 ms
//   - the closed loop's real-time factor (simulated time / wall time, no logging)
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iterator>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <vector>

#include "dp_plant.h"
extern "C" {
#include "vdc/vdc.h"
}

namespace {
int64_t now_ns() {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
double median(std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
}
bool read_blob(const char *path, void *dst, size_t n) {
    std::ifstream f(path, std::ios::binary);
    std::vector<char> b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (b.size() != n) {
        std::fprintf(stderr, "bench: %s holds %zu bytes, expected %zu\n", path, b.size(), n);
        return false;
    }
    std::memcpy(dst, b.data(), n);
    return true;
}
pinocchio::Model pin_model(const dp_arm_t &a, const double g[3]) {
    using namespace pinocchio;
    Model m;
    m.gravity.linear() << g[0], g[1], g[2];
    JointIndex parent = 0;
    for (int i = 0; i < a.n_dof; ++i) {
        Eigen::Matrix3d R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(a.joint_R[i]);
        Eigen::Vector3d p(a.joint_p[i][0], a.joint_p[i][1], a.joint_p[i][2]);
        SE3 M(R, p);
        if (i == 0) {
            Eigen::Matrix3d Rb = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(a.base_R);
            M = SE3(Rb, Eigen::Vector3d(a.base_p[0], a.base_p[1], a.base_p[2])) * M;
        }
        parent = m.addJoint(parent, JointModelRZ(), M, "j" + std::to_string(i + 1));
        Eigen::Matrix3d I = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(a.inertia_c[i]);
        m.appendBodyToJoint(parent, Inertia(a.mass[i], Eigen::Vector3d(a.com[i][0], a.com[i][1], a.com[i][2]), I),
                            SE3::Identity());
    }
    return m;
}
}  // namespace

int main(int argc, char **argv) {
    if (argc < 4) {
        std::fprintf(stderr, "usage: bench PLANT_PARAMS.bin CTRL_PARAMS.bin MODEL.xml [cycles]\n");
        return 2;
    }
    const int cycles = argc > 4 ? std::atoi(argv[4]) : 10000;
    const double dt = 1e-3;
    static dp_plant_params_t pp;
    static vdc_ctrl_params_t cp;
    if (!read_blob(argv[1], &pp, sizeof pp) || !read_blob(argv[2], &cp, sizeof cp)) return 1;

    // ---- closed loop, recording the controller's inputs and the states
    dp_plant_t *pl = nullptr;
    if (dp_plant_create(&pp, &pl) != DP_OK) return 1;
    static vdc_ctrl_t c;
    if (vdc_ctrl_init(&cp, &c, nullptr) != VDC_OK) return 1;
    std::vector<vdc_meas_t> inputs(static_cast<size_t>(cycles));
    std::vector<dp_truth_t> states(static_cast<size_t>(cycles));
    std::vector<double> plant_ns, loop_ns;
    double tau[DP_NARMS][DP_MAX_DOF] = {};
    const int n = pp.arm[0].n_dof;
    int64_t t_loop0 = now_ns();
    for (int k = 0; k < cycles; ++k) {
        dp_meas_t pm;
        dp_plant_measure(pl, &pm);
        dp_plant_truth(pl, &states[static_cast<size_t>(k)]);
        vdc_meas_t &m = inputs[static_cast<size_t>(k)];
        std::memset(&m, 0, sizeof m);
        for (int a = 0; a < 2; ++a) {
            for (int i = 0; i < n; ++i) {
                m.q[a][i] = static_cast<vdc_real>(pm.q[a][i]);
                m.qd[a][i] = static_cast<vdc_real>(pm.qd[a][i]);
            }
            for (int r = 0; r < 6; ++r) m.wrench[a][r] = static_cast<vdc_real>(pm.wrench[a][r]);
        }
        m.f_contact = static_cast<vdc_real>(pm.f_contact);
        vdc_output_t out;
        vdc_ctrl_step(&cp, &c, &m, nullptr, static_cast<vdc_real>(dt), &out, nullptr);
        for (int a = 0; a < 2; ++a)
            for (int i = 0; i < n; ++i) tau[a][i] = static_cast<double>(out.tau[a][i]);
        const int64_t t0 = now_ns();
        if (dp_plant_step(pl, tau, dt) != DP_OK) return 1;
        plant_ns.push_back(static_cast<double>(now_ns() - t0));
    }
    const double loop_wall = static_cast<double>(now_ns() - t_loop0) * 1e-9;
    dp_plant_destroy(pl);

    // ---- controller cycle, replaying the recorded inputs (batches of 100 cycles)
    std::vector<double> ctrl_ns;
    for (int rep = 0; rep < 5; ++rep) {
        vdc_ctrl_init(&cp, &c, nullptr);
        for (int k0 = 0; k0 + 100 <= cycles; k0 += 100) {
            vdc_output_t out;
            const int64_t t0 = now_ns();
            for (int k = k0; k < k0 + 100; ++k)
                vdc_ctrl_step(&cp, &c, &inputs[static_cast<size_t>(k)], nullptr, static_cast<vdc_real>(dt), &out, nullptr);
            ctrl_ns.push_back(static_cast<double>(now_ns() - t0) / 100.0);
        }
    }

    // ---- Pinocchio RNEA, both arms, on the recorded states (batches of 100)
    pinocchio::Model ma = pin_model(pp.arm[0], pp.gravity), mb = pin_model(pp.arm[1], pp.gravity);
    pinocchio::Data da(ma), db(mb);
    std::vector<double> rnea_ns;
    double sink = 0.0;
    for (int rep = 0; rep < 5; ++rep) {
        for (int k0 = 0; k0 + 100 <= cycles; k0 += 100) {
            const int64_t t0 = now_ns();
            for (int k = k0; k < k0 + 100; ++k) {
                const dp_truth_t &s = states[static_cast<size_t>(k)];
                Eigen::Map<const Eigen::VectorXd> qa(s.q[0], n), qda(s.qd[0], n), qdda(s.qdd[0], n);
                Eigen::Map<const Eigen::VectorXd> qb(s.q[1], n), qdb(s.qd[1], n), qddb(s.qdd[1], n);
                sink += pinocchio::rnea(ma, da, qa, qda, qdda)(0);
                sink += pinocchio::rnea(mb, db, qb, qdb, qddb)(0);
            }
            rnea_ns.push_back(static_cast<double>(now_ns() - t0) / 100.0);
        }
    }

    // ---- MuJoCo: mj_step at 1 ms (one call per control period) and 4 x 0.25 ms
    char err[1000] = "";
    mjModel *mm = mj_loadXML(argv[3], nullptr, err, sizeof err);
    if (!mm) {
        std::fprintf(stderr, "bench: MuJoCo: %s\n", err);
        return 1;
    }
    std::vector<double> mj_ns, mj4_ns;
    for (int variant = 0; variant < 2; ++variant) {
        mm->opt.timestep = variant == 0 ? 1e-3 : 2.5e-4;
        const int sub = variant == 0 ? 1 : 4;
        mjData *md = mj_makeData(mm);
        for (int i = 0; i < n; ++i) {
            md->qpos[i] = pp.q0[0][i];
            md->qpos[n + i] = pp.q0[1][i];
        }
        mj_forward(mm, md);
        for (int rep = 0; rep < 200; ++rep) {
            const int64_t t0 = now_ns();
            for (int k = 0; k < 10; ++k) {
                for (int i = 0; i < n; ++i) {
                    md->qfrc_applied[i] = states[static_cast<size_t>(rep * 10 + k) % states.size()].tau_applied[0][i];
                    md->qfrc_applied[n + i] = states[static_cast<size_t>(rep * 10 + k) % states.size()].tau_applied[1][i];
                }
                for (int s = 0; s < sub; ++s) mj_step(mm, md);
            }
            (variant == 0 ? mj_ns : mj4_ns).push_back(static_cast<double>(now_ns() - t0) / 10.0);
        }
        mj_deleteData(md);
    }
    mj_deleteModel(mm);

    std::printf("{\n");
    std::printf("  \"controller_cycle_ns_median\": %.0f,\n", median(ctrl_ns));
    std::printf("  \"pinocchio_rnea_both_arms_ns_median\": %.0f,\n", median(rnea_ns));
    std::printf("  \"plant_step_ns_median\": %.0f,\n", median(plant_ns));
    std::printf("  \"mujoco_step_ns_median\": %.0f,\n", median(mj_ns));
    std::printf("  \"mujoco_1ms_in_4_steps_ns_median\": %.0f,\n", median(mj4_ns));
    std::printf("  \"closed_loop_realtime_factor\": %.1f,\n", cycles * dt / loop_wall);
    std::printf("  \"plant_substeps\": %d,\n", pp.substeps);
    std::printf("  \"cycles\": %d,\n", cycles);
    std::printf("  \"controller_scalar_bytes\": %d,\n", static_cast<int>(sizeof(vdc_real)));
    std::printf("  \"_sink\": %g\n}\n", sink == 12345.678 ? 1.0 : 0.0);
    return 0;
}
