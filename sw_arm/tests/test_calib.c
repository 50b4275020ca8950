/* Unit tests of the plane and electrical calibrations (bad-input statuses included). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "psdrx/core.h"

/* plane Z = 2000 mm square to the axis, template axes = receiver X/Y, origin on the axis */
static void make_template(const psdrx_lens *l, size_t n, double (*t)[2], double (*imp)[2])
{
    const double tpl[][2] = {{0, 0},       {300, 0},     {0, 300},    {-300, 0},
                             {0, -300},    {250, 250},   {-200, 150}, {120, -260}};
    for (size_t i = 0; i < n; i++) {
        t[i][0] = tpl[i][0];
        t[i][1] = tpl[i][1];
        double xu = l->cx_mm + l->f_mm * tpl[i][0] / 2000.0;
        double yu = l->cy_mm + l->f_mm * tpl[i][1] / 2000.0;
        assert_int_equal(psdrx_distort(l, xu, yu, &imp[i][0], &imp[i][1]), PSDRX_OK);
    }
}

static void test_plane_square(void **state)
{
    (void)state;
    psdrx_lens l = {16, 0.05, -0.03, -0.02, 0.003};
    double t[8][2], imp[8][2];
    make_template(&l, 8, t, imp);
    psdrx_plane_cal c;
    assert_int_equal(psdrx_calibrate_plane(&l, 8, (const double (*)[2])t,
                                           (const double (*)[2])imp, &c),
                     PSDRX_OK);
    assert_true(fabs(c.plane[0]) < 1e-12 && fabs(c.plane[1]) < 1e-12);
    assert_true(fabs(c.plane[2] - 1.0) < 1e-12 && fabs(c.plane[3] + 2000.0) < 1e-8);
    assert_true(fabs(c.t[2] - 2000.0) < 1e-8 && fabs(c.t[0]) < 1e-8);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            assert_true(fabs(c.R[i][j] - (i == j)) < 1e-12);
    assert_true(c.rms_residual_mm < 1e-9 && c.rms_reproj_mm < 1e-12);
}

static void test_plane_residual_grows_with_noise(void **state)
{
    (void)state;
    psdrx_lens l = {16, 0, 0, 0, 0};
    double t[8][2], imp[8][2];
    make_template(&l, 8, t, imp);
    imp[3][0] += 0.01; /* 10 um error on one spot: ~1.25 mm at 2 m */
    psdrx_plane_cal c;
    assert_int_equal(psdrx_calibrate_plane(&l, 8, (const double (*)[2])t,
                                           (const double (*)[2])imp, &c),
                     PSDRX_OK);
    assert_true(c.rms_residual_mm > 0.05 && c.rms_residual_mm < 2.0);
    assert_true(c.max_residual_mm >= c.rms_residual_mm);
}

static void test_plane_bad_inputs(void **state)
{
    (void)state;
    psdrx_lens l = {16, 0, 0, 0, 0};
    double t[8][2], imp[8][2];
    psdrx_plane_cal c;
    make_template(&l, 8, t, imp);
    assert_int_equal(psdrx_calibrate_plane(&l, 4, (const double (*)[2])t,
                                           (const double (*)[2])imp, &c),
                     PSDRX_E_TOO_FEW);
    double ct[5][2] = {{0, 0}, {1, 1}, {2, 2}, {3, 3}, {4, 4}}, ci[5][2];
    for (int i = 0; i < 5; i++) {
        ci[i][0] = ct[i][0] * 0.01;
        ci[i][1] = ct[i][1] * 0.01;
    }
    assert_int_equal(psdrx_calibrate_plane(&l, 5, (const double (*)[2])ct,
                                           (const double (*)[2])ci, &c),
                     PSDRX_E_DEGENERATE);
    imp[2][1] = NAN;
    assert_int_equal(psdrx_calibrate_plane(&l, 8, (const double (*)[2])t,
                                           (const double (*)[2])imp, &c),
                     PSDRX_E_NONFINITE);
    make_template(&l, 8, t, imp);
    psdrx_lens bad = {0, 0, 0, 0, 0};
    assert_int_equal(psdrx_calibrate_plane(&bad, 8, (const double (*)[2])t,
                                           (const double (*)[2])imp, &c),
                     PSDRX_E_PARAM);
    /* a spot the distortion model cannot reach */
    psdrx_lens strong = {16, 0, 0, -2.0, 0};
    imp[1][0] = 6.0;
    assert_int_equal(psdrx_calibrate_plane(&strong, 8, (const double (*)[2])t,
                                           (const double (*)[2])imp, &c),
                     PSDRX_E_UNDISTORT);
}

