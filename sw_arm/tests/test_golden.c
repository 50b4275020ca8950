/* Golden-vector test: every output of the C library against the numpy reference
 * (vectors written by python -m psdrx.golden into the directory given as argv[1]).
 * Tolerance: |c - ref| <= 1e-9 |ref| + ABS_FLOOR; the first differing index is printed. */
#include <yyjson.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "test_util.h"

#include "psdrx/config.h"
#include "psdrx/core.h"
#include "psdrx/motion.h"
#include "psdrx/run.h"

#define REL 1e-9
#define ABS_FLOOR 1e-12

static const char *g_dir;

static yyjson_doc *load(const char *name)
{
    char p[4096];
    snprintf(p, sizeof p, "%s/%s", g_dir, name);
    return test_load_json(p);
}

static double num(yyjson_val *o, const char *k)
{
    yyjson_val *v = yyjson_obj_get(o, k);
    if (!yyjson_is_num(v))
        fail_msg("golden file: key %s missing", k);
    return yyjson_get_num(v);
}

static int near(double c, double ref, double abs_floor)
{
    return fabs(c - ref) <= REL * fabs(ref) + abs_floor;
}

static void check(const char *what, const char *cname, size_t idx, double c, double ref,
                  double abs_floor)
{
    if (!near(c, ref, abs_floor))
        fail_msg("%s case %s: first difference at index %zu: C %.17g vs numpy %.17g "
                 "(rel %.3g)",
                 what, cname, idx, c, ref, fabs(c - ref) / fmax(fabs(ref), 1e-300));
}

static void test_solve(void **state)
{
    (void)state;
    yyjson_doc *doc = load("solve.json");
    yyjson_val *root = yyjson_doc_get_root(doc);
    yyjson_val *cases = yyjson_obj_get(root, "cases");
    size_t ci, total = 0;
    yyjson_val *cs;
    ARR_FOREACH(cases, ci, cs) {
        (void)ci;
        const char *name = yyjson_get_str(yyjson_obj_get(cs, "name"));
        char *txt = yyjson_val_write(yyjson_obj_get(cs, "config"), 0, NULL);
        psdrx_config cfg;
        char err[512];
        if (psdrx_config_parse(txt, name, &cfg, err, sizeof err))
            fail_msg("config: %s", err);
        free(txt);
        size_t i;
        yyjson_val *r;
        /* gold_motion: consecutive periods with "dt", corrected as psdrx solve does */
        psdrx_motion mo;
        psdrx_motion_init(&mo);
        double period = psdrx_gold_period_s(cfg.run.gold_n, PSDRX_GOLD_SPH);
        ARR_FOREACH(yyjson_obj_get(cs, "records"), i, r) {
            const char *want = yyjson_get_str(yyjson_obj_get(r, "status"));
            yyjson_val *dtv = yyjson_obj_get(r, "dt"), *up = yyjson_obj_get(r, "upstream");
            double t = yyjson_get_num(yyjson_obj_get(r, "t"));
            long long agent = yyjson_get_sint(yyjson_obj_get(r, "agent"));
            psdrx_position p;
            if (up) { /* a not_detected line: forgets the agent's previous period */
                psdrx_motion_correct(&mo, agent, t, period, 0.0, 0, &p);
                assert_string_equal(yyjson_get_str(up), want);
                total++;
                continue;
            }
            double v[4];
            for (int k = 0; k < 4; k++)
                v[k] = yyjson_get_num(yyjson_arr_get(yyjson_obj_get(r, "v"), (size_t)k));
            psdrx_status st = psdrx_solve(&cfg.model, v, &p);
            if (dtv)
                psdrx_motion_correct(&mo, agent, t, period, yyjson_get_num(dtv), st == PSDRX_OK,
                                     &p);
            if (strcmp(psdrx_status_name(st), want) != 0)
                fail_msg("solve case %s: first difference at record %zu: status %s vs numpy %s",
                         name, i, psdrx_status_name(st), want);
            if (st == PSDRX_OK) {
                yyjson_val *imp = yyjson_obj_get(r, "impact"), *meas = yyjson_obj_get(r, "meas");
                check("solve.x", name, i, p.x, num(r, "x"), ABS_FLOOR);
                check("solve.y", name, i, p.y, num(r, "y"), ABS_FLOOR);
                check("solve.z", name, i, p.z, num(r, "z"), ABS_FLOOR);
                check("solve.theta_x", name, i, p.theta_x, num(r, "theta_x"), ABS_FLOOR);
                check("solve.theta_y", name, i, p.theta_y, num(r, "theta_y"), ABS_FLOOR);
                check("solve.impact_x", name, i, p.impact_x,
                      yyjson_get_num(yyjson_arr_get(imp, 0)), ABS_FLOOR);
                check("solve.impact_y", name, i, p.impact_y,
                      yyjson_get_num(yyjson_arr_get(imp, 1)), ABS_FLOOR);
                check("solve.meas_x", name, i, p.meas_x,
                      yyjson_get_num(yyjson_arr_get(meas, 0)), ABS_FLOOR);
                check("solve.meas_y", name, i, p.meas_y,
                      yyjson_get_num(yyjson_arr_get(meas, 1)), ABS_FLOOR);
            }
            total++;
        }
    }
    assert_true(total >= 100);
    yyjson_doc_free(doc);
}

