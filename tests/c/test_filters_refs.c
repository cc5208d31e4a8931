/* Kalman filter of the wrench channels; reference generators (76)-(77). */
#include "tu.h"
#include <string.h>

static double gauss(unsigned *s)
{
    /* sum of 12 uniforms - 6: unit variance */
    double a = 0.0;
    int i;
    for (i = 0; i < 12; ++i) {
        a += tu_rand(s, 0.0, 1.0);
    }
    return a - 6.0;
}

static void kf_params(vdc_kf_params_t *p)
{
    int i;
    memset(p, 0, sizeof(*p));
    p->n_ch = 2;
    for (i = 0; i < VDC_KF_MAX_CH; ++i) {
        p->q[i] = VDC_R(1.0e3);
        p->r[i] = VDC_R(0.25);
    }
    p->p0_rate = VDC_R(100.0);
    p->dt_steady = VDC_R(0.0);
}

static void test_kf_reduces_noise_within_half_newton(void **st)
{
    /* 25 N constant + white sensor noise of 0.5 N std (the scenario's assumption):
     * after the transient |error| < 0.5 N (the paper's figure) and std < 0.15 N */
    vdc_kf_params_t p;
    vdc_kf_state_t s;
    unsigned seed = 3u;
    double maxerr = 0.0, sq = 0.0;
    int k;
    (void)st;
    kf_params(&p);
    assert_int_equal(vdc_kf_init(&p, &s), VDC_OK);
    for (k = 0; k < 5000; ++k) {
        vdc_real z[2], out[2];
        z[0] = (vdc_real)(25.0 + 0.5 * gauss(&seed));
        z[1] = (vdc_real)(0.01 * k * 0.001 * 1000.0); /* a 10 N/s ramp, noiseless */
        assert_int_equal(vdc_kf_step(&p, &s, z, VDC_R(0.001), out), VDC_OK);
        if (k > 500) {
            maxerr = fmax(maxerr, fabs((double)out[0] - 25.0));
            sq += ((double)out[0] - 25.0) * ((double)out[0] - 25.0);
            assert_near(out[1], z[1], 0.05); /* the rate state follows a ramp without lag */
        }
    }
    assert_true(maxerr < 0.5);
    assert_true(sqrt(sq / 4499.0) < 0.15);
}

#if VDC_SHAPING
/* one channel at 25 N with 0.5 N of noise for n samples; spike_at gets +400 N once, step_at on +100 N for good */
static int kf_gate_run(vdc_real gate, int n, int spike_at, int step_at, double *out_spike, double *out_end, uint32_t *gated)
{
    vdc_kf_params_t p;
    vdc_kf_state_t s;
    unsigned seed = 11u;
    int k;
    kf_params(&p);
    p.n_ch = 1;
    p.gate = gate;
    if (vdc_kf_init(&p, &s) != VDC_OK) return -1;
    for (k = 0; k < n; ++k) {
        vdc_real z[1], out[1];
        z[0] = (vdc_real)(25.0 + 0.5 * gauss(&seed) + (k == spike_at ? 400.0 : 0.0) + (k >= step_at ? 100.0 : 0.0));
        if (vdc_kf_step(&p, &s, z, VDC_R(0.001), out) != VDC_OK) return -1;
        if (k == spike_at) *out_spike = (double)out[0];
        *out_end = (double)out[0];
    }
    *gated = s.gated;
    return 0;
}

static void test_kf_gate_rejects_a_spike_and_takes_a_step(void **st)
{
    double at_spike = 0.0, end = 0.0;
    uint32_t gated = 0u;
    (void)st;
    /* without the gate the 400 N sample moves the estimate by tens of newtons */
    assert_int_equal(kf_gate_run(VDC_R(0.0), 1100, 1000, 1 << 30, &at_spike, &end, &gated), 0);
    assert_true(at_spike - 25.0 > 10.0);
    assert_int_equal(gated, 0u);
    /* with it the sample is not taken: the estimate stays the prediction */
    assert_int_equal(kf_gate_run(VDC_R(100.0), 1100, 1000, 1 << 30, &at_spike, &end, &gated), 0);
    assert_true(fabs(at_spike - 25.0) < 0.5);
    assert_true(fabs(end - 25.0) < 0.5);
    assert_int_equal(gated, 1u);
    /* a lasting step of 100 N: its first sample is not taken, the second is, and the estimate follows */
    assert_int_equal(kf_gate_run(VDC_R(100.0), 1400, 1 << 30, 1000, &at_spike, &end, &gated), 0);
    assert_int_equal(gated, 1u);
    assert_true(fabs(end - 125.0) < 1.0);
    /* within the first VDC_KF_GATE_WARMUP samples the gate does not apply */
    assert_int_equal(kf_gate_run(VDC_R(100.0), 60, 50, 1 << 30, &at_spike, &end, &gated), 0);
    assert_int_equal(gated, 0u);
}
#endif

