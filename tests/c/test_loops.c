/* Inner loop (23)-(25), internal-force PI (28), outer loop (30)-(33), force separation. */
#include "tu.h"
#include <string.h>
#include "vdc/vdc_math.h"

static void inner_params(vdc_inner_params_t *p)
{
    int k, j;
    memset(p, 0, sizeof(*p));
    p->m = 3;
    for (k = 0; k < 2; ++k) {
        for (j = 0; j < 6; ++j) {
            p->H[k][j] = VDC_R(1.0);
            p->D[k][j] = VDC_R(80.0);
            p->K[k][j] = VDC_R(300.0);
            p->e_max[k][j] = VDC_R(0.05);
        }
    }
}

static void test_inner_settles_to_force_over_stiffness(void **st)
{
    vdc_inner_params_t p;
    vdc_inner_state_t s;
    vdc_real FI[2][6] = {{0}}, FId[2][6] = {{0}};
    int k;
    (void)st;
    inner_params(&p);
    assert_int_equal(vdc_inner_init(&p, &s), VDC_OK);
    FId[0][0] = VDC_R(25.0);
    FI[0][0] = VDC_R(28.0); /* squeezing 3 N too hard: the reference of arm a backs off in -x */
    for (k = 0; k < 4000; ++k) {
        assert_int_equal(vdc_inner_step(&p, &s, (const vdc_real(*)[6])FI, (const vdc_real(*)[6])FId, VDC_R(0.001)), VDC_OK);
    }
    assert_near(s.e[0][0], -3.0 / 300.0, TOL_LOOSE);
    assert_near(s.e[1][0], 0.0, 0);
    assert_int_equal(s.clamped, 0u);
    /* a huge error is clamped at e_max */
    FI[0][0] = VDC_R(500.0);
    for (k = 0; k < 2000; ++k) {
        vdc_inner_step(&p, &s, (const vdc_real(*)[6])FI, (const vdc_real(*)[6])FId, VDC_R(0.001));
    }
    assert_near(s.e[0][0], -0.05, TOL_LOOSE);
    assert_int_equal(s.clamped, 1u);
}

static void test_inner_bad_params(void **st)
{
    vdc_inner_params_t p;
    vdc_inner_state_t s;
    vdc_real F[2][6] = {{0}};
    (void)st;
    inner_params(&p);
    p.H[1][2] = VDC_R(0.0);
    assert_int_equal(vdc_inner_init(&p, &s), VDC_ERR_GAIN_NONPOSITIVE);
    inner_params(&p);
    p.K[0][0] = VDC_R(-3.0);
    assert_int_equal(vdc_inner_init(&p, &s), VDC_ERR_GAIN_NEGATIVE);
    inner_params(&p);
    p.D[0][1] = (vdc_real)NAN;
    assert_int_equal(vdc_inner_init(&p, &s), VDC_ERR_PARAM_NONFINITE);
    inner_params(&p);
    p.m = 7;
    assert_int_equal(vdc_inner_init(&p, &s), VDC_ERR_DIM);
    inner_params(&p);
    assert_int_equal(vdc_inner_init(&p, &s), VDC_OK);
    assert_int_equal(vdc_inner_step(&p, &s, (const vdc_real(*)[6])F, (const vdc_real(*)[6])F, (vdc_real)NAN), VDC_ERR_DT);
}

static void test_ifc_pi_and_antiwindup(void **st)
{
    vdc_ifc_params_t p;
    vdc_ifc_state_t s;
    vdc_real FI[2][6] = {{0}}, FId[2][6] = {{0}}, u[2][6];
    int k, j;
    (void)st;
    memset(&p, 0, sizeof(p));
    p.m = 3;
    for (k = 0; k < 2; ++k) {
        for (j = 0; j < 6; ++j) {
            p.Kp[k][j] = VDC_R(5.0);
            p.Ki[k][j] = VDC_R(20.0);
            p.z_max[k][j] = VDC_R(10.0);
        }
    }
    assert_int_equal(vdc_ifc_init(&p, &s), VDC_OK);
    FId[0][0] = VDC_R(25.0);
    FI[0][0] = VDC_R(24.0);
    assert_int_equal(vdc_ifc_step(&p, &s, (const vdc_real(*)[6])FI, (const vdc_real(*)[6])FId, VDC_R(0.001), u), VDC_OK);
    assert_near(u[0][0], 25.0 + 5.0 * 1.0 + 20.0 * 1.0 * 0.001, TOL_LOOSE);
    for (k = 0; k < 1000; ++k) {
        vdc_ifc_step(&p, &s, (const vdc_real(*)[6])FI, (const vdc_real(*)[6])FId, VDC_R(0.001), u);
    }
    assert_near(s.z[0][0], 10.0, TOL_LOOSE); /* 20 N/s for 1 s would be 20 N: clamped at 10 */
    assert_int_equal(s.clamped, 1u);
    assert_near(u[0][0], 25.0 + 5.0 + 10.0, TOL_LOOSE);
    p.z_max[0][0] = VDC_R(0.0);
    assert_int_equal(vdc_ifc_init(&p, &s), VDC_ERR_GAIN_NONPOSITIVE);
    p.z_max[0][0] = VDC_R(1.0);
    p.Ki[1][2] = VDC_R(-1.0);
    assert_int_equal(vdc_ifc_init(&p, &s), VDC_ERR_GAIN_NEGATIVE);
}

