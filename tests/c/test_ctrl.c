/* The control cycle: init with the paper's defaults, nominal cycles,
 * NaN / range / dt faults with a safe ramp, recovery, saturation. */
#include "tu.h"
#include <string.h>

static vdc_ctrl_params_t P;
static vdc_ctrl_t C;

static int setup(void **st)
{
    (void)st;
    memset(&P, 0, sizeof(P));
    vdc_paper_defaults(&P);
    return vdc_ctrl_init(&P, &C, NULL) == VDC_OK ? 0 : -1;
}

static void assert_finite_bounded(const vdc_output_t *o)
{
    int k, i;
    for (k = 0; k < 2; ++k) {
        for (i = 0; i < 3; ++i) {
            assert_true(isfinite((double)o->tau[k][i]));
            assert_true(fabs((double)o->tau[k][i]) <= (double)P.tau_max[k][i]);
        }
    }
}

static void test_nominal_cycles(void **st)
{
    vdc_meas_t m;
    vdc_output_t o;
    vdc_diag_t d;
    int k;
    (void)st;
    tu_rest_meas(&m);
    for (k = 0; k < 100; ++k) {
        assert_int_equal(vdc_ctrl_step(&P, &C, &m, NULL, VDC_R(0.001), &o, &d), VDC_OK);
        assert_int_equal(o.bad_index, -1);
        assert_finite_bounded(&o);
    }
    assert_near(d.t, 0.099, 1e-6);
    /* the object estimate sits at (0.5, 1) between the grasp points */
    assert_near(d.x_obj[0], 0.5, 1e-4);
    assert_near(d.x_obj[1], 1.0, 1e-4);
    /* the squeeze of (75) is all internal */
    assert_near(d.f_int[0][0], 25.0, 1e-2);
    assert_near(d.f_int[1][0], -25.0, 1e-2);
    assert_int_equal(C.cycles, 100u);
    assert_int_equal(C.faults, 0u);
}

static void run_fault(vdc_meas_t *bad, vdc_status_t want, int32_t want_idx)
{
    vdc_meas_t m;
    vdc_output_t o;
    vdc_real prev[2][7];
    int k, j, i;
    tu_rest_meas(&m);
    for (k = 0; k < 20; ++k) {
        assert_int_equal(vdc_ctrl_step(&P, &C, &m, NULL, VDC_R(0.001), &o, NULL), VDC_OK);
    }
    memcpy(prev, o.tau, sizeof(prev));
    for (k = 0; k < 10; ++k) {
        assert_int_equal(vdc_ctrl_step(&P, &C, bad, NULL, VDC_R(0.001), &o, NULL), want);
        assert_int_equal(o.status, want);
        assert_int_equal(o.bad_index, want_idx);
        assert_true(o.flags & VDC_FLAG_SAFE_STATE);
        for (j = 0; j < 2; ++j) {
            for (i = 0; i < 7; ++i) {
                const double step = fabs((double)o.tau[j][i] - (double)prev[j][i]);
                assert_true(isfinite((double)o.tau[j][i]));
                assert_true(step <= 200.0 * 0.001 + 1e-4);             /* ramps, no jump */
                assert_true(fabs((double)o.tau[j][i]) <= fabs((double)prev[j][i]) + 1e-6); /* toward zero */
            }
        }
        memcpy(prev, o.tau, sizeof(prev));
    }
    assert_int_equal(vdc_ctrl_step(&P, &C, &m, NULL, VDC_R(0.001), &o, NULL), VDC_OK); /* recovers */
    assert_false(o.flags & VDC_FLAG_SAFE_STATE);
}

/* a defect once: a failed cycle left diag as the previous cycle had it, so DIAG went out under the new
 * cycle number with the old cycle's time and values; now it says which cycle it is and that it is not fresh */