static void test_kf_bad_input(void **st)
{
    vdc_kf_params_t p;
    vdc_kf_state_t s;
    vdc_real z[2] = {0, (vdc_real)NAN}, out[2];
    (void)st;
    kf_params(&p);
    p.r[1] = VDC_R(0.0);
    assert_int_equal(vdc_kf_init(&p, &s), VDC_ERR_GAIN_NONPOSITIVE);
    kf_params(&p);
    p.n_ch = 14;
    assert_int_equal(vdc_kf_init(&p, &s), VDC_ERR_DIM);
    kf_params(&p);
    assert_int_equal(vdc_kf_init(&p, &s), VDC_OK);
    assert_int_equal(vdc_kf_step(&p, &s, z, VDC_R(0.001), out), VDC_ERR_INPUT_NONFINITE);
}

/* the plain recursion of vdc_kf_update's covariance, in double, n samples of period dt from diag(r, p0) */
static void kf_plain(double q, double r, double p0, double dt, int n, double P[3], double *K0)
{
    double P00 = r, P01 = 0.0, P11 = p0;
    int k;
    for (k = 0; k < n; ++k) {
        double S;
        P00 = P00 + 2.0 * dt * P01 + dt * dt * P11 + q * dt * dt * dt / 3.0;
        P01 = P01 + dt * P11 + q * dt * dt / 2.0;
        P11 = P11 + q * dt;
        S = P00 + r;
        *K0 = P00 / S;
        P11 = P11 - (P01 / S) * P01;
        P01 = (1.0 - *K0) * P01;
        P00 = (1.0 - *K0) * P00;
    }
    P[0] = P00;
    P[1] = P01;
    P[2] = P11;
}

static void test_kf_steady_start(void **st)
{
    /* dt_steady > 0: the covariance starts at the fixed point of the recursion (doubling, vdc_kf_reset): the
     * plain recursion's after 50,000 samples, to 1e-4 relative in float (its rounding over the doubling's
     * some 10 steps) and 1e-9 in double; the first sample's gain is the steady one (0.029 for q = 50, r =
     * 0.25 at 1 ms, against 0.5 from diag(r, p0_rate)), and a sample leaves the covariance where it was */
    const double tol = sizeof(vdc_real) == 4 ? 1e-4 : 1e-9;
    const double qs[3] = {50.0, 0.5, 1000.0}, rs[3] = {0.25, 0.0025, 0.25};
    vdc_kf_params_t p;
    vdc_kf_state_t s;
    int i, j;
    (void)st;
    kf_params(&p);
    p.n_ch = 3;
    for (i = 0; i < 3; ++i) {
        p.q[i] = (vdc_real)qs[i];
        p.r[i] = (vdc_real)rs[i];
    }
    p.dt_steady = VDC_R(0.001);
    assert_int_equal(vdc_kf_init(&p, &s), VDC_OK);
    for (i = 0; i < 3; ++i) {
        double P[3], K0;
        kf_plain(qs[i], rs[i], 100.0, 0.001, 50000, P, &K0);
        for (j = 0; j < 3; ++j) {
            assert_true(fabs((double)s.P[i][j] - P[j]) <= tol * fabs(P[j]));
        }
        if (i == 0) {
            assert_true(fabs(K0 - 0.029) < 0.001);
        }
    }
    {
        vdc_real z[3] = {VDC_R(1.0), VDC_R(2.0), VDC_R(3.0)}, out[3];
        vdc_real P0[3][3];
        memcpy(P0, s.P, sizeof P0);
        assert_int_equal(vdc_kf_step(&p, &s, z, VDC_R(0.001), out), VDC_OK); /* the start: x = z, P kept */
        assert_memory_equal(P0, s.P, sizeof P0);
        assert_true(out[0] == z[0] && out[2] == z[2]);
        assert_int_equal(vdc_kf_step(&p, &s, z, VDC_R(0.001), out), VDC_OK); /* one sample: P at its fixed point */
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                assert_true(fabs((double)s.P[i][j] - (double)P0[i][j]) <= 10.0 * tol * fabs((double)P0[i][j]));
            }
        }
    }
    /* its range: [0, 1] s */
    p.dt_steady = VDC_R(-0.001);
    assert_int_equal(vdc_kf_init(&p, &s), VDC_ERR_DT);
    p.dt_steady = VDC_R(2.0);
    assert_int_equal(vdc_kf_init(&p, &s), VDC_ERR_DT);
    p.dt_steady = (vdc_real)NAN;
    assert_int_equal(vdc_kf_init(&p, &s), VDC_ERR_PARAM_NONFINITE);
}