static void outer_params(vdc_outer_params_t *p)
{
    memset(p, 0, sizeof(*p));
    p->H = VDC_R(3.0);
    p->K = VDC_R(300.0);
    p->alpha = VDC_R(0.01);
    p->beta = VDC_R(20.0);
    p->d0 = VDC_R(10.0);
    p->dt_nominal = VDC_R(0.001);
    p->env_stiffness_max = VDC_R(8000.0);
    p->e_max = VDC_R(0.1);
    p->psi_max = VDC_R(0.1);
    p->adapt_psi = 1;
    p->dyn_damping = 1;
}

static void test_outer_alpha_bound(void **st)
{
    vdc_outer_params_t p;
    vdc_outer_state_t s;
    vdc_real b = 0;
    (void)st;
    outer_params(&p);
    assert_int_equal(vdc_outer_init(&p, &s, &b), VDC_OK);
    assert_near(b, 0.0203431, 1e-6); /* (66) with the paper's gains */
    p.alpha = VDC_R(0.0204);
    assert_int_equal(vdc_outer_init(&p, &s, &b), VDC_ERR_ALPHA_BOUND);
    assert_near(b, 0.0203431, 1e-6);
    p.alpha = VDC_R(-0.001);
    assert_int_equal(vdc_outer_init(&p, &s, &b), VDC_ERR_ALPHA_BOUND);
    /* unbounded environment: the K_env -> inf limit 0.06 / 3.06 */
    outer_params(&p);
    p.env_stiffness_max = VDC_R(0.0);
    assert_int_equal(vdc_outer_init(&p, &s, &b), VDC_OK);
    assert_near(b, 0.06 / 3.06, 1e-6);
    outer_params(&p);
    p.d0 = VDC_R(0.5);
    assert_int_equal(vdc_outer_init(&p, &s, NULL), VDC_ERR_GAIN_NEGATIVE);
    outer_params(&p);
    p.H = VDC_R(0.0);
    assert_int_equal(vdc_outer_init(&p, &s, NULL), VDC_ERR_GAIN_NONPOSITIVE);
}

static void test_outer_converges_on_a_spring(void **st)
{
    /* ideal tracking: object at x_d - e, F = K_env * max(0, x - x_w); K_env and x_w unknown to the loop */
    const double kenv[3] = {4000.0, 8000.0, 20000.0}, xw[3] = {1.08, 1.09, 1.1};
    int a, b, k;
    (void)st;
    for (a = 0; a < 3; ++a) {
        for (b = 0; b < 3; ++b) {
            vdc_outer_params_t p;
            vdc_outer_state_t s;
            double F = 0.0;
            outer_params(&p);
            p.env_stiffness_max = VDC_R(20000.0);
            assert_int_equal(vdc_outer_init(&p, &s, NULL), VDC_OK);
            for (k = 0; k < 4000; ++k) {
                double x;
                assert_int_equal(vdc_outer_step(&p, &s, (vdc_real)F, VDC_R(10.0), VDC_R(0.001)), VDC_OK);
                x = 1.1 - (double)s.e;
                F = kenv[a] * (x > xw[b] ? x - xw[b] : 0.0);
            }
            assert_near(F, 10.0, 0.05);
            assert_true(s.d >= VDC_R(1.0) && s.d <= VDC_R(10.0));
        }
    }
}

static void test_outer_release(void **st)
{
    /* Ours: with F_d = 0, psi relaxes to 0 (rate 5 1/s) and does not wind up on a touch;
     * in free motion (F below the threshold) d = 1. */
    vdc_outer_params_t p;
    vdc_outer_state_t s;
    vdc_real psi_contact;
    int k;
    (void)st;
    outer_params(&p);
    p.release_rate = VDC_R(5.0);
    p.free_threshold = VDC_R(1.0);
    assert_int_equal(vdc_outer_init(&p, &s, NULL), VDC_OK);
    for (k = 0; k < 1500; ++k) { /* contact, force below the setpoint: psi grows */
        assert_int_equal(vdc_outer_step(&p, &s, VDC_R(4.0), VDC_R(10.0), VDC_R(0.001)), VDC_OK);
    }
    psi_contact = s.psi;
    assert_true(psi_contact > VDC_R(0.01));
    for (k = 0; k < 1000; ++k) { /* 1 s of free motion: exp(-5) of psi is left at most */
        assert_int_equal(vdc_outer_step(&p, &s, VDC_R(0.0), VDC_R(0.0), VDC_R(0.001)), VDC_OK);
        assert_true(s.d == VDC_R(1.0));
    }
    assert_true(vdc_fabs(s.psi) < VDC_R(0.0068) * psi_contact);
    for (k = 0; k < 500; ++k) { /* a touch while no force is wanted: psi stays at its released value */
        assert_int_equal(vdc_outer_step(&p, &s, VDC_R(12.0), VDC_R(0.0), VDC_R(0.001)), VDC_OK);
    }
    assert_true(vdc_fabs(s.psi) < VDC_R(0.0068) * psi_contact);
    assert_true(s.e > VDC_R(0.03)); /* the impedance alone backs off: e -> F / K_o = 0.04 m */
    p.release_rate = VDC_R(-1.0);
    assert_int_equal(vdc_outer_init(&p, &s, NULL), VDC_ERR_GAIN_NEGATIVE);
}

