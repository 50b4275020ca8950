/* Golden-vector test: every output of the C library against the numpy reference
 * (vectors written by tests/gen_vectors.py into the directory given as argv[1]).
 * Tolerance: |c - ref| <= 1e-9 |ref| + ABS_FLOOR; the first differing index is printed. */
#include <jansson.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "psdrx/config.h"
#include "psdrx/core.h"

#define REL 1e-9
#define ABS_FLOOR 1e-12

static const char *g_dir;

static json_t *load(const char *name)
{
    char p[4096];
    snprintf(p, sizeof p, "%s/%s", g_dir, name);
    json_error_t je;
    json_t *r = json_load_file(p, 0, &je);
    if (!r)
        fail_msg("cannot load %s: %s", p, je.text);
    return r;
}

static double num(json_t *o, const char *k)
{
    json_t *v = json_object_get(o, k);
    if (!json_is_number(v))
        fail_msg("golden file: key %s missing", k);
    return json_number_value(v);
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
    json_t *root = load("solve.json");
    json_t *cases = json_object_get(root, "cases");
    size_t ci, total = 0;
    json_t *cs;
    json_array_foreach(cases, ci, cs)
    {
        const char *name = json_string_value(json_object_get(cs, "name"));
        char *txt = json_dumps(json_object_get(cs, "config"), 0);
        psdrx_config cfg;
        char err[512];
        if (psdrx_config_parse(txt, name, &cfg, err, sizeof err))
            fail_msg("config: %s", err);
        free(txt);
        size_t i;
        json_t *r;
        json_array_foreach(json_object_get(cs, "records"), i, r)
        {
            double v[4];
            for (int k = 0; k < 4; k++)
                v[k] = json_number_value(json_array_get(json_object_get(r, "v"), (size_t)k));
            psdrx_position p;
            psdrx_status st = psdrx_solve(&cfg.model, v, &p);
            const char *want = json_string_value(json_object_get(r, "status"));
            if (strcmp(psdrx_status_name(st), want) != 0)
                fail_msg("solve case %s: first difference at record %zu: status %s vs numpy %s",
                         name, i, psdrx_status_name(st), want);
            if (st == PSDRX_OK) {
                json_t *imp = json_object_get(r, "impact"), *meas = json_object_get(r, "meas");
                check("solve.x", name, i, p.x, num(r, "x"), ABS_FLOOR);
                check("solve.y", name, i, p.y, num(r, "y"), ABS_FLOOR);
                check("solve.z", name, i, p.z, num(r, "z"), ABS_FLOOR);
                check("solve.theta_x", name, i, p.theta_x, num(r, "theta_x"), ABS_FLOOR);
                check("solve.theta_y", name, i, p.theta_y, num(r, "theta_y"), ABS_FLOOR);
                check("solve.impact_x", name, i, p.impact_x,
                      json_number_value(json_array_get(imp, 0)), ABS_FLOOR);
                check("solve.impact_y", name, i, p.impact_y,
                      json_number_value(json_array_get(imp, 1)), ABS_FLOOR);
                check("solve.meas_x", name, i, p.meas_x,
                      json_number_value(json_array_get(meas, 0)), ABS_FLOOR);
                check("solve.meas_y", name, i, p.meas_y,
                      json_number_value(json_array_get(meas, 1)), ABS_FLOOR);
            }
            total++;
        }
    }
    assert_true(total >= 100);
    json_decref(root);
}

