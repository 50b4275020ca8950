/* PCPA golden-vector and CLI tests: every output of src/pcpa.c and cli/cmd_pcpa.c against the
 * numpy reference (vectors from `python -m psdrx.pcpa.vectors DIR`, DIR = argv[1]).
 * Tolerance: |c - ref| <= 1e-9 |ref| + 1e-9 (angles in deg, positions in m); statuses, grid
 * indices and inlier sets exactly. The first differing index is printed. */
#include <yyjson.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cmocka.h>

#include "test_util.h"

#include "cli.h"
#include "psdrx/pcpa.h"

#define REL 1e-9
#define ABS 1e-9

static const char *g_dir;
static yyjson_doc *g_doc;
static yyjson_val *g_root;

static void path_of(char *buf, size_t n, const char *name)
{
    snprintf(buf, n, "%s/%s", g_dir, name);
}

static int group_setup(void **state)
{
    (void)state;
    char p[4096];
    path_of(p, sizeof p, "pcpa.json");
    yyjson_read_err je;
    g_doc = yyjson_read_file(p, 0, NULL, &je);
    if (!g_doc) {
        fprintf(stderr, "cannot load %s: %s (generate with python -m psdrx.pcpa.vectors)\n", p,
                je.msg);
        return -1;
    }
    g_root = yyjson_doc_get_root(g_doc);
    return 0;
}

static int group_teardown(void **state)
{
    (void)state;
    yyjson_doc_free(g_doc);
    return 0;
}

static double num(yyjson_val *o, const char *k)
{
    yyjson_val *v = yyjson_obj_get(o, k);
    if (!yyjson_is_num(v))
        fail_msg("golden: key %s is not a number", k);
    return yyjson_get_num(v);
}

static void vec(yyjson_val *a, double *out, size_t n)
{
    if (yyjson_arr_size(a) != n)
        fail_msg("golden: array of %zu, expected %zu", yyjson_arr_size(a), n);
    for (size_t i = 0; i < n; i++)
        out[i] = yyjson_get_num(yyjson_arr_get(a, i));
}

static void check(const char *what, size_t idx, double c, double ref)
{
    if (!(fabs(c - ref) <= REL * fabs(ref) + ABS))
        fail_msg("%s: first difference at index %zu: C %.17g vs numpy %.17g", what, idx, c, ref);
}

/* a golden number, or null for a value beyond the double range (numpy inf): C's must not be
 * finite either */
static void check_key(const char *what, size_t idx, double c, yyjson_val *o, const char *k)
{
    if (yyjson_is_null(yyjson_obj_get(o, k))) {
        if (isfinite(c))
            fail_msg("%s: index %zu: C %.17g, numpy not finite", what, idx, c);
        return;
    }
    check(what, idx, c, num(o, k));
}

static void check_angle(const char *what, size_t idx, double c, double ref)
{
    double d = psdrx_pcpa_wrap_deg(c - ref);
    if (!(fabs(d) <= ABS + REL * fabs(ref)))
        fail_msg("%s: first difference at index %zu: C %.17g vs numpy %.17g deg", what, idx, c,
                 ref);
}

static void check_status(const char *what, size_t idx, psdrx_pcpa_status st, yyjson_val *o)
{
    const char *ref = yyjson_get_str(yyjson_obj_get(o, "status"));
    if (!ref || strcmp(ref, psdrx_pcpa_status_name(st)))
        fail_msg("%s: first difference at index %zu: status C %s vs numpy %s", what, idx,
                 psdrx_pcpa_status_name(st), ref ? ref : "?");
}

/* ---------------------------------------------------------------- estimators */
static void test_fd(void **state)
{
    (void)state;
    size_t i;
    yyjson_val *c;
    ARR_FOREACH(yyjson_obj_get(g_root, "fd"), i, c) {
        double psi[16];
        vec(yyjson_obj_get(c, "psi"), psi, 16);
        psdrx_pcpa_fd_result r;
        psdrx_pcpa_status st = psdrx_pcpa_bearing_fd(16, psi, &r);
        check_status("fd status", i, st, c);
        if (st != PSDRX_PCPA_OK)
            continue;
        check_angle("fd bearing_deg", i, r.bearing_deg, num(c, "bearing_deg"));
        check_key("fd s1_re", i, r.s1_re, c, "s1_re");
        check_key("fd s1_im", i, r.s1_im, c, "s1_im");
        check("fd quality", i, r.quality, num(c, "quality"));
    }
    assert_true(i > 50);
}