static void test_cycloid_of_eq77(void **st)
{
    vdc_ctrl_params_t p;
    vdc_real x[3], xd[3], xdd[3];
    (void)st;
    vdc_paper_defaults(&p);
    assert_int_equal(vdc_cycloid_init(&p.traj), VDC_OK);
    vdc_cycloid_eval(&p.traj, VDC_R(0.0), x, xd, xdd);
    assert_near(x[0], 0.5, 1e-6);
    assert_near(x[1], 1.0, 1e-6);
    assert_near(xd[0], 0.0, 1e-6);
    vdc_cycloid_eval(&p.traj, VDC_R(1.0), x, xd, xdd); /* half way: mean velocity x2 */
    assert_near(x[0], 0.25, 1e-5);
    assert_near(xd[0], 2.0 * -0.5 / 2.0, 1e-5);
    assert_near(xdd[0], 0.0, 1e-5);
    vdc_cycloid_eval(&p.traj, VDC_R(2.0), x, xd, xdd);
    assert_near(x[0], 0.0, 1e-5);
    assert_near(x[1], 1.1, 1e-5);
    assert_near(xd[1], 0.0, 1e-5);
    vdc_cycloid_eval(&p.traj, VDC_R(5.0), x, xd, xdd);
    assert_near(x[0], 0.5, 1e-5);
    assert_near(x[1], 1.1, 1e-5);
    vdc_cycloid_eval(&p.traj, VDC_R(10.0), x, xd, xdd);
    assert_near(x[0], 0.5, 1e-5);
    assert_near(x[1], 1.0, 1e-5);
    vdc_cycloid_eval(&p.traj, VDC_R(12.0), x, xd, xdd); /* held after the end */
    assert_near(x[1], 1.0, 1e-6);
    assert_near(xd[1], 0.0, 0);
    /* velocity is the derivative of position */
    {
        vdc_real xa[3], xb[3];
        vdc_cycloid_eval(&p.traj, VDC_R(3.3), x, xd, xdd);
        vdc_cycloid_eval(&p.traj, VDC_R(3.301), xb, NULL, NULL);
        vdc_cycloid_eval(&p.traj, VDC_R(3.299), xa, NULL, NULL);
        assert_near((xb[0] - xa[0]) / 0.002, xd[0], 1e-2);
    }
    p.traj.T[1] = VDC_R(0.0);
    assert_int_equal(vdc_cycloid_init(&p.traj), VDC_ERR_SCHEDULE);
    p.traj.n_wp = 1;
    assert_int_equal(vdc_cycloid_init(&p.traj), VDC_ERR_DIM);
}

static void test_schedule_of_eq76(void **st)
{
    vdc_ctrl_params_t p;
    (void)st;
    vdc_paper_defaults(&p);
    assert_int_equal(vdc_schedule_init(&p.f_env_schedule), VDC_OK);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(1.999)), 0.0, 0);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(2.0)), 10.0, 0);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(3.5)), 15.0, 0);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(4.5)), 5.0, 0);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(7.9)), 10.0, 0);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(9.0)), 0.0, 0);
    /* a blend of 50 ms at each step: the cycloid's profile from the level before (half way at 25 ms) */
    p.f_env_schedule.ramp = VDC_R(0.05);
    assert_int_equal(vdc_schedule_init(&p.f_env_schedule), VDC_OK);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(1.999)), 0.0, 0);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(2.0)), 0.0, 1e-5);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(2.025)), 5.0, 1e-4);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(2.05)), 10.0, 0);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(4.0125)), 15.0 - 10.0 * (0.25 - 1.0 / 6.283185307179586), 1e-4);
    assert_near(vdc_schedule_eval(&p.f_env_schedule, VDC_R(3.5)), 15.0, 0);
    {   /* its rate is continuous: no step between samples 0.1 ms apart, over the blend */
        double prev = 0.0, maxstep = 0.0;
        int k;
        for (k = 0; k <= 600; ++k) {
            const double v = (double)vdc_schedule_eval(&p.f_env_schedule, (vdc_real)(1.99 + 1e-4 * k));
            if (k > 0) {
                maxstep = fmax(maxstep, fabs(v - prev));
            }
            prev = v;
        }
        assert_true(maxstep < 10.0 * 2.0 * 1e-4 / 0.05 + 1e-4); /* 2 x the mean rate 10 N / 50 ms, at most */
    }
    p.f_env_schedule.ramp = VDC_R(1.5); /* longer than the shortest interval (1 s) */
    assert_int_equal(vdc_schedule_init(&p.f_env_schedule), VDC_ERR_SCHEDULE);
    p.f_env_schedule.ramp = VDC_R(-0.01);
    assert_int_equal(vdc_schedule_init(&p.f_env_schedule), VDC_ERR_SCHEDULE);
    p.f_env_schedule.ramp = (vdc_real)NAN;
    assert_int_equal(vdc_schedule_init(&p.f_env_schedule), VDC_ERR_PARAM_NONFINITE);
    p.f_env_schedule.ramp = VDC_R(0.0);
    p.f_env_schedule.t[3] = VDC_R(2.5);
    assert_int_equal(vdc_schedule_init(&p.f_env_schedule), VDC_ERR_SCHEDULE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_kf_reduces_noise_within_half_newton),
        cmocka_unit_test(test_kf_bad_input),
#if VDC_SHAPING
        cmocka_unit_test(test_kf_gate_rejects_a_spike_and_takes_a_step),
#endif
        cmocka_unit_test(test_kf_steady_start),
        cmocka_unit_test(test_cycloid_of_eq77),
        cmocka_unit_test(test_schedule_of_eq76),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
