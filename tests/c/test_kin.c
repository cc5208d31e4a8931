/* Kinematics: FK of the paper's arms, Jacobian identities, inversion, bad tables. */
#include "tu.h"
#include <string.h>

static void test_paper_fk_puts_wrists_on_grasp_points(void **st)
{
    vdc_arm_params_t a;
    vdc_kin_state_t s;
    vdc_real q[3], qd[3] = {0, 0, 0};
    (void)st;
    /* (73) without the +0.1 and (74): wrists at (0.4, 1) and (0.6, 1), pointing down */
    vdc_paper_arm(&a, 0);
    assert_int_equal(vdc_kin_init(&a), VDC_OK);
    vdc_paper_q0(0, q);
    q[0] -= VDC_R(0.1);
    vdc_kin_step(&a, q, qd, &s);
    assert_near(s.pe[0], 0.4, TOL_TIGHT * 10);
    assert_near(s.pe[1], 1.0, TOL_TIGHT * 10);
    assert_near(s.Re[0], 0.0, TOL_TIGHT * 10); /* cos(-pi/2) */
    assert_near(s.Re[3], -1.0, TOL_TIGHT * 10);
    vdc_paper_arm(&a, 1);
    vdc_paper_q0(1, q);
    vdc_kin_step(&a, q, qd, &s);
    assert_near(s.pe[0], 0.6, TOL_TIGHT * 10);
    assert_near(s.pe[1], 1.0, TOL_TIGHT * 10);
    assert_near(s.Re[3], -1.0, TOL_TIGHT * 10);
    /* |det J| = l1 l2 |sin q2| for the planar arm */
    assert_near(s.w, fabs(sin(2.0 * M_PI / 3.0)), TOL_LOOSE);
}

static void test_twist_equals_j_qdot(void **st)
{
    vdc_arm_params_t a;
    vdc_kin_state_t s;
    vdc_real q[3] = {VDC_R(0.3), VDC_R(1.2), VDC_R(-0.4)}, qd[3] = {VDC_R(0.5), VDC_R(-1.0), VDC_R(2.0)};
    int r, i;
    (void)st;
    vdc_paper_arm(&a, 0);
    vdc_kin_step(&a, q, qd, &s);
    for (r = 0; r < 6; ++r) {
        double acc = 0.0;
        for (i = 0; i < 3; ++i) {
            acc += (double)s.J[r][i] * (double)qd[i];
        }
        assert_near(acc, s.ve[r], TOL_TIGHT);
    }
    /* planar: no out-of-plane motion */
    assert_near(s.ve[2], 0.0, 1e-12);
    assert_near(s.ve[3], 0.0, 1e-12);
    assert_near(s.ve[4], 0.0, 1e-12);
}

/* the planar path of the kinematics (angle sums) gives the generic path's outputs */
static void test_planar_path_equals_generic(void **st)
{
    vdc_arm_params_t a;
    unsigned seed = 11u;
    int t, k, r, i;
    (void)st;
    for (k = 0; k < 2; ++k) {
        vdc_paper_arm(&a, k);
        assert_true(vdc_kin_is_planar(&a));
        for (t = 0; t < 200; ++t) {
            vdc_kin_state_t g, pl;
            vdc_real q[3], qd[3];
            for (i = 0; i < 3; ++i) {
                q[i] = (vdc_real)tu_rand(&seed, -3.0, 3.0);
                qd[i] = (vdc_real)tu_rand(&seed, -5.0, 5.0);
            }
            memset(&g, 0x5A, sizeof g); /* every output written, nothing left from before */
            memset(&pl, 0xA5, sizeof pl);
            vdc_kin_reset(&pl); /* the planar path's contract: what it does not write is the reset's */
            vdc_kin_step(&a, q, qd, &g);
            vdc_kin_step_planar(&a, q, qd, &pl);
            for (i = 0; i < 3; ++i) {
                assert_near(pl.pe[i], g.pe[i], TOL_TIGHT);
            }
            for (i = 0; i < 9; ++i) {
                assert_near(pl.Re[i], g.Re[i], TOL_TIGHT);
            }
            for (i = 0; i < 3; ++i) {
                int j;
                for (j = 0; j < 9; ++j) {
                    assert_near(pl.R[i][j], g.R[i][j], TOL_TIGHT);
                    assert_near(pl.R_rel[i][j], g.R_rel[i][j], TOL_TIGHT);
                }
                for (j = 0; j < 3; ++j) {
                    assert_near(pl.p[i][j], g.p[i][j], TOL_TIGHT);
                }
            }
            for (r = 0; r < 6; ++r) {
                assert_near(pl.ve[r], g.ve[r], 10 * TOL_TIGHT);
                for (i = 0; i < VDC_MAX_DOF; ++i) {
                    assert_near(pl.J[r][i], g.J[r][i], TOL_TIGHT);
                    assert_near(pl.Jdot[r][i], g.Jdot[r][i], 10 * TOL_TIGHT);
                }
            }
            assert_near(pl.w, g.w, TOL_TIGHT);
        }
    }
    /* not planar: a joint turned out of the plane, another task row set */
    vdc_paper_arm(&a, 0);
    a.joint_R[1][4] = VDC_R(0.0);
    a.joint_R[1][5] = VDC_R(-1.0);
    a.joint_R[1][7] = VDC_R(1.0);
    a.joint_R[1][8] = VDC_R(0.0);
    assert_false(vdc_kin_is_planar(&a));
    vdc_paper_arm(&a, 0);
    a.task_rows[2] = 4;
    assert_false(vdc_kin_is_planar(&a));
    vdc_paper_arm(&a, 0);
    a.joint_p[2][2] = VDC_R(0.1);
    assert_false(vdc_kin_is_planar(&a));
}