static void test_plane(void **state)
{
    (void)state;
    yyjson_doc *doc = load("plane.json");
    yyjson_val *root = yyjson_doc_get_root(doc);
    size_t ci;
    yyjson_val *cs;
    ARR_FOREACH(yyjson_obj_get(root, "cases"), ci, cs) {
        (void)ci;
        const char *name = yyjson_get_str(yyjson_obj_get(cs, "name"));
        yyjson_val *L = yyjson_obj_get(cs, "lens");
        psdrx_lens lens = {num(L, "f_mm"), num(L, "cx_mm"), num(L, "cy_mm"), num(L, "k1"),
                           num(L, "k2")};
        yyjson_val *T = yyjson_obj_get(cs, "template"), *I = yyjson_obj_get(cs, "impact");
        size_t n = yyjson_arr_size(T);
        double (*t)[2] = calloc(n, sizeof *t), (*im)[2] = calloc(n, sizeof *im);
        for (size_t i = 0; i < n; i++)
            for (int k = 0; k < 2; k++) {
                t[i][k] = yyjson_get_num(yyjson_arr_get(yyjson_arr_get(T, i), (size_t)k));
                im[i][k] = yyjson_get_num(yyjson_arr_get(yyjson_arr_get(I, i), (size_t)k));
            }
        psdrx_plane_cal cal;
        psdrx_status st = psdrx_calibrate_plane(&lens, n, (const double (*)[2])t,
                                                (const double (*)[2])im, &cal);
        free(t);
        free(im);
        if (st != PSDRX_OK)
            fail_msg("plane case %s: status %s", name, psdrx_status_name(st));
        yyjson_val *pl = yyjson_obj_get(cs, "plane");
        for (size_t k = 0; k < 4; k++)
            check("plane.abcd", name, k, cal.plane[k], yyjson_get_num(yyjson_arr_get(pl, k)),
                  1e-12 * fabs(cal.plane[3]) + ABS_FLOOR);
        yyjson_val *R = yyjson_obj_get(cs, "R"), *H = yyjson_obj_get(cs, "H");
        for (size_t k = 0; k < 9; k++) {
            check("plane.R", name, k, cal.R[k / 3][k % 3],
                  yyjson_get_num(yyjson_arr_get(yyjson_arr_get(R, k / 3), k % 3)), 1e-11);
            double href = yyjson_get_num(yyjson_arr_get(yyjson_arr_get(H, k / 3), k % 3));
            check("plane.H", name, k, cal.H[k / 3][k % 3], href, 1e-11);
        }
        yyjson_val *tv = yyjson_obj_get(cs, "t");
        for (size_t k = 0; k < 3; k++)
            check("plane.t", name, k, cal.t[k], yyjson_get_num(yyjson_arr_get(tv, k)), 1e-9);
        /* residuals: exact-data cases are ~1e-12 mm (rounding), compare with a 1e-9 mm floor */
        check("plane.rms_residual_mm", name, 0, cal.rms_residual_mm, num(cs, "rms_residual_mm"),
              1e-9);
        check("plane.rms_reproj_mm", name, 0, cal.rms_reproj_mm, num(cs, "rms_reproj_mm"), 1e-9);
        /* plane uncertainty: a residual-scaled covariance, 1e-6 relative */
        check("plane.sigma_centre_mm", name, 0, cal.sigma_centre_mm, num(cs, "sigma_centre_mm"),
              1e-6 * num(cs, "sigma_centre_mm") + 1e-12);
        check("plane.sigma_edge_mm", name, 0, cal.sigma_edge_mm, num(cs, "sigma_edge_mm"),
              1e-6 * num(cs, "sigma_edge_mm") + 1e-12);
    }
    yyjson_doc_free(doc);
}