static void test_failed_cycle_diagnostics(void **st)
{
    vdc_meas_t m, bad;
    vdc_output_t o;
    vdc_diag_t d;
    int k;
    (void)st;
    tu_rest_meas(&m);
    bad = m;
    bad.wrench[0][0] = (vdc_real)NAN;
    for (k = 0; k < 5; ++k) {
        assert_int_equal(vdc_ctrl_step(&P, &C, &m, NULL, VDC_R(0.001), &o, &d), VDC_OK);
        assert_int_equal(d.fresh, 1);
    }
    assert_near(d.t, 0.004, 1e-6);
    assert_int_equal(vdc_ctrl_step(&P, &C, &bad, NULL, VDC_R(0.001), &o, &d), VDC_ERR_INPUT_NONFINITE);
    assert_near(d.t, 0.005, 1e-6); /* this cycle's time, not the last good one's */
    assert_int_equal(d.fresh, 0);
    assert_near(d.psi, C.outer.psi, 0.0);
    assert_near(d.theta_link[0][0][0], C.link[0].theta[0][0], 0.0);
    assert_int_equal(vdc_ctrl_step(&P, &C, &m, NULL, VDC_R(0.001), &o, &d), VDC_OK);
    assert_near(d.t, 0.006, 1e-6);
    assert_int_equal(d.fresh, 1);
}

static void test_nan_joint_position(void **st)
{
    vdc_meas_t m;
    (void)st;
    tu_rest_meas(&m);
    m.q[1][2] = (vdc_real)NAN;
    run_fault(&m, VDC_ERR_INPUT_NONFINITE, VDC_IDX_Q + 1 * VDC_MAX_DOF + 2);
}

static void test_inf_wrench(void **st)
{
    vdc_meas_t m;
    (void)st;
    tu_rest_meas(&m);
    m.wrench[0][5] = (vdc_real)-INFINITY;
    run_fault(&m, VDC_ERR_INPUT_NONFINITE, VDC_IDX_WRENCH + 5);
}

static void test_velocity_out_of_range(void **st)
{
    vdc_meas_t m;
    (void)st;
    tu_rest_meas(&m);
    m.qd[0][1] = VDC_R(11.0);
    run_fault(&m, VDC_ERR_INPUT_RANGE, VDC_IDX_QD + 1);
}

static void test_contact_force_beyond_range(void **st)
{
    vdc_meas_t m;
    (void)st;
    tu_rest_meas(&m);
    m.f_contact = VDC_R(-600.0);
    run_fault(&m, VDC_ERR_INPUT_RANGE, VDC_IDX_CONTACT);
}

static void test_bad_dt(void **st)
{
    vdc_meas_t m;
    vdc_output_t o;
    (void)st;
    tu_rest_meas(&m);
    assert_int_equal(vdc_ctrl_step(&P, &C, &m, NULL, VDC_R(0.0), &o, NULL), VDC_ERR_DT);
    assert_int_equal(vdc_ctrl_step(&P, &C, &m, NULL, VDC_R(0.5), &o, NULL), VDC_ERR_DT);
    assert_int_equal(o.bad_index, VDC_IDX_DT);
    assert_finite_bounded(&o);
}

static void test_init_errors(void **st)
{
    vdc_ctrl_params_t p;
    vdc_ctrl_t c;
    vdc_real b = 0;
    (void)st;
    vdc_paper_defaults(&p);
    p.outer.alpha = VDC_R(0.03);
    assert_int_equal(vdc_ctrl_init(&p, &c, &b), VDC_ERR_ALPHA_BOUND);
    assert_near(b, 0.0203431, 1e-6);
    vdc_paper_defaults(&p);
    p.algorithm = 0;
    assert_int_equal(vdc_ctrl_init(&p, &c, NULL), VDC_ERR_ALGORITHM);
    vdc_paper_defaults(&p);
    p.contact_n[1] = VDC_R(2.0);
    assert_int_equal(vdc_ctrl_init(&p, &c, NULL), VDC_ERR_BOUNDS);
    vdc_paper_defaults(&p);
    p.tau_max[1][1] = VDC_R(0.0);
    assert_int_equal(vdc_ctrl_init(&p, &c, NULL), VDC_ERR_GAIN_NONPOSITIVE);
    vdc_paper_defaults(&p);
    p.algorithm = 3; /* psi off: any alpha is accepted */
    p.outer.alpha = VDC_R(1.0);
    assert_int_equal(vdc_ctrl_init(&p, &c, NULL), VDC_OK);
    assert_int_equal(c.outer_p.adapt_psi, 0);
    assert_string_equal(vdc_status_str(VDC_ERR_ALPHA_BOUND), "outer-loop alpha outside (0, bound of Eq. (66))");
}