static void test_solve_exact_and_dls(void **st)
{
    vdc_arm_params_t a;
    vdc_kin_state_t s;
    vdc_real q[3] = {VDC_R(0.3), VDC_R(1.2), VDC_R(-0.4)}, qd[3] = {0, 0, 0}, x[3] = {VDC_R(0.1), VDC_R(-0.2), VDC_R(0.3)};
    vdc_real out[3];
    int dls = -1, r, i;
    (void)st;
    vdc_paper_arm(&a, 0);
    vdc_kin_step(&a, q, qd, &s);
    assert_int_equal(vdc_kin_solve(&a, &s, x, out, &dls), VDC_OK);
    assert_int_equal(dls, 0);
    for (r = 0; r < 3; ++r) {
        double acc = 0.0;
        for (i = 0; i < 3; ++i) {
            acc += (double)s.J[a.task_rows[r]][i] * (double)out[i];
        }
        assert_near(acc, x[r], TOL_LOOSE);
    }
    /* singular: stretched elbow */
    q[1] = VDC_R(0.0);
    vdc_kin_step(&a, q, qd, &s);
    assert_true(s.w < a.w_min);
    assert_int_equal(vdc_kin_solve(&a, &s, x, out, &dls), VDC_OK);
    assert_int_equal(dls, 1);
    for (i = 0; i < 3; ++i) {
        assert_true(isfinite((double)out[i]) && fabs((double)out[i]) < 1e3);
    }
}

static void test_bad_tables_rejected(void **st)
{
    vdc_arm_params_t a;
    (void)st;
    assert_int_equal(vdc_kin_init(NULL), VDC_ERR_NULL);
    vdc_paper_arm(&a, 0);
    a.n_dof = 0;
    assert_int_equal(vdc_kin_init(&a), VDC_ERR_DIM);
    vdc_paper_arm(&a, 0);
    a.n_dof = 8;
    assert_int_equal(vdc_kin_init(&a), VDC_ERR_DIM);
    vdc_paper_arm(&a, 0);
    a.m = 4; /* more task rows than joints */
    a.task_rows[3] = 4;
    assert_int_equal(vdc_kin_init(&a), VDC_ERR_TASK_ROWS);
    vdc_paper_arm(&a, 0);
    a.task_rows[1] = 0; /* repeated */
    assert_int_equal(vdc_kin_init(&a), VDC_ERR_TASK_ROWS);
    vdc_paper_arm(&a, 0);
    a.joint_p[1][0] = (vdc_real)NAN;
    assert_int_equal(vdc_kin_init(&a), VDC_ERR_PARAM_NONFINITE);
    vdc_paper_arm(&a, 0);
    a.joint_R[2][0] = VDC_R(1.5);
    assert_int_equal(vdc_kin_init(&a), VDC_ERR_ROTATION);
    vdc_paper_arm(&a, 0);
    a.q_min[0] = a.q_max[0];
    assert_int_equal(vdc_kin_init(&a), VDC_ERR_BOUNDS);
    vdc_paper_arm(&a, 0);
    a.w_min = VDC_R(-1.0);
    assert_int_equal(vdc_kin_init(&a), VDC_ERR_GAIN_NEGATIVE);
}

static void test_object_jacobian_planar(void **st)
{
    const uint8_t rows[3] = {0, 1, 5};
    vdc_real R[9], r[3] = {VDC_R(-0.1), VDC_R(0.05), VDC_R(0.0)}, J[9];
    const double c = cos(0.3), s = sin(0.3);
    (void)st;
    R[0] = (vdc_real)c; R[1] = (vdc_real)-s; R[2] = 0;
    R[3] = (vdc_real)s; R[4] = (vdc_real)c; R[5] = 0;
    R[6] = 0; R[7] = 0; R[8] = 1;
    vdc_object_jacobian(rows, 3, R, r, J);
    /* [1 0 -(Rr)_y; 0 1 (Rr)_x; 0 0 1] */
    assert_near(J[0], 1.0, 0);
    assert_near(J[2], -(s * -0.1 + c * 0.05), TOL_TIGHT);
    assert_near(J[5], c * -0.1 - s * 0.05, TOL_TIGHT);
    assert_near(J[8], 1.0, 0);
    assert_near(J[6], 0.0, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_paper_fk_puts_wrists_on_grasp_points),
        cmocka_unit_test(test_twist_equals_j_qdot),
        cmocka_unit_test(test_planar_path_equals_generic),
        cmocka_unit_test(test_solve_exact_and_dls),
        cmocka_unit_test(test_bad_tables_rejected),
        cmocka_unit_test(test_object_jacobian_planar),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