static void load_cal(psdrx_pcpa_cal *cal)
{
    yyjson_val *rj = yyjson_obj_get(yyjson_obj_get(g_root, "ls"), "R");
    size_t n = yyjson_arr_size(rj), m = yyjson_arr_size(yyjson_arr_get(rj, 0));
    double *r = malloc(n * m * sizeof(double));
    assert_non_null(r);
    for (size_t k = 0; k < n; k++)
        vec(yyjson_arr_get(rj, k), r + k * m, m);
    assert_int_equal(psdrx_pcpa_cal_init(cal, n, m, r), PSDRX_PCPA_OK);
    free(r);
}

/* the calibrated FD (table and estimates) against estimators.bearing_fd(psi, cal) */
static void test_fd_cal(void **state)
{
    (void)state;
    psdrx_pcpa_cal cal;
    load_cal(&cal);
    assert_true(cal.fd_ok);
    size_t i;
    yyjson_val *c;
    ARR_FOREACH(yyjson_obj_get(g_root, "fd_corr"), i, c)
        check("fd_corr", i, cal.fd_corr[i], yyjson_get_num(c));
    assert_int_equal(i, cal.m);
    ARR_FOREACH(yyjson_obj_get(g_root, "fd_cal"), i, c) {
        double psi[16];
        vec(yyjson_obj_get(c, "psi"), psi, 16);
        psdrx_pcpa_fd_result r;
        psdrx_pcpa_status st = psdrx_pcpa_bearing_fd_cal(&cal, psi, &r);
        check_status("fd_cal status", i, st, c);
        if (st != PSDRX_PCPA_OK)
            continue;
        check_angle("fd_cal bearing_deg", i, r.bearing_deg, num(c, "bearing_deg"));
        check_key("fd_cal s1_re", i, r.s1_re, c, "s1_re");
        check_key("fd_cal s1_im", i, r.s1_im, c, "s1_im");
        check("fd_cal quality", i, r.quality, num(c, "quality"));
    }
    assert_true(i > 50);
    /* the plain FD with precomputed twiddles equals the convenience form */
    psdrx_pcpa_fd_tw tw;
    assert_int_equal(psdrx_pcpa_fd_tw_init(&tw, 16), PSDRX_PCPA_OK);
    assert_int_equal(psdrx_pcpa_fd_tw_init(&tw, 2), PSDRX_PCPA_E_INPUT);
    psdrx_pcpa_fd_tw_init(&tw, 16);
    ARR_FOREACH(yyjson_obj_get(g_root, "fd"), i, c) {
        double psi[16];
        vec(yyjson_obj_get(c, "psi"), psi, 16);
        psdrx_pcpa_fd_result a, b;
        psdrx_pcpa_status sa = psdrx_pcpa_bearing_fd_tw(&tw, psi, &a);
        assert_int_equal(sa, psdrx_pcpa_bearing_fd(16, psi, &b));
        if (sa == PSDRX_PCPA_OK)
            check_angle("fd_tw bearing_deg", i, a.bearing_deg, b.bearing_deg);
    }
    /* a calibration whose columns' FD angles do not go round: LS only */
    double r[16 * 8];
    for (size_t k = 0; k < 16 * 8; k++)
        r[k] = 1.0 + 0.01 * (double)((k * 7919) % 13);
    psdrx_pcpa_cal bad;
    assert_int_equal(psdrx_pcpa_cal_init(&bad, 16, 8, r), PSDRX_PCPA_OK);
    assert_false(bad.fd_ok);
    psdrx_pcpa_fd_result f;
    assert_int_equal(psdrx_pcpa_bearing_fd_cal(&bad, r, &f), PSDRX_PCPA_E_INPUT);
    psdrx_pcpa_cal_free(&bad);
    psdrx_pcpa_cal_free(&cal);
}

