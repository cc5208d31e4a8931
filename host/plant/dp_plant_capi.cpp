// C API of the plant (dp_plant.h): thin wrappers around dp::Plant.
#include <new>

#include "dp_plant.h"
#include "plant.hpp"

struct dp_plant {
    dp::Plant plant;
    explicit dp_plant(const dp_plant_params_t &p) : plant(p) {}
};

extern "C" {

int32_t dp_plant_create(const dp_plant_params_t *p, dp_plant_t **out) {
    if (!p || !out) return DP_ERR_NULL;
    *out = nullptr;
    auto *pl = new (std::nothrow) dp_plant(*p);
    if (!pl) return DP_ERR_NULL;
    const int32_t st = pl->plant.status();
    if (st != DP_OK) {
        delete pl;
        return st;
    }
    *out = pl;
    return DP_OK;
}

void dp_plant_destroy(dp_plant_t *pl) { delete pl; }
void dp_plant_reset(dp_plant_t *pl) {
    if (pl) pl->plant.reset();
}
int32_t dp_plant_step(dp_plant_t *pl, const double tau[DP_NARMS][DP_MAX_DOF], double dt) {
    if (!pl || !tau) return DP_ERR_NULL;
    return pl->plant.step(tau, dt);
}
void dp_plant_measure(dp_plant_t *pl, dp_meas_t *m) {
    if (pl && m) pl->plant.measure(*m);
}
void dp_plant_truth(const dp_plant_t *pl, dp_truth_t *gt) {
    if (pl && gt) pl->plant.truth(*gt);
}

int32_t dp_plant_evaluate(const dp_plant_t *pl, int32_t generic, double t, const double *z, const double *zd,
                          const double tau[DP_NARMS][DP_MAX_DOF], double *zdd, double lambda[6]) {
    if (!pl || !z || !zd || !tau || !zdd || !lambda) return DP_ERR_NULL;
    const dp::Plant &p = pl->plant;
    const int nz = p.nz();
    const dp::VecZ vz = Eigen::Map<const dp::VecZ>(z, nz), vzd = Eigen::Map<const dp::VecZ>(zd, nz);
    dp::Eval e;
    const bool ok = generic == 1 ? p.evaluate_generic(t, vz, vzd, tau, e) : p.evaluate_planar(t, vz, vzd, tau, e, generic == 2);
    if (!ok) return DP_ERR_SINGULAR;
    for (int i = 0; i < nz; ++i) zdd[i] = e.zdd(i);
    for (int i = 0; i < 6; ++i) lambda[i] = e.lambda(i);
    return DP_OK;
}

const char *dp_status_str(int32_t s) {
    switch (s) {
        case DP_OK: return "DP_OK";
        case DP_ERR_NULL: return "DP_ERR_NULL: a null pointer (or out of memory)";
        case DP_ERR_DOF: return "DP_ERR_DOF: n_dof outside 1..7";
        case DP_ERR_MASS: return "DP_ERR_MASS: a mass or inertia is not positive";
        case DP_ERR_NOT_PLANAR: return "DP_ERR_NOT_PLANAR: the closed chain needs joint axes along world z";
        case DP_ERR_GRASP: return "DP_ERR_GRASP: q0 of arm b does not meet its grasp point given arm a's";
        case DP_ERR_ENV: return "DP_ERR_ENV: bad environment (normal not a unit vector in the plane, negative stiffness or damping, x_min > x_max)";
        case DP_ERR_INTEGRATOR: return "DP_ERR_INTEGRATOR: substeps outside 1..1000 or negative baumgarte_omega";
        case DP_ERR_NONFINITE: return "DP_ERR_NONFINITE: a parameter or torque is NaN/Inf (or fric_eps <= 0)";
        case DP_ERR_DT: return "DP_ERR_DT: dt outside (0, 1] s";
        case DP_ERR_SINGULAR: return "DP_ERR_SINGULAR: the constraint system is singular";
        case DP_ERR_NOISE: return "DP_ERR_NOISE: negative noise level or encoder resolution";
        default: return "unknown dp_status";
    }
}

static bool arm_ok(const dp_arm_t *a) { return a && a->n_dof >= 1 && a->n_dof <= DP_MAX_DOF; }

int32_t dp_arm_mass_matrix(const dp_arm_t *arm, const double *q, double *M) {
    if (!arm_ok(arm) || !q || !M) return DP_ERR_NULL;
    dp::ArmDynamics d(*arm);
    dp::ArmKin k;
    d.kinematics(q, k);
    dp::MatN m;
    d.mass_matrix(k, m);
    for (int r = 0; r < d.n(); ++r)
        for (int c = 0; c < d.n(); ++c) M[r * d.n() + c] = m(r, c);
    return DP_OK;
}

int32_t dp_arm_inverse_dynamics(const dp_arm_t *arm, const double gravity[3], const double *q, const double *qd,
                                const double *qdd, double *tau) {
    if (!arm_ok(arm) || !gravity || !q || !qd || !qdd || !tau) return DP_ERR_NULL;
    dp::ArmDynamics d(*arm);
    dp::ArmKin k;
    d.kinematics(q, k);
    d.rnea(k, qd, qdd, dp::vec3(gravity), tau, nullptr);
    return DP_OK;
}

int32_t dp_arm_forward_dynamics(const dp_arm_t *arm, const double gravity[3], const double *q, const double *qd,
                                const double *tau, double *qdd) {
    if (!arm_ok(arm) || !gravity || !q || !qd || !tau || !qdd) return DP_ERR_NULL;
    dp::ArmDynamics d(*arm);
    dp::ArmKin k;
    d.kinematics(q, k);
    double h[DP_MAX_DOF];
    d.rnea(k, qd, nullptr, dp::vec3(gravity), h, nullptr);
    dp::MatN M;
    d.mass_matrix(k, M);
    dp::VecN rhs(d.n());
    for (int i = 0; i < d.n(); ++i) rhs(i) = tau[i] - h[i];
    Eigen::LLT<dp::MatN> llt(M);
    if (llt.info() != Eigen::Success) return DP_ERR_SINGULAR;
    const dp::VecN a = llt.solve(rhs);
    for (int i = 0; i < d.n(); ++i) qdd[i] = a(i);
    return DP_OK;
}

}  // extern "C"