/* A controller that starts on a running plant (vdc_ctrl_takeover): its first output starts from the torque
 * the plant applies and blends to the law's over resync_cycles; a hold over gap_stop_cycles, or one of unknown
 * length, is the LINK fault's stop; the filter starts with no force rate. */
static void takeover_first(vdc_real held_tau, uint32_t held, vdc_output_t *first, vdc_output_t *law)
{
    vdc_meas_t m;
    vdc_real tau[VDC_NARMS][VDC_MAX_DOF];
    static vdc_ctrl_t ref; /* initialised on its own: a copy of C would share C's internal pointers */
    int k, i;
    tu_rest_meas(&m);
    P.safety.tau_rate_max = VDC_R(1e6); /* the blend alone: no rate limit within a cycle's reach */
    assert_int_equal(vdc_ctrl_init(&P, &C, NULL), VDC_OK);
    for (k = 0; k < VDC_NARMS; ++k) {
        for (i = 0; i < VDC_MAX_DOF; ++i) {
            tau[k][i] = (i < 3) ? held_tau : VDC_R(0.0);
        }
    }
    /* the same first cycle without the takeover, at the same time: the law's own torque */
    assert_int_equal(vdc_ctrl_init(&P, &ref, NULL), VDC_OK);
    vdc_ctrl_sync(&P, &ref, 5000000u, VDC_R(0.001));
    assert_int_equal(vdc_ctrl_step(&P, &ref, &m, NULL, VDC_R(0.001), law, NULL), VDC_OK);
    vdc_ctrl_sync(&P, &C, 5000000u, VDC_R(0.001));
    vdc_ctrl_takeover(&P, &C, (const vdc_real(*)[VDC_MAX_DOF])tau, held);
    assert_int_equal(C.kf.warm_start, 1u);
    {
        const vdc_status_t st = vdc_ctrl_step(&P, &C, &m, NULL, VDC_R(0.001), first, NULL);
        assert_int_equal(st, first->status);
    }
}

static void test_takeover_starts_from_the_applied_torque(void **st)
{
    vdc_output_t first, law;
    int k, i;
    (void)st;
    takeover_first(VDC_R(10.0), 3u, &first, &law);
    assert_int_equal(first.status, VDC_OK);
    assert_true((first.flags & VDC_FLAG_RESYNC) != 0u);
    assert_int_equal(C.resync_len, P.safety.resync_cycles);
    for (k = 0; k < 2; ++k) {
        for (i = 0; i < 3; ++i) {
            /* one 20th of the way from the held 10 N m to the law's torque (the rate limit is far) */
            const double want = 10.0 + ((double)law.tau[k][i] - 10.0) / (double)P.safety.resync_cycles;
            assert_near(first.tau[k][i], want, 1e-4);
        }
    }
    /* the filter's rate states start at 0 and stay 0 after the first sample */
    for (k = 0; k < (int)P.kf.n_ch; ++k) {
        assert_true(C.kf.x[k][1] == VDC_R(0.0));
        assert_true(C.kf.P[k][2] == VDC_R(0.0));
    }
    assert_int_equal(C.gaps, 1u);
}

static void test_takeover_after_a_long_hold_stops(void **st)
{
    vdc_output_t first, law;
    (void)st;
    takeover_first(VDC_R(10.0), P.safety.gap_stop_cycles + 1u, &first, &law);
    assert_int_equal(first.status, VDC_ERR_SAFETY_GAP);
    assert_int_equal(first.bad_index, (int32_t)P.safety.gap_stop_cycles + 1);
    assert_true((first.flags & VDC_FLAG_CONTROLLED_STOP) != 0u);
}