static void test_plane(void **state)
{
    (void)state;
    json_t *root = load("plane.json");
    size_t ci;
    json_t *cs;
    json_array_foreach(json_object_get(root, "cases"), ci, cs)
    {
        const char *name = json_string_value(json_object_get(cs, "name"));
        json_t *L = json_object_get(cs, "lens");
        psdrx_lens lens = {num(L, "f_mm"), num(L, "cx_mm"), num(L, "cy_mm"), num(L, "k1"),
                           num(L, "k2")};
        json_t *T = json_object_get(cs, "template"), *I = json_object_get(cs, "impact");
        size_t n = json_array_size(T);
        double (*t)[2] = calloc(n, sizeof *t), (*im)[2] = calloc(n, sizeof *im);
        for (size_t i = 0; i < n; i++)
            for (int k = 0; k < 2; k++) {
                t[i][k] = json_number_value(json_array_get(json_array_get(T, i), (size_t)k));
                im[i][k] = json_number_value(json_array_get(json_array_get(I, i), (size_t)k));
            }
        psdrx_plane_cal cal;
        psdrx_status st = psdrx_calibrate_plane(&lens, n, (const double (*)[2])t,
                                                (const double (*)[2])im, &cal);
        free(t);
        free(im);
        if (st != PSDRX_OK)
            fail_msg("plane case %s: status %s", name, psdrx_status_name(st));
        json_t *pl = json_object_get(cs, "plane");
        for (size_t k = 0; k < 4; k++)
            check("plane.abcd", name, k, cal.plane[k], json_number_value(json_array_get(pl, k)),
                  1e-12 * fabs(cal.plane[3]) + ABS_FLOOR);
        json_t *R = json_object_get(cs, "R"), *H = json_object_get(cs, "H");
        for (size_t k = 0; k < 9; k++) {
            check("plane.R", name, k, cal.R[k / 3][k % 3],
                  json_number_value(json_array_get(json_array_get(R, k / 3), k % 3)), 1e-11);
            double href = json_number_value(json_array_get(json_array_get(H, k / 3), k % 3));
            check("plane.H", name, k, cal.H[k / 3][k % 3], href, 1e-11);
        }
        json_t *tv = json_object_get(cs, "t");
        for (size_t k = 0; k < 3; k++)
            check("plane.t", name, k, cal.t[k], json_number_value(json_array_get(tv, k)), 1e-9);
        /* residuals: exact-data cases are ~1e-12 mm (rounding), compare with a 1e-9 mm floor */
        check("plane.rms_residual_mm", name, 0, cal.rms_residual_mm, num(cs, "rms_residual_mm"),
              1e-9);
        check("plane.rms_reproj_mm", name, 0, cal.rms_reproj_mm, num(cs, "rms_reproj_mm"), 1e-9);
    }
    json_decref(root);
}

static void test_electrical(void **state)
{
    (void)state;
    json_t *root = load("electrical.json");
    size_t ci;
    json_t *cs;
    json_array_foreach(json_object_get(root, "cases"), ci, cs)
    {
        json_t *D = json_object_get(cs, "dark"), *F = json_object_get(cs, "flat");
        size_t nd = json_array_size(D), nf = json_array_size(F);
        double (*d)[4] = calloc(nd, sizeof *d), (*f)[4] = calloc(nf, sizeof *f);
        for (size_t i = 0; i < nd; i++)
            for (size_t k = 0; k < 4; k++)
                d[i][k] = json_number_value(json_array_get(json_array_get(D, i), k));
        for (size_t i = 0; i < nf; i++)
            for (size_t k = 0; k < 4; k++)
                f[i][k] = json_number_value(json_array_get(json_array_get(F, i), k));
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
                  json_number_value(json_array_get(json_object_get(cs, "gain"), k)), ABS_FLOOR);
            check("electrical.offset", cname, k, el.offset[k],
                  json_number_value(json_array_get(json_object_get(cs, "offset"), k)), 1e-12);
            check("electrical.noise_var", cname, k, nv[k],
                  json_number_value(json_array_get(json_object_get(cs, "noise_var"), k)), 1e-12);
        }
    }
    json_decref(root);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: test_golden DIR (vectors from sw_arm/tests/gen_vectors.py)\n");
        return 2;
    }
    g_dir = argv[1];
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_solve), cmocka_unit_test(test_plane),
                                       cmocka_unit_test(test_electrical)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