static void test_ls(void **state)
{
    (void)state;
    psdrx_pcpa_cal cal;
    load_cal(&cal);
    size_t i;
    yyjson_val *c;
    ARR_FOREACH(yyjson_obj_get(yyjson_obj_get(g_root, "ls"), "cases"), i, c) {
        double psi[16];
        vec(yyjson_obj_get(c, "psi"), psi, 16);
        psdrx_pcpa_ls_result r;
        psdrx_pcpa_status st = psdrx_pcpa_bearing_ls(&cal, psi, &r);
        check_status("ls status", i, st, c);
        if (st != PSDRX_PCPA_OK)
            continue;
        if ((double)r.m0 != num(c, "m0"))
            fail_msg("ls m0: first difference at index %zu: C %zu vs numpy %g", i, r.m0,
                     num(c, "m0"));
        check_angle("ls bearing_deg", i, r.bearing_deg, num(c, "bearing_deg"));
        check_key("ls lambda", i, r.lambda, c, "lambda");
        check("ls residual", i, r.residual, num(c, "residual"));
    }
    assert_true(i > 50);
    psdrx_pcpa_cal_free(&cal);
}

static void test_calibration_builder(void **state)
{
    (void)state;
    size_t i;
    yyjson_val *c;
    ARR_FOREACH(yyjson_obj_get(g_root, "calib"), i, c) {
        size_t n = (size_t)num(c, "n"), m = (size_t)num(c, "m");
        yyjson_val *bj = yyjson_obj_get(c, "bearings"), *vj = yyjson_obj_get(c, "vectors");
        size_t j = yyjson_arr_size(bj);
        double *b = malloc(j * sizeof(double)), *v = malloc(j * n * sizeof(double));
        double *r = malloc(n * m * sizeof(double));
        assert_true(b && v && r);
        vec(bj, b, j);
        for (size_t k = 0; k < j; k++)
            vec(yyjson_arr_get(vj, k), v + k * n, n);
        double gap = 0.0;
        psdrx_pcpa_status st =
            psdrx_pcpa_build_calibration(n, j, b, v, m, num(c, "max_gap_deg"), r, &gap);
        check_status(yyjson_get_str(yyjson_obj_get(c, "name")), i, st, c);
        if (st == PSDRX_PCPA_OK) {
            yyjson_val *rj = yyjson_obj_get(c, "R");
            for (size_t a = 0; a < n; a++)
                for (size_t q = 0; q < m; q++)
                    check("calibration R (row*m + col)", a * m + q, r[a * m + q],
                          yyjson_get_num(yyjson_arr_get(yyjson_arr_get(rj, a), q)));
        }
        free(b);
        free(v);
        free(r);
    }
    assert_int_equal(i, 7);
}

/* ---------------------------------------------------------------- locate */
static void run_locate_cases(const char *key, int ransac)
{
    size_t i;
    yyjson_val *c;
    ARR_FOREACH(yyjson_obj_get(g_root, key), i, c) {
        double bx[PSDRX_PCPA_MAX_BEACONS], by[PSDRX_PCPA_MAX_BEACONS], be[PSDRX_PCPA_MAX_BEACONS];
        size_t k = yyjson_arr_size(yyjson_obj_get(c, "bx"));
        vec(yyjson_obj_get(c, "bx"), bx, k);
        vec(yyjson_obj_get(c, "by"), by, k);
        vec(yyjson_obj_get(c, "bearings"), be, k);
        psdrx_pcpa_pose p;
        unsigned char inl[PSDRX_PCPA_MAX_BEACONS];
        psdrx_pcpa_status st =
            ransac ? psdrx_pcpa_locate_ransac(k, bx, by, be, num(c, "inlier_deg"), &p, inl)
                   : psdrx_pcpa_locate(k, bx, by, be, &p);
        check_status(key, i, st, c);
        if (st != PSDRX_PCPA_OK)
            continue;
        check("x", i, p.x, num(c, "x"));
        check("y", i, p.y, num(c, "y"));
        check_angle("heading_deg", i, p.heading_deg, num(c, "heading_deg"));
        check("rms_deg", i, p.rms_deg, num(c, "rms_deg"));
        if (ransac) {
            yyjson_val *ij = yyjson_obj_get(c, "inliers");
            for (size_t q = 0; q < k; q++)
                if ((int)inl[q] != (int)yyjson_is_true(yyjson_arr_get(ij, q)))
                    fail_msg("ransac inliers: case %zu differs at beacon %zu", i, q);
        }
    }
    assert_true(i >= 40);
}

