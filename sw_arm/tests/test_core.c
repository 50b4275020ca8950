/* Unit tests of the core math: eq 1-2, electrical calibration, distortion, eq 14-17, and
 * every psdrx_solve status. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "test_util.h"

#include "psdrx/core.h"

static psdrx_model default_model(void)
{
    psdrx_model m;
    memset(&m, 0, sizeof m);
    m.psd.lx_mm = 9.0;
    m.psd.ly_mm = 9.0;
    m.lens.f_mm = 16.0;
    m.plane.abcd[2] = 1.0;
    m.plane.abcd[3] = -2500.0;
    for (int i = 0; i < 4; i++)
        m.elec.gain[i] = 1.0;
    assert_int_equal(psdrx_model_check(&m), PSDRX_OK);
    return m;
}

static void close_rel(double a, double b, double rel)
{
    double tol = rel * fmax(1.0, fabs(b));
    if (!(fabs(a - b) <= tol))
        fail_msg("%.17g != %.17g (tol %.3g)", a, b, tol);
}

static void test_impact_inverts_split(void **state)
{
    (void)state;
    psdrx_psd psd = {9.0, 9.0};
    const double pts[][2] = {{0, 0}, {4.5, 4.5}, {-4.5, 4.5}, {1.25, -3.0}, {-2.2, -0.7}};
    for (size_t i = 0; i < sizeof pts / sizeof pts[0]; i++) {
        double v[4], x, y;
        test_split(pts[i][0], pts[i][1], 3.7, v);
        assert_int_equal(psdrx_impact_point(&psd, v, &x, &y), PSDRX_OK);
        close_rel(x, pts[i][0], 1e-14);
        close_rel(y, pts[i][1], 1e-14);
    }
}

static void test_impact_errors(void **state)
{
    (void)state;
    psdrx_psd psd = {9.0, 9.0};
    double x, y;
    double zero[4] = {0, 0, 0, 0}, neg[4] = {-1, -1, 0.5, 0.5}, nanv[4] = {1, NAN, 1, 1};
    assert_int_equal(psdrx_impact_point(&psd, zero, &x, &y), PSDRX_E_SUM);
    assert_int_equal(psdrx_impact_point(&psd, neg, &x, &y), PSDRX_E_SUM);
    assert_int_equal(psdrx_impact_point(&psd, nanv, &x, &y), PSDRX_E_NONFINITE);
}

static void test_impact_ml(void **state)
{
    (void)state;
    psdrx_psd psd = {9.0, 9.0};
    const double one[4] = {1, 1, 1, 1};
    const double pts[][2] = {{0, 0}, {4.5, 4.5}, {-4.5, 4.5}, {1.25, -3.0}, {-2.2, -0.7}};
    for (size_t i = 0; i < sizeof pts / sizeof pts[0]; i++) {
        double v[4], x, y;
        test_split(pts[i][0], pts[i][1], 3.7, v);
        assert_int_equal(psdrx_impact_ml(&psd, v, one, &x, &y), PSDRX_OK);
        close_rel(x, pts[i][0], 1e-12);
        close_rel(y, pts[i][1], 1e-12);
    }
    /* a noisy record at the diagonal periphery: the values of psdrx.psd.impact_ml, equal
     * weights and per-channel ones */
    const double v[4] = {12.999999999999995, 808.0, 90.99999999999999, 85.99999999999999};
    const double sg[4] = {1.0, 2.0, 1.5, 0.5};
    double x, y, xe, ye;
    assert_int_equal(psdrx_impact_ml(&psd, v, one, &x, &y), PSDRX_OK);
    close_rel(x, 3.6308630566381397, 1e-12);
    close_rel(y, 3.5858370944869753, 1e-12);
    assert_int_equal(psdrx_impact_ml(&psd, v, sg, &x, &y), PSDRX_OK);
    close_rel(x, 3.6332450725904475, 1e-12);
    close_rel(y, 3.5818876937229476, 1e-12);
    assert_int_equal(psdrx_impact_point(&psd, v, &xe, &ye), PSDRX_OK);
    assert_true(fabs(xe - x) > 1e-3);   /* eq 1-2 is another estimate there */
    /* bad input */
    const double zero[4] = {0, 0, 0, 0}, bad[4] = {1, 0, 1, 1}, nans[4] = {1, NAN, 1, 1};
    assert_int_equal(psdrx_impact_ml(&psd, zero, one, &x, &y), PSDRX_E_SUM);
    assert_int_equal(psdrx_impact_ml(&psd, v, bad, &x, &y), PSDRX_E_PARAM);
    assert_int_equal(psdrx_impact_ml(&psd, v, nans, &x, &y), PSDRX_E_PARAM);
    assert_int_equal(psdrx_impact_ml(&psd, nans, one, &x, &y), PSDRX_E_NONFINITE);
    /* through psdrx_solve: the estimator switch */
    psdrx_model m = default_model();
    psdrx_position p12, pml;
    assert_int_equal(psdrx_solve(&m, v, &p12), PSDRX_OK);
    m.estimator = PSDRX_EST_ML;
    assert_int_equal(psdrx_solve(&m, v, &pml), PSDRX_OK);
    close_rel(pml.meas_x, 3.6308630566381397, 1e-12);
    assert_true(fabs(pml.x - p12.x) > 0.1);
}