static void test_outer_switches(void **st)
{
    vdc_outer_params_t p;
    vdc_outer_state_t s;
    int k;
    (void)st;
    outer_params(&p);
    p.adapt_psi = 0;
    p.dyn_damping = 0;
    p.alpha = VDC_R(1.0); /* not checked when psi is off (algorithm 3) */
    assert_int_equal(vdc_outer_init(&p, &s, NULL), VDC_OK);
    for (k = 0; k < 100; ++k) {
        assert_int_equal(vdc_outer_step(&p, &s, (vdc_real)(k % 7), VDC_R(10.0), VDC_R(0.001)), VDC_OK);
        assert_near(s.psi, 0.0, 0);
        assert_near(s.d, 1.0, 0);
        assert_near(s.D, 2.0 * 30.0, TOL_LOOSE);
    }
    assert_int_equal(vdc_outer_step(&p, &s, (vdc_real)NAN, VDC_R(10.0), VDC_R(0.001)), VDC_ERR_INPUT_NONFINITE);
}

static void test_fsep_identities(void **st)
{
    const uint8_t rows[3] = {0, 1, 5};
    unsigned seed = 7u;
    int t, i;
    (void)st;
    for (t = 0; t < 100; ++t) {
        vdc_real R[9], ra[3], rb[3], Ja[9], Jb[9], F[6], FE[6], FI[6];
        const double th = tu_rand(&seed, -3.0, 3.0);
        double scale = 0.0;
        R[0] = (vdc_real)cos(th); R[1] = (vdc_real)-sin(th); R[2] = 0;
        R[3] = (vdc_real)sin(th); R[4] = (vdc_real)cos(th); R[5] = 0;
        R[6] = 0; R[7] = 0; R[8] = 1;
        for (i = 0; i < 3; ++i) {
            ra[i] = (i < 2) ? (vdc_real)tu_rand(&seed, -0.5, 0.5) : VDC_R(0.0);
            rb[i] = (i < 2) ? (vdc_real)tu_rand(&seed, -0.5, 0.5) : VDC_R(0.0);
        }
        for (i = 0; i < 6; ++i) {
            F[i] = (vdc_real)tu_rand(&seed, -50.0, 50.0);
            scale = fmax(scale, fabs((double)F[i]));
        }
        vdc_object_jacobian(rows, 3, R, ra, Ja);
        vdc_object_jacobian(rows, 3, R, rb, Jb);
        assert_int_equal(vdc_fsep_step(3, Ja, Jb, F, FE, FI), VDC_OK);
        for (i = 0; i < 6; ++i) {
            assert_near(FE[i] + FI[i], F[i], TOL_TIGHT * scale); /* (17) */
        }
        {
            /* the closed form for two planar grasps gives the Cholesky solve's parts */
            vdc_real PE[6], PI[6];
            assert_int_equal(vdc_fsep_planar(R, ra, rb, F, PE, PI), VDC_OK);
            for (i = 0; i < 6; ++i) {
                assert_near(PE[i], FE[i], TOL_TIGHT * scale);
                assert_near(PI[i], FI[i], TOL_TIGHT * scale);
            }
        }
        for (i = 0; i < 3; ++i) { /* J_o^T F_I = 0 */
            double acc = 0.0;
            int r;
            for (r = 0; r < 3; ++r) {
                acc += (double)Ja[r * 3 + i] * (double)FI[r] + (double)Jb[r * 3 + i] * (double)FI[3 + r];
            }
            assert_near(acc, 0.0, 10 * TOL_TIGHT * scale);
        }
    }
    assert_int_equal(vdc_fsep_step(0, NULL, NULL, NULL, NULL, NULL), VDC_ERR_NULL);
    assert_int_equal(vdc_fsep_planar(NULL, NULL, NULL, NULL, NULL, NULL), VDC_ERR_NULL);
    {
        vdc_real J[9] = {0}, F[6] = {0}, o[6];
        assert_int_equal(vdc_fsep_step(7, J, J, F, o, o), VDC_ERR_DIM);
        assert_int_equal(vdc_fsep_step(3, J, J, F, o, o), VDC_ERR_SINGULAR); /* J_o = 0: not SPD */
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_inner_settles_to_force_over_stiffness),
        cmocka_unit_test(test_inner_bad_params),
        cmocka_unit_test(test_ifc_pi_and_antiwindup),
        cmocka_unit_test(test_outer_alpha_bound),
        cmocka_unit_test(test_outer_converges_on_a_spring),
        cmocka_unit_test(test_outer_switches),
        cmocka_unit_test(test_outer_release),
        cmocka_unit_test(test_fsep_identities),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