static void test_locate(void **state)
{
    (void)state;
    run_locate_cases("locate", 0);
}

static void test_ransac(void **state)
{
    (void)state;
    run_locate_cases("ransac", 1);
}

static void test_bad_input(void **state)
{
    (void)state;
    double psi[16] = {0}, nanv[16] = {1, 2, 3};
    nanv[4] = NAN;
    psdrx_pcpa_fd_result f;
    assert_int_equal(psdrx_pcpa_bearing_fd(2, psi, &f), PSDRX_PCPA_E_INPUT);
    assert_int_equal(psdrx_pcpa_bearing_fd(16, NULL, &f), PSDRX_PCPA_E_INPUT);
    assert_int_equal(psdrx_pcpa_bearing_fd(16, nanv, &f), PSDRX_PCPA_E_INPUT);
    assert_int_equal(psdrx_pcpa_bearing_fd(16, psi, &f), PSDRX_PCPA_E_NO_SIGNAL);
    psdrx_pcpa_cal cal;
    double r[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    assert_int_equal(psdrx_pcpa_cal_init(&cal, 2, 3, r), PSDRX_PCPA_E_INPUT);
    double rz[9] = {0, 0, 0, 0, 1, 0, 0, 0, 1};
    assert_int_equal(psdrx_pcpa_cal_init(&cal, 3, 3, rz), PSDRX_PCPA_E_NO_SIGNAL);
    assert_int_equal(psdrx_pcpa_cal_init(&cal, 3, 3, r), PSDRX_PCPA_OK);
    psdrx_pcpa_ls_result l;
    assert_int_equal(psdrx_pcpa_bearing_ls(&cal, psi, &l), PSDRX_PCPA_E_NO_SIGNAL);
    double nan3[3] = {1.0, NAN, 2.0};
    assert_int_equal(psdrx_pcpa_bearing_ls(&cal, nan3, &l), PSDRX_PCPA_E_INPUT);
    psdrx_pcpa_cal_free(&cal);
    double bx[4] = {0, 1, 2, 3}, by[4] = {0, 0, 1, 3}, be[4] = {0, 10, 20, NAN};
    psdrx_pcpa_pose p;
    assert_int_equal(psdrx_pcpa_locate(2, bx, by, be, &p), PSDRX_PCPA_E_TOO_FEW);
    assert_int_equal(psdrx_pcpa_locate(4, bx, by, be, &p), PSDRX_PCPA_E_INPUT);
    assert_int_equal(psdrx_pcpa_locate_ransac(3, bx, by, be, 0.0, &p, NULL), PSDRX_PCPA_E_INPUT);
    assert_int_equal(psdrx_pcpa_locate(33, bx, by, be, &p), PSDRX_PCPA_E_INPUT);
    assert_string_equal(psdrx_pcpa_status_name(PSDRX_PCPA_E_DEGENERATE), "degenerate");
    assert_string_equal(psdrx_pcpa_status_name((psdrx_pcpa_status)99), "unknown");
    assert_true(psdrx_pcpa_ops_ls(16, 360) > 50 * psdrx_pcpa_ops_fd(16));
}

/* ---------------------------------------------------------------- CLI */
static int run_cmd(int (*fn)(int, char **), const char *name, ...)
{
    char *argv[32];
    int argc = 0;
    argv[argc++] = (char *)name;
    va_list ap;
    va_start(ap, name);
    const char *a;
    while ((a = va_arg(ap, const char *)) != NULL && argc < 31)
        argv[argc++] = (char *)a;
    va_end(ap);
    argv[argc] = NULL;
    return fn(argc, argv);
}

/* JSON lines of a file: one document per line */
typedef struct {
    yyjson_doc **d;
    size_t n;
} lines_t;

static lines_t read_lines(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        fail_msg("cannot open %s", path);
    lines_t L = {NULL, 0};
    char *line = NULL;
    size_t cap = 0;
    ssize_t len;
    while ((len = getline(&line, &cap, f)) > 0) {
        yyjson_read_err je;
        yyjson_doc *o = yyjson_read(line, (size_t)len, 0);
        if (!o) {
            yyjson_read_opts(line, (size_t)len, 0, NULL, &je);
            fail_msg("%s: output line is not JSON: %s", path, je.msg);
        }
        yyjson_doc **nd = realloc(L.d, (L.n + 1) * sizeof *nd);
        if (!nd)
            fail_msg("out of memory");
        L.d = nd;
        L.d[L.n++] = o;
    }
    free(line);
    fclose(f);
    return L;
}

static yyjson_val *line_at(const lines_t *L, size_t i)
{
    return i < L->n ? yyjson_doc_get_root(L->d[i]) : NULL;
}

static void free_lines(lines_t *L)
{
    for (size_t i = 0; i < L->n; i++)
        yyjson_doc_free(L->d[i]);
    free(L->d);
    L->d = NULL;
    L->n = 0;
}

static void cmp_field(const char *what, size_t i, yyjson_val *got, yyjson_val *exp, const char *k,
                      int angle)
{
    yyjson_val *g = yyjson_obj_get(got, k), *e = yyjson_obj_get(exp, k);
    if (!g)
        fail_msg("%s line %zu: field %s missing", what, i, k);
    if (yyjson_is_null(e) || !e) {
        if (!yyjson_is_null(g))
            fail_msg("%s line %zu: %s should be null", what, i, k);
        return;
    }
    if (yyjson_is_str(e)) {
        if (!yyjson_is_str(g) || strcmp(yyjson_get_str(g), yyjson_get_str(e)))
            fail_msg("%s line %zu: %s C %s vs numpy %s", what, i, k,
                     yyjson_is_str(g) ? yyjson_get_str(g) : "?", yyjson_get_str(e));
        return;
    }
    if (!yyjson_is_num(g))
        fail_msg("%s line %zu: %s not a number", what, i, k);
    if (angle)
        check_angle(k, i, yyjson_get_num(g), yyjson_get_num(e));
    else
        check(k, i, yyjson_get_num(g), yyjson_get_num(e));
}

/* The JSON lines of the file `path` against the golden array cli.<key>: as many lines, and
 * in each the fields of the NULL-terminated list `fields` ("@name": an angle, compared
 * modulo 360; "=name": a JSON value, equal as a whole; else cmp_field). */
static void check_cli_lines(const char *what, const char *path, const char *key,
                            const char *const *fields)
{
    lines_t got = read_lines(path);
    yyjson_val *exp = yyjson_obj_get(yyjson_obj_get(g_root, "cli"), key);
    assert_int_equal(got.n, yyjson_arr_size(exp));
    size_t i;
    yyjson_val *e;
    ARR_FOREACH(exp, i, e) {
        yyjson_val *g = line_at(&got, i);
        for (const char *const *f = fields; *f; f++) {
            if (**f == '=') {
                if (!yyjson_equals(yyjson_obj_get(g, *f + 1), yyjson_obj_get(e, *f + 1)))
                    fail_msg("%s line %zu: %s differ", what, i, *f + 1);
            } else {
                cmp_field(what, i, g, e, *f + (**f == '@'), **f == '@');
            }
        }
    }
    free_lines(&got);
}

static void test_cli_bearing(void **state)
{
    (void)state;
    char cfg[4096], in[4096], out[4096];
    path_of(cfg, sizeof cfg, "pcpa_config.json");
    path_of(in, sizeof in, "bearing_in.jsonl");
    path_of(out, sizeof out, "bearing_out.jsonl");
    assert_int_equal(run_cmd(cmd_bearing, "bearing", "--config", cfg, "--input", in,
                             "--output", out, "--quiet", NULL),
                     0);
    static const char *const fields[] = {"t", "beacon", "@bearing_deg", "method", "status",
                                         NULL};
    check_cli_lines("bearing", out, "bearing_expected", fields);
    /* --strict: the bad lines make it exit 5; --method fd works without calibration */
    assert_int_equal(run_cmd(cmd_bearing, "bearing", "--config", cfg, "--input", in,
                             "--output", out, "--quiet", "--strict", NULL),
                     5);
    assert_int_equal(run_cmd(cmd_bearing, "bearing", "-c", cfg, "-m", "fd", "-i", in, "-o",
                             out, "-q", NULL),
                     0);
    lines_t got = read_lines(out);
    yyjson_val *efd = yyjson_obj_get(yyjson_obj_get(g_root, "cli"), "bearing_expected_fd");
    size_t i;
    yyjson_val *e;
    ARR_FOREACH(efd, i, e) {
        yyjson_val *g = line_at(&got, i);
        if (strcmp(yyjson_get_str(yyjson_obj_get(g, "method")), "fd"))
            fail_msg("bearing --method fd line %zu: method is not fd", i);
        check_angle("cli fd bearing_deg", i, yyjson_get_num(yyjson_obj_get(g, "bearing_deg")),
                    yyjson_get_num(e));
    }
    assert_true(i == 20);
    free_lines(&got);
}

static void test_cli_locate(void **state)
{
    (void)state;
    char cfg[4096], in[4096], out[4096];
    path_of(cfg, sizeof cfg, "pcpa_config.json");
    path_of(in, sizeof in, "locate_in.jsonl");
    path_of(out, sizeof out, "locate_out.jsonl");
    assert_int_equal(run_cmd(cmd_locate, "locate", "--config", cfg, "--input", in,
                             "--output", out, "--quiet", NULL),
                     0);
    static const char *const fields[] = {"t", "x", "y", "@heading_deg", "status", "=outliers",
                                         NULL};
    check_cli_lines("locate", out, "locate_expected", fields);
    /* plain least squares (--no-robust) */
    assert_int_equal(run_cmd(cmd_locate, "locate", "--config", cfg, "--input", in,
                             "--output", out, "--quiet", "--no-robust", NULL),
                     0);
    static const char *const plain[] = {"x", "y", "@heading_deg", "status", NULL};
    check_cli_lines("locate --no-robust", out, "locate_expected_plain", plain);
}

static void test_cli_calibrate(void **state)
{
    (void)state;
    char cfg[4096], in[4096], out[4096];
    path_of(cfg, sizeof cfg, "pcpa_config.json");
    path_of(in, sizeof in, "calib_in.jsonl");
    path_of(out, sizeof out, "calib_out.json");
    assert_int_equal(run_cmd(cmd_pcpa_calibrate, "pcpa-calibrate", "--config", cfg,
                             "--input", in, "--output", out, "--m", "72", "--beacon-deg", "30",
                             NULL),
                     0);
    yyjson_doc *gotdoc = test_load_json(out);
    yyjson_val *got = yyjson_doc_get_root(gotdoc);
    yyjson_val *exp = yyjson_obj_get(yyjson_obj_get(g_root, "cli"), "calib_expected");
    yyjson_val *r = yyjson_obj_get(got, "R");
    assert_int_equal(yyjson_arr_size(r), 16);
    for (size_t a = 0; a < 16; a++) {
        yyjson_val *row = yyjson_arr_get(r, a), *er = yyjson_arr_get(exp, a);
        assert_int_equal(yyjson_arr_size(row), 72);
        for (size_t q = 0; q < 72; q++)
            check("cli calibration R (row*72 + col)", a * 72 + q,
                  yyjson_get_num(yyjson_arr_get(row, q)),
                  yyjson_get_num(yyjson_arr_get(er, q)));
    }
    yyjson_doc_free(gotdoc);
    /* too coarse for a 1 deg gap limit: exit 6 */
    assert_int_equal(run_cmd(cmd_pcpa_calibrate, "pcpa-calibrate", "--config", cfg,
                             "--input", in, "--output", out, "--max-gap-deg", "1", NULL),
                     6);
}

static void test_cli_errors(void **state)
{
    (void)state;
    char cfg[4096], in[4096], bad[4096], out[4096];
    path_of(cfg, sizeof cfg, "pcpa_config.json");
    path_of(in, sizeof in, "bearing_in.jsonl");
    path_of(out, sizeof out, "err_out.jsonl");
    path_of(bad, sizeof bad, "bad_config.json");
    assert_int_equal(run_cmd(cmd_bearing, "bearing", NULL), 2);
    assert_int_equal(run_cmd(cmd_bearing, "bearing", "--config", cfg, "--bogus", NULL), 2);
    assert_int_equal(run_cmd(cmd_bearing, "bearing", "--config", cfg, "--method", "xx",
                             "--input", in, NULL),
                     2);
    assert_int_equal(run_cmd(cmd_bearing, "bearing", "--config", "/nonexistent.json", NULL),
                     3);
    assert_int_equal(run_cmd(cmd_bearing, "bearing", "--config", cfg, "--input",
                             "/nonexistent/in.jsonl", NULL),
                     4);
    FILE *f = fopen(bad, "w");
    assert_non_null(f);
    fputs("{\"n_channels\": 16, \"method\": \"ls\", \"beacons\": []}", f);
    fclose(f);
    /* LS without calibration; locate with no beacons */
    assert_int_equal(run_cmd(cmd_bearing, "bearing", "--config", bad, "--input", in,
                             "--output", out, NULL),
                     3);
    assert_int_equal(run_cmd(cmd_locate, "locate", "--config", bad, "--input", in,
                             "--output", out, NULL),
                     3);
    assert_int_equal(run_cmd(cmd_locate, "locate", "--config", cfg, "--inlier-deg", "-1",
                             NULL),
                     2);
    f = fopen(bad, "w");
    assert_non_null(f);
    fputs("{\"n_channels\": 2}", f);
    fclose(f);
    assert_int_equal(run_cmd(cmd_pcpa_calibrate, "pcpa-calibrate", "--config", bad, NULL),
                     3);
    assert_int_equal(run_cmd(cmd_pcpa_calibrate, "pcpa-calibrate", "--config", cfg, "--m",
                             "2", NULL),
                     2);
    assert_int_equal(run_cmd(cmd_bearing, "bearing", "--help", NULL), 0);
}

/* ---------------------------------------------------------------- throughput (bench mode) */
/* CPU time of this process: the rates are per CPU second, robust to other load (a system
 * call, ~1 us: the loops read it once per BENCH_CHUNK calls) */
#define BENCH_CHUNK 256
static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* `test_pcpa DIR --bench`: estimates per second of LS / FD and locates per second on the
 * golden measurements, as one JSON object on stdout (used by make bench-pcpa). */
static int run_bench(void)
{
    if (group_setup(NULL))
        return 1;
    psdrx_pcpa_cal cal;
    yyjson_val *rj = yyjson_obj_get(yyjson_obj_get(g_root, "ls"), "R");
    size_t n = yyjson_arr_size(rj), m = yyjson_arr_size(yyjson_arr_get(rj, 0));
    double *r0 = malloc(n * m * sizeof(double));
    for (size_t k = 0; k < n; k++)
        for (size_t j = 0; j < m; j++)
            r0[k * m + j] = yyjson_get_num(yyjson_arr_get(yyjson_arr_get(rj, k), j));
    /* the seed's 1-degree matrix: the golden R (M = 72) interpolated (eq 13) to M = 360 */
    size_t m0 = m;
    m = 360;
    double *r = malloc(n * m * sizeof(double));
    for (size_t k = 0; k < n; k++)
        for (size_t j = 0; j < m; j++) {
            double pos = (double)j * (double)m0 / (double)m;
            size_t a = (size_t)pos, b = (a + 1) % m0;
            double w = pos - (double)a;
            r[k * m + j] = r0[k * m0 + a] + w * (r0[k * m0 + b] - r0[k * m0 + a]);
        }
    free(r0);
    if (psdrx_pcpa_cal_init(&cal, n, m, r) != PSDRX_PCPA_OK)
        return 1;
    free(r);
    yyjson_val *cases = yyjson_obj_get(yyjson_obj_get(g_root, "ls"), "cases");
    size_t nc = yyjson_arr_size(cases);
    double *psi = malloc(nc * n * sizeof(double));
    for (size_t i = 0; i < nc; i++)
        for (size_t k = 0; k < n; k++)
            psi[i * n + k] =
                yyjson_get_num(yyjson_arr_get(yyjson_obj_get(yyjson_arr_get(cases, i), "psi"), k));
    volatile double sink = 0.0;
    double t0, dt, rate_ls, rate_fd, rate_loc = 0.0, rate_ran = 0.0;
    unsigned long cnt;
    psdrx_pcpa_ls_result lr;
    psdrx_pcpa_fd_result fr;
    for (cnt = 0, t0 = now_s(); (cnt % BENCH_CHUNK) || (dt = now_s() - t0) < 0.5; cnt++)
        if (psdrx_pcpa_bearing_ls(&cal, psi + (cnt % nc) * n, &lr) == PSDRX_PCPA_OK)
            sink += lr.bearing_deg;
    rate_ls = (double)cnt / dt;
    for (cnt = 0, t0 = now_s(); (cnt % BENCH_CHUNK) || (dt = now_s() - t0) < 0.5; cnt++)
        if (psdrx_pcpa_bearing_fd_cal(&cal, psi + (cnt % nc) * n, &fr) == PSDRX_PCPA_OK)
            sink += fr.bearing_deg;
    rate_fd = (double)cnt / dt;
    yyjson_val *loc = yyjson_obj_get(g_root, "ransac");
    size_t nl = yyjson_arr_size(loc);
    double(*bx)[PSDRX_PCPA_MAX_BEACONS] = calloc(nl, sizeof *bx);
    double(*by)[PSDRX_PCPA_MAX_BEACONS] = calloc(nl, sizeof *by);
    double(*be)[PSDRX_PCPA_MAX_BEACONS] = calloc(nl, sizeof *be);
    size_t *kk = calloc(nl, sizeof *kk);
    for (size_t i = 0; i < nl; i++) {
        yyjson_val *c = yyjson_arr_get(loc, i);
        kk[i] = yyjson_arr_size(yyjson_obj_get(c, "bx"));
        vec(yyjson_obj_get(c, "bx"), bx[i], kk[i]);
        vec(yyjson_obj_get(c, "by"), by[i], kk[i]);
        vec(yyjson_obj_get(c, "bearings"), be[i], kk[i]);
    }
    psdrx_pcpa_pose p;
    for (int pass = 0; pass < 2; pass++) {
        for (cnt = 0, t0 = now_s(); (cnt % BENCH_CHUNK) || (dt = now_s() - t0) < 0.5; cnt++) {
            size_t i = cnt % nl;
            if ((pass ? psdrx_pcpa_locate_ransac(kk[i], bx[i], by[i], be[i], 2.0, &p, NULL)
                      : psdrx_pcpa_locate(kk[i], bx[i], by[i], be[i], &p)) == PSDRX_PCPA_OK)
                sink += p.x;
        }
        if (pass)
            rate_ran = (double)cnt / dt;
        else
            rate_loc = (double)cnt / dt;
    }
    free(bx);
    free(by);
    free(be);
    free(kk);
    printf("{\"n\": %zu, \"m\": %zu, \"ls_estimates_per_s\": %.1f, \"fd_estimates_per_s\": %.1f, "
           "\"ls_ops_per_estimate\": %lu, \"fd_ops_per_estimate\": %lu, "
           "\"locate_per_s\": %.1f, \"locate_ransac_per_s\": %.1f, \"note\": \"locate over the "
           "golden cases: 3..6 beacons\"}\n",
           n, m, rate_ls, rate_fd, psdrx_pcpa_ops_ls(n, m), psdrx_pcpa_ops_fd_cal(n), rate_loc,
           rate_ran);
    (void)sink;
    free(psi);
    psdrx_pcpa_cal_free(&cal);
    group_teardown(NULL);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s VECTOR_DIR (from python -m psdrx.pcpa.vectors)\n", argv[0]);
        return 2;
    }
    g_dir = argv[1];
    if (argc >= 3 && !strcmp(argv[2], "--bench"))
        return run_bench();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fd),          cmocka_unit_test(test_fd_cal),
        cmocka_unit_test(test_ls),
        cmocka_unit_test(test_calibration_builder), cmocka_unit_test(test_locate),
        cmocka_unit_test(test_ransac),      cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_cli_bearing), cmocka_unit_test(test_cli_locate),
        cmocka_unit_test(test_cli_calibrate), cmocka_unit_test(test_cli_errors),
    };
    return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