static void test_electrical(void **state)
{
    (void)state;
    psdrx_electrical c = {{2, 0.5, 1, 4}, {1, 2, 3, 4}, {0, 0, 0, 0}};
    double raw[4] = {10, 20, 30, 40}, out[4];
    assert_int_equal(psdrx_electrical_apply(&c, raw, out), PSDRX_OK);
    assert_true(out[0] == 18.0 && out[1] == 9.0 && out[2] == 27.0 && out[3] == 144.0);
    /* noise floor: sqrt(5^2 - 3^2) = 4, then below the floor clamps to 0 */
    psdrx_electrical n = {{1, 1, 1, 1}, {0, 0, 0, 0}, {3, 3, 3, 3}};
    double r2[4] = {5, 2, 3, -5};
    assert_int_equal(psdrx_electrical_apply(&n, r2, out), PSDRX_OK);
    assert_true(out[0] == 4.0 && out[1] == 0.0 && out[2] == 0.0 && out[3] == 4.0);
    double bad[4] = {1, 1, INFINITY, 1};
    assert_int_equal(psdrx_electrical_apply(&c, bad, out), PSDRX_E_NONFINITE);
}

static void test_distortion_roundtrip(void **state)
{
    (void)state;
    const psdrx_lens lenses[] = {{16, 0, 0, 0, 0},        {16, 0.1, -0.2, -0.05, 0.01},
                                 {16, 0, 0, 0.08, -0.02}, {12, 0.3, 0.1, -0.2, 0.0},
                                 {16, 0, 0, 0.0, 0.3}};
    srand(12345);
    for (size_t L = 0; L < sizeof lenses / sizeof lenses[0]; L++) {
        for (int k = 0; k < 500; k++) {
            double xu = ((double)rand() / RAND_MAX - 0.5) * 9.0;
            double yu = ((double)rand() / RAND_MAX - 0.5) * 9.0;
            double x, y, xr, yr;
            assert_int_equal(psdrx_distort(&lenses[L], xu, yu, &x, &y), PSDRX_OK);
            psdrx_status st = psdrx_undistort(&lenses[L], x, y, &xr, &yr);
            if (st == PSDRX_E_UNDISTORT)
                continue; /* beyond the monotone branch (checked below) */
            assert_int_equal(st, PSDRX_OK);
            close_rel(xr, xu, 1e-12);
            close_rel(yr, yu, 1e-12);
        }
    }
}

static void test_undistort_limits(void **state)
{
    (void)state;
    /* k1 < 0, k2 = 0: g(r) = r - 0.2 r^3 peaks at r = 1/sqrt(0.6), g = 0.5164 */
    psdrx_lens l = {16, 0, 0, -0.2, 0};
    double rmax = psdrx_lens_max_radius(&l);
    close_rel(rmax, 1.0 / sqrt(0.6), 1e-15);
    double xu, yu;
    double gmax = rmax * (1 - 0.2 * rmax * rmax) * 16.0;
    assert_int_equal(psdrx_undistort(&l, gmax * 0.999, 0, &xu, &yu), PSDRX_OK);
    assert_true(xu > 0 && xu / 16.0 < rmax);
    assert_int_equal(psdrx_undistort(&l, gmax * 1.001, 0, &xu, &yu), PSDRX_E_UNDISTORT);
    assert_int_equal(psdrx_undistort(&l, NAN, 0, &xu, &yu), PSDRX_E_NONFINITE);
    psdrx_lens l0 = {16, 0, 0, 0, 0};
    assert_true(isinf(psdrx_lens_max_radius(&l0)));
    psdrx_lens lp = {16, 0, 0, 0.1, 0.05};
    assert_true(isinf(psdrx_lens_max_radius(&lp)));
}

static void test_plane_normalise(void **state)
{
    (void)state;
    psdrx_plane p = {{0, 0, -2, 5000}};
    assert_int_equal(psdrx_plane_normalise(&p), PSDRX_OK);
    assert_true(p.abcd[2] == 1.0 && p.abcd[3] == -2500.0);
    psdrx_plane z = {{0, 0, 0, 1}};
    assert_int_equal(psdrx_plane_normalise(&z), PSDRX_E_PARAM);
    psdrx_plane n = {{0, NAN, 1, 1}};
    assert_int_equal(psdrx_plane_normalise(&n), PSDRX_E_NONFINITE);
}