static void test_electrical_modes(void **state)
{
    (void)state;
    double dark[4][4] = {{10, 20, 30, 40}, {12, 22, 32, 42}, {10, 20, 30, 40}, {12, 22, 32, 42}};
    double flat[4][4] = {{111, 221, 131, 91}, {111, 221, 131, 91}, {111, 221, 131, 91},
                         {111, 221, 131, 91}};
    psdrx_electrical e;
    double nv[4];
    assert_int_equal(psdrx_electrical_from_captures(4, (const double (*)[4])dark, 4,
                                                    (const double (*)[4])flat,
                                                    PSDRX_CAPTURE_LINEAR, &e, nv),
                     PSDRX_OK);
    /* F = 100, 200, 100, 50 -> mean 112.5 */
    assert_true(fabs(e.offset[0] - 11) < 1e-12 && fabs(e.gain[1] - 112.5 / 200) < 1e-12);
    assert_true(fabs(nv[0] - 1.0) < 1e-12);
    double cal[4];
    double raw[4] = {111, 221, 131, 91};
    assert_int_equal(psdrx_electrical_apply(&e, raw, cal), PSDRX_OK);
    for (int i = 0; i < 4; i++)
        assert_true(fabs(cal[i] - 112.5) < 1e-9);
    /* RMS mode: dark RMS 3, flat RMS 5 -> F = 4 on every channel, gain 1 */
    double dr[2][4] = {{3, 3, 3, 3}, {3, 3, 3, 3}}, fr[2][4] = {{5, 5, 5, 5}, {5, 5, 5, 5}};
    assert_int_equal(psdrx_electrical_from_captures(2, (const double (*)[4])dr, 2,
                                                    (const double (*)[4])fr, PSDRX_CAPTURE_RMS,
                                                    &e, NULL),
                     PSDRX_OK);
    assert_true(fabs(e.noise_floor[2] - 3) < 1e-12 && fabs(e.gain[0] - 1) < 1e-12);
    assert_true(e.offset[3] == 0.0);
    /* failures: too few, no signal above dark, non-finite, bad mode */
    assert_int_equal(psdrx_electrical_from_captures(1, (const double (*)[4])dark, 4,
                                                    (const double (*)[4])flat,
                                                    PSDRX_CAPTURE_LINEAR, &e, NULL),
                     PSDRX_E_TOO_FEW);
    assert_int_equal(psdrx_electrical_from_captures(4, (const double (*)[4])dark, 4,
                                                    (const double (*)[4])dark,
                                                    PSDRX_CAPTURE_ADC, &e, NULL),
                     PSDRX_E_SUM);
    flat[1][2] = INFINITY;
    assert_int_equal(psdrx_electrical_from_captures(4, (const double (*)[4])dark, 4,
                                                    (const double (*)[4])flat,
                                                    PSDRX_CAPTURE_LINEAR, &e, NULL),
                     PSDRX_E_NONFINITE);
    assert_int_equal(psdrx_electrical_from_captures(4, (const double (*)[4])dark, 4,
                                                    (const double (*)[4])dark,
                                                    (psdrx_capture_mode)7, &e, NULL),
                     PSDRX_E_PARAM);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plane_square),
        cmocka_unit_test(test_plane_residual_grows_with_noise),
        cmocka_unit_test(test_plane_bad_inputs),
        cmocka_unit_test(test_electrical_modes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