static void test_electrical(void **state)
{
    (void)state;
    yyjson_doc *doc = load("electrical.json");
    yyjson_val *root = yyjson_doc_get_root(doc);
    size_t ci;
    yyjson_val *cs;
    ARR_FOREACH(yyjson_obj_get(root, "cases"), ci, cs) {
        (void)ci;
        yyjson_val *D = yyjson_obj_get(cs, "dark"), *F = yyjson_obj_get(cs, "flat");
        size_t nd = yyjson_arr_size(D), nf = yyjson_arr_size(F);
        double (*d)[4] = calloc(nd, sizeof *d), (*f)[4] = calloc(nf, sizeof *f);
        for (size_t i = 0; i < nd; i++)
            for (size_t k = 0; k < 4; k++)
                d[i][k] = yyjson_get_num(yyjson_arr_get(yyjson_arr_get(D, i), k));
        for (size_t i = 0; i < nf; i++)
            for (size_t k = 0; k < 4; k++)
                f[i][k] = yyjson_get_num(yyjson_arr_get(yyjson_arr_get(F, i), k));
        psdrx_electrical el;
        double nv[4];
        assert_int_equal(psdrx_electrical_from_captures(nd, (const double (*)[4])d, nf,
                                                        (const double (*)[4])f,
                                                        PSDRX_CAPTURE_ADC, &el, nv),
                         PSDRX_OK);
        free(d);
        free(f);
        char cname[24];
        snprintf(cname, sizeof cname, "%zu", ci);
        for (size_t k = 0; k < 4; k++) {
            check("electrical.gain", cname, k, el.gain[k],
                  yyjson_get_num(yyjson_arr_get(yyjson_obj_get(cs, "gain"), k)), ABS_FLOOR);
            check("electrical.offset", cname, k, el.offset[k],
                  yyjson_get_num(yyjson_arr_get(yyjson_obj_get(cs, "offset"), k)), 1e-12);
            check("electrical.noise_var", cname, k, nv[k],
                  yyjson_get_num(yyjson_arr_get(yyjson_obj_get(cs, "noise_var"), k)), 1e-12);
        }
    }
    yyjson_doc_free(doc);
}

/* the Gold grid tracking loop: every target equal to psdrx.calib.GridTracker's */
static void test_grid(void **state)
{
    (void)state;
    yyjson_doc *doc = load("grid.json");
    yyjson_val *root = yyjson_doc_get_root(doc);
    size_t ci, si;
    yyjson_val *cs, *st;
    ARR_FOREACH(yyjson_obj_get(root, "cases"), ci, cs) {
        psdrx_grid g;
        psdrx_grid_init(&g, (unsigned)yyjson_get_uint(yyjson_obj_get(cs, "sph")));
        unsigned n_chips = (unsigned)yyjson_get_uint(yyjson_obj_get(cs, "n_chips"));
        ARR_FOREACH(yyjson_obj_get(cs, "steps"), si, st) {
            long long f[7];
            for (size_t k = 0; k < 7; k++)
                f[k] = yyjson_get_sint(yyjson_arr_get(st, k));
            int t = psdrx_grid_update(&g, (unsigned long long)f[0], (unsigned long long)f[1],
                                      (unsigned)f[2], n_chips, (uint32_t)f[3], (uint32_t)f[4],
                                      (int)f[5]);
            if (t != f[6])
                fail_msg("grid case %zu step %zu: target %d, expected %lld", ci, si, t, f[6]);
        }
    }
    yyjson_doc_free(doc);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: test_golden DIR (vectors from python -m psdrx.golden)\n");
        return 2;
    }
    g_dir = argv[1];
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_solve), cmocka_unit_test(test_plane),
                                       cmocka_unit_test(test_electrical),
                                       cmocka_unit_test(test_grid)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