static void test_intersect(void **state)
{
    (void)state;
    psdrx_plane p = {{0, 0, 1, -1000}};
    double P[3];
    assert_int_equal(psdrx_intersect(&p, 0.1, -0.2, P), PSDRX_OK);
    close_rel(P[0], 100, 1e-15);
    close_rel(P[1], -200, 1e-15);
    close_rel(P[2], 1000, 1e-15);
    /* plane x = 500 (normal along X): parallel to rays with tan_x = 0 */
    psdrx_plane px = {{1, 0, 0, -500}};
    assert_int_equal(psdrx_intersect(&px, 0.0, 0.1, P), PSDRX_E_PARALLEL);
    assert_int_equal(psdrx_intersect(&px, -0.1, 0.1, P), PSDRX_E_BEHIND);
    assert_int_equal(psdrx_intersect(&px, 0.1, 0.1, P), PSDRX_OK);
    close_rel(P[2], 5000, 1e-14);
}

static void test_solve_all_statuses(void **state)
{
    (void)state;
    psdrx_model m = default_model();
    psdrx_position pos;
    double v[4];
    test_split(1.6, -0.8, 1.0, v);
    assert_int_equal(psdrx_solve(&m, v, &pos), PSDRX_OK);
    close_rel(pos.x, 2500 * 0.1, 1e-13);
    close_rel(pos.y, -2500 * 0.05, 1e-13);
    close_rel(pos.z, 2500, 1e-15);
    close_rel(pos.theta_x, atan(0.1), 1e-15);
    close_rel(pos.impact_x, 1.6, 1e-15);
    double nanv[4] = {1, 1, NAN, 1};
    assert_int_equal(psdrx_solve(&m, nanv, &pos), PSDRX_E_NONFINITE);
    double zero[4] = {0, 0, 0, 0};
    assert_int_equal(psdrx_solve(&m, zero, &pos), PSDRX_E_SUM);
    double off[4] = {-0.5, 2.0, 0.0, 0.0}; /* x = 9 * 2.5 / 3 = 7.5 > 4.5 */
    assert_int_equal(psdrx_solve(&m, off, &pos), PSDRX_E_OFF_SENSOR);
    psdrx_model md = m;
    md.lens.k1 = -2.0; /* rmax = 0.408, g(rmax) * f = 4.35 mm: corner 6.36 mm not reachable */
    test_split(4.5, 4.5, 1.0, v);
    assert_int_equal(psdrx_solve(&md, v, &pos), PSDRX_E_UNDISTORT);
    psdrx_model mp = m;
    mp.plane = (psdrx_plane){{1, 0, 0, -500}};
    assert_int_equal(psdrx_model_check(&mp), PSDRX_OK);
    test_split(0.0, 1.0, 1.0, v);
    assert_int_equal(psdrx_solve(&mp, v, &pos), PSDRX_E_PARALLEL);
    test_split(-1.0, 1.0, 1.0, v);
    assert_int_equal(psdrx_solve(&mp, v, &pos), PSDRX_E_BEHIND);
    /* every status has a distinct name and a message */
    for (int s = 0; s < PSDRX_STATUS_COUNT; s++) {
        assert_non_null(psdrx_status_name((psdrx_status)s));
        assert_true(strlen(psdrx_status_message((psdrx_status)s)) > 1);
        for (int r = 0; r < s; r++)
            assert_string_not_equal(psdrx_status_name((psdrx_status)s),
                                    psdrx_status_name((psdrx_status)r));
    }
    assert_string_equal(psdrx_status_name((psdrx_status)999), "unknown");
}

static void test_model_check(void **state)
{
    (void)state;
    psdrx_model m = default_model();
    m.lens.f_mm = 0;
    assert_int_equal(psdrx_model_check(&m), PSDRX_E_PARAM);
    m = default_model();
    m.psd.lx_mm = -9;
    assert_int_equal(psdrx_model_check(&m), PSDRX_E_PARAM);
    m = default_model();
    m.elec.gain[2] = NAN;
    assert_int_equal(psdrx_model_check(&m), PSDRX_E_NONFINITE);
    m = default_model();
    m.elec.noise_floor[1] = -1;
    assert_int_equal(psdrx_model_check(&m), PSDRX_E_PARAM);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_impact_inverts_split), cmocka_unit_test(test_impact_errors),
        cmocka_unit_test(test_impact_ml),
        cmocka_unit_test(test_electrical),           cmocka_unit_test(test_distortion_roundtrip),
        cmocka_unit_test(test_undistort_limits),     cmocka_unit_test(test_plane_normalise),
        cmocka_unit_test(test_intersect),            cmocka_unit_test(test_solve_all_statuses),
        cmocka_unit_test(test_model_check),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