static void test_takeover_of_unknown_age_stops(void **st)
{
    vdc_output_t first, law;
    (void)st;
    takeover_first(VDC_R(10.0), VDC_HELD_UNKNOWN, &first, &law);
    assert_int_equal(first.status, VDC_ERR_SAFETY_GAP);
    assert_true((first.flags & VDC_FLAG_CONTROLLED_STOP) != 0u);
}

/* A readback the output could not have had (a link's corrupt or foreign value) is no start: one beyond tau_max
 * starts the blend at tau_max, a non-finite one at the controller's own last output (0 after init); the first
 * output stays within the limits either way. */
static void test_takeover_from_a_readback_outside_the_limits(void **st)
{
    vdc_output_t first, law;
    volatile vdc_real zero = VDC_R(0.0);
    const vdc_real nan = zero / zero;
    int k, i;
    (void)st;
    takeover_first(VDC_R(1.0e9), 3u, &first, &law);
    for (k = 0; k < 2; ++k) {
        for (i = 0; i < 3; ++i) {
            const double lim = (double)P.tau_max[k][i];
            const double want = lim + ((double)law.tau[k][i] - lim) / (double)P.safety.resync_cycles;
            assert_true(first.tau[k][i] <= P.tau_max[k][i] && first.tau[k][i] >= -P.tau_max[k][i]);
            assert_near(first.tau[k][i], want, 1e-3);
        }
    }
    takeover_first(nan, 3u, &first, &law);
    for (k = 0; k < 2; ++k) {
        for (i = 0; i < 3; ++i) {
            const double want = (double)law.tau[k][i] / (double)P.safety.resync_cycles;
            assert_true(first.tau[k][i] == first.tau[k][i]);
            assert_near(first.tau[k][i], want, 1e-4);
        }
    }
}

static void test_takeover_on_a_running_controller_does_nothing(void **st)
{
    vdc_meas_t m;
    vdc_output_t o;
    vdc_real tau[VDC_NARMS][VDC_MAX_DOF];
    vdc_ctrl_t before;
    (void)st;
    memset(tau, 0, sizeof tau);
    tu_rest_meas(&m);
    assert_int_equal(vdc_ctrl_step(&P, &C, &m, NULL, VDC_R(0.001), &o, NULL), VDC_OK);
    before = C;
    vdc_ctrl_takeover(&P, &C, (const vdc_real(*)[VDC_MAX_DOF])tau, VDC_HELD_UNKNOWN);
    assert_memory_equal(&before, &C, sizeof C);
}

static void test_step_before_init(void **st)
{
    vdc_ctrl_t c;
    vdc_meas_t m;
    vdc_output_t o;
    (void)st;
    memset(&c, 0, sizeof(c));
    tu_rest_meas(&m);
    assert_int_equal(vdc_ctrl_step(&P, &c, &m, NULL, VDC_R(0.001), &o, NULL), VDC_ERR_NOT_INITIALISED);
    assert_near(o.tau[0][0], 0.0, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_nominal_cycles, setup),
        cmocka_unit_test_setup(test_failed_cycle_diagnostics, setup),
        cmocka_unit_test_setup(test_nan_joint_position, setup),
        cmocka_unit_test_setup(test_inf_wrench, setup),
        cmocka_unit_test_setup(test_velocity_out_of_range, setup),
        cmocka_unit_test_setup(test_contact_force_beyond_range, setup),
        cmocka_unit_test_setup(test_bad_dt, setup),
        cmocka_unit_test(test_init_errors),
        cmocka_unit_test_setup(test_step_before_init, setup),
        cmocka_unit_test_setup(test_takeover_starts_from_the_applied_torque, setup),
        cmocka_unit_test_setup(test_takeover_after_a_long_hold_stops, setup),
        cmocka_unit_test_setup(test_takeover_of_unknown_age_stops, setup),
        cmocka_unit_test_setup(test_takeover_from_a_readback_outside_the_limits, setup),
        cmocka_unit_test_setup(test_takeover_on_a_running_controller_does_nothing, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
