/* psdrx calibrate-plane / calibrate-electrical. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "psdrx/config.h"
#include "psdrx/intrinsics.h"
#include "psdrx/json.h"

/* pretty output, two-space indent, shortest round-trip numbers, newline at the end */
#define JSON_FLAGS (YYJSON_WRITE_PRETTY_TWO_SPACES | YYJSON_WRITE_NEWLINE_AT_END)
#define PSDRX_STR_(x) #x
#define PSDRX_STR(x) PSDRX_STR_(x)

/* Write doc to path ("-" stdout) and free it. Returns exit code. */
static int emit(yyjson_mut_doc *doc, const char *path, const char *who)
{
    int rc = PSDRX_EXIT_OK;
    FILE *f = cli_open(who, path, "w", "output");
    if (!f) {
        yyjson_mut_doc_free(doc);
        return PSDRX_EXIT_IO;
    }
    yyjson_write_err we;
    if (!yyjson_mut_write_fp(f, doc, JSON_FLAGS, NULL, &we) || fflush(f) != 0) {
        fprintf(stderr, "psdrx %s: write error on \"%s\"%s%s\n", who, path,
                we.code ? ": " : "", we.code ? we.msg : "");
        rc = PSDRX_EXIT_IO;
    }
    if (f != stdout && fclose(f) != 0)
        rc = PSDRX_EXIT_IO;
    yyjson_mut_doc_free(doc);
    return rc;
}

/* Copy the config at cfg_path with one top-level key set to a copy of value and write it to
 * out_path (the other keys, their order and values unchanged). */
static int update_config(const char *cfg_path, const char *out_path, const char *key,
                         const yyjson_mut_val *value, const char *who)
{
    psdrx_json_error je;
    yyjson_doc *doc = psdrx_json_read_file(cfg_path, &je);
    if (!doc) {
        fprintf(stderr, "psdrx %s: cannot re-read \"%s\": %s\n", who, cfg_path, je.msg);
        return PSDRX_EXIT_CONFIG;
    }
    yyjson_mut_doc *m = yyjson_doc_mut_copy(doc, NULL);
    yyjson_doc_free(doc);
    yyjson_mut_val *root = m ? yyjson_mut_doc_get_root(m) : NULL;
    yyjson_mut_val *v = root ? yyjson_mut_val_mut_copy(m, (yyjson_mut_val *)(uintptr_t)value)
                             : NULL;
    if (!yyjson_mut_is_obj(root) || !v || !yyjson_mut_obj_put(root, yyjson_mut_str(m, key), v)) {
        fprintf(stderr, "psdrx %s: cannot update \"%s\" (out of memory)\n", who, cfg_path);
        yyjson_mut_doc_free(m);
        return PSDRX_EXIT_INTERNAL;
    }
    return emit(m, out_path, who);
}

/* the own options of calibrate-plane (--template) and calibrate-intrinsics (--views,
 * --no-nonlin, --template prints the example) */
typedef struct {
    const char *input, *wcfg;
    int no_nonlin;
} path_opts;

static const char intr_example[] =
    "{\n"
    "  \"_comment\": \"psdrx calibrate-intrinsics input: a planar template of >= 5 LEDs at "
    "known positions [mm] seen in >= 3 views (tilt it 20-40 deg about x and about y); impact = "
    "measured spot [mm] before undistortion (\\\"meas\\\" from psdrx solve --meas), every LED in "
    "every view, in template order\",\n"
    "  \"template\": [[-100, -100], [0, -100], [100, -100], [-100, 0], [0, 0], [100, 0],\n"
    "               [-100, 100], [0, 100], [100, 100]],\n"
    "  \"views\": [\n"
    "    {\"impact\": [[-1.6, -1.6], [0, -1.6], [1.6, -1.6], [-1.6, 0], [0, 0], [1.6, 0],\n"
    "                [-1.6, 1.6], [0, 1.6], [1.6, 1.6]]},\n"
    "    {\"impact\": [[...], ...]},\n"
    "    {\"impact\": [[...], ...]}\n"
    "  ],\n"
    "  \"nonlin\": true,\n"
    "  \"f0_mm\": 16.0\n"
    "}\n";

static int path_opt(void *ctx, int o, const char *arg)
{
    path_opts *po = ctx;
    switch (o) {
    case 'T':
    case 'V': po->input = arg; return CLI_GO_ON;
    case 'w': po->wcfg = arg; return CLI_GO_ON;
    case 'n': po->no_nonlin = 1; return CLI_GO_ON;
    case 't': fputs(intr_example, stdout); return PSDRX_EXIT_OK;
    default: return PSDRX_EXIT_USAGE;
    }
}

static void plane_usage(FILE *o)
{
    fprintf(o,
            "usage: psdrx calibrate-plane --config CONFIG.json --template FILE "
            "[--output FILE|-] [--write-config FILE]\n"
            "\n"
            "Plane of motion from a template of >= 5 emitters at known positions (seed eq 6-12):\n"
            "normalised DLT homography by SVD, R and t from the lens intrinsics (config "
            "\"lens\"),\n"
            "re-orthonormalised rotation, plane by SVD of the template points in the receiver "
            "frame.\n"
            "TEMPLATE: {\"points\": [{\"template\": [Xt, Yt], \"impact\": [x, y]}, ...]}\n"
            "  template in mm on the template plane, impact = measured spot in mm on the sensor\n"
            "  (calibrated impact point, before undistortion: e.g. \"meas\" from solve).\n"
            "Prints {\"plane\": [A, B, C, D], \"R\": [[..],[..],[..]], \"t\": [..], "
            "\"rms_residual_mm\",\n"
            "        \"max_residual_mm\", \"sigma_centre_mm\", \"sigma_edge_mm\", \"H\", "
            "\"n_points\"};\n"
            "  plane normalised |(A,B,C)| = 1, D <= 0; R, t refined by Levenberg-Marquardt over "
            "the\n"
            "  reprojection error; sigma_*: position uncertainty from the plane at the template\n"
            "  centre / farthest LED (trust these, not rms_residual_mm).\n"
            "  -c, --config FILE        configuration (lens intrinsics are used)\n"
            "  -T, --template FILE      template measurements\n"
            "  -o, --output FILE        result (default - = stdout)\n"
            "  -w, --write-config FILE  also write CONFIG with \"plane\" replaced\n"
            "  -h, --help               this text\n"
            "exit codes: 0 ok, 2 usage, 3 config, 4 input/output, 6 calibration failed\n");
}

int cmd_calibrate_plane(int argc, char **argv)
{
    static const struct option extra[] = {{"template", required_argument, NULL, 'T'},
                                          {"write-config", required_argument, NULL, 'w'},
                                          {NULL, 0, NULL, 0}};
    cli_cmd cc = {.name = "calibrate-plane", .usage = plane_usage,
                  .common = CLI_CONFIG | CLI_NEED_CONFIG | CLI_OUTPUT,
                  .need = "--config and --template are required"};
    path_opts po = {NULL, NULL, 0};
    int prc = cli_parse(&cc, argc, argv, extra, "T:w:", path_opt, &po);
    if (prc != CLI_GO_ON)
        return prc;
    if (!po.input)
        return cli_usage_error(&cc, cc.need);
    const char *cfg_path = cc.cfg_path, *tpl_path = po.input, *out_path = cc.out_path,
               *wcfg = po.wcfg;
    psdrx_config cfg;
    char err[512];
    if (psdrx_config_load(cfg_path, &cfg, err, sizeof err)) {
        fprintf(stderr, "psdrx calibrate-plane: config error: %s\n", err);
        return PSDRX_EXIT_CONFIG;
    }
    psdrx_json_error je;
    yyjson_doc *doc = psdrx_json_read_file(tpl_path, &je);
    if (!doc) {
        if (je.status == PSDRX_JSON_E_IO || je.status == PSDRX_JSON_E_SIZE ||
            je.status == PSDRX_JSON_E_NOMEM)
            fprintf(stderr, "psdrx calibrate-plane: template %s: cannot read: %s\n", tpl_path,
                    je.msg);
        else
            fprintf(stderr, "psdrx calibrate-plane: template %s: invalid JSON at line %zu column "
                            "%zu: %s\n",
                    tpl_path, je.line, je.column, je.msg);
        return PSDRX_EXIT_IO;
    }
    yyjson_val *pts = yyjson_obj_get(yyjson_doc_get_root(doc), "points");
    if (!yyjson_is_arr(pts)) {
        fprintf(stderr, "psdrx calibrate-plane: %s: key \"points\" must be an array\n", tpl_path);
        yyjson_doc_free(doc);
        return PSDRX_EXIT_IO;
    }
    size_t n = yyjson_arr_size(pts);
    double (*txy)[2] = calloc(n ? n : 1, sizeof *txy);
    double (*ixy)[2] = calloc(n ? n : 1, sizeof *ixy);
    int rc = PSDRX_EXIT_OK;
    if (!txy || !ixy) {
        rc = PSDRX_EXIT_INTERNAL;
        goto out;
    }
    size_t i, imax;
    yyjson_val *p;
    yyjson_arr_foreach(pts, i, imax, p) {
        const char *keys[2] = {"template", "impact"};
        double *dst[2] = {txy[i], ixy[i]};
        for (int k = 0; k < 2; k++) {
            yyjson_val *a = yyjson_obj_get(p, keys[k]);
            if (!yyjson_is_arr(a) || yyjson_arr_size(a) != 2 ||
                !psdrx_json_get_finite(yyjson_arr_get(a, 0), &dst[k][0]) ||
                !psdrx_json_get_finite(yyjson_arr_get(a, 1), &dst[k][1])) {
                fprintf(stderr,
                        "psdrx calibrate-plane: %s: points[%zu].%s must be an array of 2 "
                        "numbers\n",
                        tpl_path, i, keys[k]);
                rc = PSDRX_EXIT_IO;
                goto out;
            }
        }
    }
    /* impacts are eq 1-2 outputs: the config's PSD nonlinearity correction first */
    for (size_t k = 0; k < n; k++)
        psdrx_psd_correct(&cfg.model.psd, ixy[k][0], ixy[k][1], &ixy[k][0], &ixy[k][1]);
    psdrx_plane_cal cal;
    psdrx_status st = psdrx_calibrate_plane(&cfg.model.lens, n, (const double (*)[2])txy,
                                            (const double (*)[2])ixy, &cal);
    if (st != PSDRX_OK) {
        fprintf(stderr, "psdrx calibrate-plane: %s: %s (%s; %zu points, need >= %d "
                        "non-collinear)\n",
                tpl_path, psdrx_status_name(st), psdrx_status_message(st), n,
                PSDRX_PLANE_MIN_POINTS);
        rc = PSDRX_EXIT_CALIB;
        goto out;
    }
    yyjson_mut_doc *res = yyjson_mut_doc_new(NULL);
    yyjson_mut_val *ro = res ? yyjson_mut_obj(res) : NULL;
    yyjson_mut_val *R = res ? yyjson_mut_arr(res) : NULL, *H = res ? yyjson_mut_arr(res) : NULL;
    yyjson_mut_val *plane = res ? yyjson_mut_arr_with_real(res, cal.plane, 4) : NULL;
    int ok = ro && R && H && plane;
    for (int r = 0; ok && r < 3; r++)
        ok = yyjson_mut_arr_append(R, yyjson_mut_arr_with_real(res, cal.R[r], 3)) &&
             yyjson_mut_arr_append(H, yyjson_mut_arr_with_real(res, cal.H[r], 3));
    if (ok) {
        yyjson_mut_doc_set_root(res, ro);
        ok = yyjson_mut_obj_add_val(res, ro, "plane", plane) &&
             yyjson_mut_obj_add_val(res, ro, "R", R) &&
             yyjson_mut_obj_add_val(res, ro, "t", yyjson_mut_arr_with_real(res, cal.t, 3)) &&
             yyjson_mut_obj_add_real(res, ro, "rms_residual_mm", cal.rms_residual_mm) &&
             yyjson_mut_obj_add_real(res, ro, "max_residual_mm", cal.max_residual_mm) &&
             yyjson_mut_obj_add_real(res, ro, "rms_reproj_mm", cal.rms_reproj_mm) &&
             yyjson_mut_obj_add_real(res, ro, "sigma_centre_mm", cal.sigma_centre_mm) &&
             yyjson_mut_obj_add_real(res, ro, "sigma_edge_mm", cal.sigma_edge_mm) &&
             yyjson_mut_obj_add_val(res, ro, "H", H) &&
             yyjson_mut_obj_add_int(res, ro, "n_points", (int64_t)n);
    }
    if (!ok) {
        fprintf(stderr, "psdrx calibrate-plane: out of memory\n");
        yyjson_mut_doc_free(res);
        rc = PSDRX_EXIT_INTERNAL;
        goto out;
    }
    /* the config gets the same plane (copied before emit frees res) */
    yyjson_mut_doc *pdoc = wcfg ? yyjson_mut_doc_new(NULL) : NULL;
    yyjson_mut_val *pcopy = pdoc ? yyjson_mut_val_mut_copy(pdoc, plane) : NULL;
    rc = emit(res, out_path, "calibrate-plane");
    if (rc == PSDRX_EXIT_OK && wcfg)
        rc = pcopy ? update_config(cfg_path, wcfg, "plane", pcopy, "calibrate-plane")
                   : PSDRX_EXIT_INTERNAL;
    yyjson_mut_doc_free(pdoc);
out:
    free(txy);
    free(ixy);
    yyjson_doc_free(doc);
    return rc;
}

/* capture bounds: a line (one record) and the records of one capture */
#define CAPTURE_LINE_MAX 4096
#define CAPTURE_MAX_RECORDS 1000000

/* one line of f into buf (size CAPTURE_LINE_MAX + 1, newline dropped): its length, -1 at the
 * end, -2 if longer than CAPTURE_LINE_MAX */
static ssize_t capture_line(FILE *f, char *buf)
{
    size_t n = 0;
    int ch;
    while ((ch = getc(f)) != EOF && ch != '\n') {
        if (n == CAPTURE_LINE_MAX)
            return -2;
        buf[n++] = (char)ch;
    }
    buf[n] = '\0';
    return ch == EOF && n == 0 ? -1 : (ssize_t)n;
}

/* Load the "v" arrays of a JSON-lines capture. Returns count, or (size_t)-1 on error. */
static size_t load_capture(const char *path, double (**out)[PSDRX_NCH])
{
    FILE *f = cli_open("calibrate-electrical", path, "r", "capture");
    if (!f)
        return (size_t)-1;
    size_t n = 0, cap = 0;
    double (*v)[PSDRX_NCH] = NULL;
    char *line = malloc(CAPTURE_LINE_MAX + 1);
    ssize_t len;
    unsigned long lineno = 0;
    if (!line) {
        fprintf(stderr, "psdrx calibrate-electrical: out of memory\n");
        cli_close(f);
        return (size_t)-1;
    }
    while ((len = capture_line(f, line)) != -1) {
        lineno++;
        if (len == -2 || n == CAPTURE_MAX_RECORDS) {
            fprintf(stderr, "psdrx calibrate-electrical: %s: line %lu: %s\n", path, lineno,
                    len == -2 ? "longer than " PSDRX_STR(CAPTURE_LINE_MAX) " bytes"
                              : "more than " PSDRX_STR(CAPTURE_MAX_RECORDS) " records");
            free(v);
            free(line);
            cli_close(f);
            return (size_t)-1;
        }
        psdrx_json_error je;
        yyjson_doc *r = psdrx_json_read(line, (size_t)len, NULL, &je);
        yyjson_val *a = r ? yyjson_obj_get(yyjson_doc_get_root(r), "v") : NULL;
        int ok = yyjson_is_arr(a) && yyjson_arr_size(a) == PSDRX_NCH;
        double tmp[PSDRX_NCH];
        size_t i, imax;
        yyjson_val *e;
        yyjson_arr_foreach(a, i, imax, e) {
            if (ok)
                ok = psdrx_json_get_finite(e, &tmp[i]);
        }
        yyjson_doc_free(r);
        if (!ok) {
            fprintf(stderr, "psdrx calibrate-electrical: %s: line %lu: need {\"v\": [4 finite "
                            "numbers]}\n",
                    path, lineno);
            free(v);
            free(line);
            cli_close(f);
            return (size_t)-1;
        }
        if (n == cap) {
            cap = cap ? 2 * cap : 256;
            void *nv = realloc(v, cap * sizeof *v);
            if (!nv) {
                free(v);
                free(line);
                cli_close(f);
                return (size_t)-1;
            }
            v = nv;
        }
        memcpy(v[n++], tmp, sizeof tmp);
    }
    free(line);
    cli_close(f);
    *out = v;
    return n;
}

static void elec_usage(FILE *o)
{
    fprintf(o,
            "usage: psdrx calibrate-electrical --dark FILE --flat FILE [--mode adc|linear|rms]\n"
            "                                  [--output FILE|-]\n"
            "                                  [--config CONFIG.json --write-config FILE]\n"
            "\n"
            "Per-channel electrical calibration V = gain * (V' - offset) from two captures of\n"
            "JSON lines {\"v\": [X1, X2, Y1, Y2], ...} (other keys ignored, >= 2 lines each):\n"
            "  dark: emitters off (or blocked); flat: spot on the optical centre or uniform\n"
            "  illumination, so that all four calibrated channels must come out equal.\n"
            "  --mode adc (default): raw ADC samples of a modulated source: offset = mean(dark),\n"
            "         F = sqrt(var(flat) - var(dark)) per channel, gain_c = mean(F) / F_c\n"
            "  --mode linear: amplitude records (correlator peaks): offset = mean(dark),\n"
            "         F = mean(flat) - offset, gain_c = mean(F) / F_c\n"
            "  --mode rms: RMS amplitude records (tone path): noise_floor = RMS(dark),\n"
            "         offset = 0, F = sqrt(mean(flat^2) - noise_floor^2), gain_c = mean(F) / F_c\n"
            "Prints {\"electrical\": {\"gain\": [..], \"offset\": [..], \"noise_floor\": [..]},\n"
            "        \"noise_var\": [..] (dark variance), \"n_dark\": N, \"n_flat\": M}.\n"
            "  -d, --dark FILE          dark capture\n"
            "  -f, --flat FILE          flat-field capture\n"
            "  -m, --mode MODE          adc | linear | rms (see above)\n"
            "  -o, --output FILE        result (default - = stdout)\n"
            "  -c, --config FILE        with --write-config: config to copy\n"
            "  -w, --write-config FILE  write CONFIG with \"electrical\" replaced\n"
            "  -h, --help               this text\n"
            "exit codes: 0 ok, 2 usage, 3 config, 4 input/output, 6 calibration failed\n");
}

typedef struct {
    const char *dark, *flat, *wcfg;
    psdrx_capture_mode mode;
} elec_opts;

static int elec_opt(void *ctx, int o, const char *arg)
{
    elec_opts *eo = ctx;
    switch (o) {
    case 'd': eo->dark = arg; return CLI_GO_ON;
    case 'f': eo->flat = arg; return CLI_GO_ON;
    case 'w': eo->wcfg = arg; return CLI_GO_ON;
    case 'm':
        if (!strcmp(arg, "adc"))
            eo->mode = PSDRX_CAPTURE_ADC;
        else if (!strcmp(arg, "linear"))
            eo->mode = PSDRX_CAPTURE_LINEAR;
        else if (!strcmp(arg, "rms"))
            eo->mode = PSDRX_CAPTURE_RMS;
        else {
            fprintf(stderr, "psdrx calibrate-electrical: --mode must be adc, linear or rms\n");
            return PSDRX_EXIT_USAGE;
        }
        return CLI_GO_ON;
    default: return PSDRX_EXIT_USAGE;
    }
}

int cmd_calibrate_electrical(int argc, char **argv)
{
    static const struct option extra[] = {{"dark", required_argument, NULL, 'd'},
                                          {"flat", required_argument, NULL, 'f'},
                                          {"mode", required_argument, NULL, 'm'},
                                          {"write-config", required_argument, NULL, 'w'},
                                          {NULL, 0, NULL, 0}};
    cli_cmd cc = {.name = "calibrate-electrical", .usage = elec_usage,
                  .common = CLI_CONFIG | CLI_OUTPUT,
                  .need = "--dark and --flat are required (--write-config needs --config)"};
    elec_opts eo = {NULL, NULL, NULL, PSDRX_CAPTURE_ADC};
    int prc = cli_parse(&cc, argc, argv, extra, "d:f:m:w:", elec_opt, &eo);
    if (prc != CLI_GO_ON)
        return prc;
    if (!eo.dark || !eo.flat || (eo.wcfg && !cc.cfg_path))
        return cli_usage_error(&cc, cc.need);
    const char *dark_p = eo.dark, *flat_p = eo.flat, *out_path = cc.out_path,
               *cfg_path = cc.cfg_path, *wcfg = eo.wcfg;
    const psdrx_capture_mode mode = eo.mode;
    if (cfg_path) {
        psdrx_config cfg;
        char err[512];
        if (psdrx_config_load(cfg_path, &cfg, err, sizeof err)) {
            fprintf(stderr, "psdrx calibrate-electrical: config error: %s\n", err);
            return PSDRX_EXIT_CONFIG;
        }
    }
    double (*dark)[PSDRX_NCH] = NULL, (*flat)[PSDRX_NCH] = NULL;
    size_t nd = load_capture(dark_p, &dark);
    if (nd == (size_t)-1)
        return PSDRX_EXIT_IO;
    size_t nf = load_capture(flat_p, &flat);
    if (nf == (size_t)-1) {
        free(dark);
        return PSDRX_EXIT_IO;
    }
    psdrx_electrical el;
    double nvar[PSDRX_NCH];
    psdrx_status st = psdrx_electrical_from_captures(nd, (const double (*)[PSDRX_NCH])dark, nf,
                                                     (const double (*)[PSDRX_NCH])flat, mode, &el,
                                                     nvar);
    free(dark);
    free(flat);
    if (st == PSDRX_E_NONFINITE || st == PSDRX_E_DEGENERATE) {
        fprintf(stderr,
                "psdrx calibrate-electrical: %s: the calibration from these captures is not "
                "usable (dark %zu, flat %zu records): %s\n",
                psdrx_status_name(st), nd, nf,
                st == PSDRX_E_NONFINITE
                    ? "a mean or variance overflows a double (values near 1e308?)"
                    : "a gain, offset or noise floor outside the config's ranges (gain "
                      "1e-12 .. 1e12, |offset| and noise floor <= 1e20; one channel far weaker "
                      "than the others?)");
        return PSDRX_EXIT_CALIB;
    }
    if (st != PSDRX_OK) {
        fprintf(stderr,
                "psdrx calibrate-electrical: %s: %s (dark %zu, flat %zu records; every "
                "channel of the flat field must exceed the dark level)\n",
                psdrx_status_name(st), psdrx_status_message(st), nd, nf);
        return PSDRX_EXIT_CALIB;
    }
    yyjson_mut_doc *res = yyjson_mut_doc_new(NULL);
    yyjson_mut_val *ro = res ? yyjson_mut_obj(res) : NULL, *e = res ? yyjson_mut_obj(res) : NULL;
    int ok = ro && e && yyjson_mut_obj_add_val(res, e, "gain",
                                              yyjson_mut_arr_with_real(res, el.gain, 4)) &&
             yyjson_mut_obj_add_val(res, e, "offset", yyjson_mut_arr_with_real(res, el.offset, 4)) &&
             yyjson_mut_obj_add_val(res, e, "noise_floor",
                                    yyjson_mut_arr_with_real(res, el.noise_floor, 4)) &&
             yyjson_mut_obj_add_val(res, ro, "electrical", e) &&
             yyjson_mut_obj_add_val(res, ro, "noise_var", yyjson_mut_arr_with_real(res, nvar, 4)) &&
             yyjson_mut_obj_add_int(res, ro, "n_dark", (int64_t)nd) &&
             yyjson_mut_obj_add_int(res, ro, "n_flat", (int64_t)nf);
    /* the config gets the same "electrical" object (copied before emit frees res) */
    yyjson_mut_doc *edoc = ok && wcfg ? yyjson_mut_doc_new(NULL) : NULL;
    yyjson_mut_val *ecopy = edoc ? yyjson_mut_val_mut_copy(edoc, e) : NULL;
    if (!ok || (wcfg && !ecopy)) {
        fprintf(stderr, "psdrx calibrate-electrical: out of memory\n");
        yyjson_mut_doc_free(res);
        yyjson_mut_doc_free(edoc);
        return PSDRX_EXIT_INTERNAL;
    }
    yyjson_mut_doc_set_root(res, ro);
    int rc = emit(res, out_path, "calibrate-electrical");
    if (rc == PSDRX_EXIT_OK && wcfg)
        rc = update_config(cfg_path, wcfg, "electrical", ecopy, "calibrate-electrical");
    yyjson_mut_doc_free(edoc);
    return rc;
}

/* ---------------------------------------------------------------- calibrate-intrinsics */

static void intr_usage(FILE *o)
{
    fprintf(o,
            "usage: psdrx calibrate-intrinsics --config CONFIG.json --views FILE [--no-nonlin]\n"
            "                                  [--output FILE|-] [--write-config FILE]\n"
            "       psdrx calibrate-intrinsics --template\n"
            "\n"
            "Lens intrinsics fx, fy, cx, cy, k1, k2, p1, p2 and the PSD nonlinearity correction\n"
            "from >= 3 views of a planar template of >= 5 LEDs (Zhang's closed form from the\n"
            "homographies, then Levenberg-Marquardt over every parameter and pose).\n"
            "VIEWS: {\"template\": [[Xt, Yt], ...], \"views\": [{\"impact\": [[x, y], ...]}, ...],\n"
            "        \"nonlin\": true|false, \"f0_mm\": 16}  (--template prints an example)\n"
            "Prints {\"lens\": {...}, \"psd_nonlin\": [..], \"params\": [{\"name\", \"value\", "
            "\"std\"}],\n"
            "        \"rms_um\", \"max_um\", \"views\": [{\"rms_um\", \"rvec\", \"t_mm\"}], ...}.\n"
            "  -c, --config FILE        configuration (psd.lx_mm, psd.ly_mm are used)\n"
            "  -V, --views FILE         the views (see above)\n"
            "  -n, --no-nonlin          pinhole + distortion only (overrides \"nonlin\")\n"
            "  -t, --template           print an example VIEWS file and exit\n"
            "  -o, --output FILE        result (default - = stdout)\n"
            "  -w, --write-config FILE  also write CONFIG with \"lens\" and \"psd.nonlin\" "
            "replaced\n"
            "  -h, --help               this text\n"
            "exit codes: 0 ok, 2 usage, 3 config, 4 input/output, 6 calibration failed\n");
}

/* read VIEWS: template (n) and impacts (nv * n); returns exit code */
static int intr_read(const char *path, double (**tpl)[2], size_t *n, double (**imp)[2],
                     size_t *nv, int *nonlin, double *f0)
{
    psdrx_json_error je;
    yyjson_doc *doc = psdrx_json_read_file(path, &je);
    if (!doc) {
        fprintf(stderr, "psdrx calibrate-intrinsics: %s: %s (line %zu)\n", path, je.msg,
                je.line);
        return PSDRX_EXIT_IO;
    }
    int rc = PSDRX_EXIT_IO;
    yyjson_val *root = yyjson_doc_get_root(doc);
    yyjson_val *t = yyjson_obj_get(root, "template"), *vs = yyjson_obj_get(root, "views");
    yyjson_val *nl = yyjson_obj_get(root, "nonlin"), *f = yyjson_obj_get(root, "f0_mm");
    if (!yyjson_is_arr(t) || !yyjson_is_arr(vs)) {
        fprintf(stderr, "psdrx calibrate-intrinsics: %s: keys \"template\" and \"views\" must be "
                        "arrays\n",
                path);
        goto out;
    }
    if (nl && !yyjson_is_bool(nl)) {
        fprintf(stderr, "psdrx calibrate-intrinsics: %s: \"nonlin\" must be true or false\n",
                path);
        goto out;
    }
    if (nl)
        *nonlin = yyjson_is_true(nl);
    if (f && (!psdrx_json_get_finite(f, f0) || !(*f0 > 0.0))) {
        fprintf(stderr, "psdrx calibrate-intrinsics: %s: \"f0_mm\" must be a positive number\n",
                path);
        goto out;
    }
    *n = yyjson_arr_size(t);
    *nv = yyjson_arr_size(vs);
    *tpl = calloc(*n ? *n : 1, sizeof **tpl);
    *imp = calloc((*n) * (*nv) > 0 ? (*n) * (*nv) : 1, sizeof **imp);
    if (!*tpl || !*imp) {
        rc = PSDRX_EXIT_INTERNAL;
        goto out;
    }
    for (size_t i = 0; i < *n; i++) {
        yyjson_val *a = yyjson_arr_get(t, i);
        if (!yyjson_is_arr(a) || yyjson_arr_size(a) != 2 ||
            !psdrx_json_get_finite(yyjson_arr_get(a, 0), &(*tpl)[i][0]) ||
            !psdrx_json_get_finite(yyjson_arr_get(a, 1), &(*tpl)[i][1])) {
            fprintf(stderr, "psdrx calibrate-intrinsics: %s: template[%zu] must be an array of "
                            "2 finite numbers\n",
                    path, i);
            goto out;
        }
    }
    for (size_t v = 0; v < *nv; v++) {
        yyjson_val *ia = yyjson_obj_get(yyjson_arr_get(vs, v), "impact");
        if (!yyjson_is_arr(ia)) {
            fprintf(stderr, "psdrx calibrate-intrinsics: %s: views[%zu].impact must be an "
                            "array\n",
                    path, v);
            goto out;
        }
        if (yyjson_arr_size(ia) != *n) {
            fprintf(stderr, "psdrx calibrate-intrinsics: %s: views[%zu] has %zu impacts for %zu "
                            "template LEDs (every LED must be seen in every view)\n",
                    path, v, yyjson_arr_size(ia), *n);
            goto out;
        }
        for (size_t i = 0; i < *n; i++) {
            yyjson_val *a = yyjson_arr_get(ia, i);
            double *dst = (*imp)[v * *n + i];
            if (!yyjson_is_arr(a) || yyjson_arr_size(a) != 2 ||
                !psdrx_json_get_finite(yyjson_arr_get(a, 0), &dst[0]) ||
                !psdrx_json_get_finite(yyjson_arr_get(a, 1), &dst[1])) {
                fprintf(stderr, "psdrx calibrate-intrinsics: %s: views[%zu].impact[%zu] must be "
                                "an array of 2 finite numbers (LED missing or NaN)\n",
                        path, v, i);
                goto out;
            }
        }
    }
    rc = PSDRX_EXIT_OK;
out:
    yyjson_doc_free(doc);
    return rc;
}

int cmd_calibrate_intrinsics(int argc, char **argv)
{
    static const struct option extra[] = {{"views", required_argument, NULL, 'V'},
                                          {"no-nonlin", no_argument, NULL, 'n'},
                                          {"template", no_argument, NULL, 't'},
                                          {"write-config", required_argument, NULL, 'w'},
                                          {NULL, 0, NULL, 0}};
    cli_cmd cc = {.name = "calibrate-intrinsics", .usage = intr_usage,
                  .common = CLI_CONFIG | CLI_NEED_CONFIG | CLI_OUTPUT,
                  .need = "--config and --views are required"};
    path_opts po = {NULL, NULL, 0};
    int prc = cli_parse(&cc, argc, argv, extra, "V:ntw:", path_opt, &po);
    if (prc != CLI_GO_ON)
        return prc;
    if (!po.input)
        return cli_usage_error(&cc, cc.need);
    const char *cfg_path = cc.cfg_path, *views_path = po.input, *out_path = cc.out_path,
               *wcfg = po.wcfg;
    const int no_nonlin = po.no_nonlin;
    psdrx_config cfg;
    char err[512];
    if (psdrx_config_load(cfg_path, &cfg, err, sizeof err)) {
        fprintf(stderr, "psdrx calibrate-intrinsics: config error: %s\n", err);
        return PSDRX_EXIT_CONFIG;
    }
    double (*tpl)[2] = NULL, (*imp)[2] = NULL, f0 = 16.0, *vrms = NULL, (*poses)[6] = NULL;
    size_t n = 0, nv = 0;
    int nonlin = 1;
    int rc = intr_read(views_path, &tpl, &n, &imp, &nv, &nonlin, &f0);
    if (rc != PSDRX_EXIT_OK)
        goto out;
    if (no_nonlin)
        nonlin = 0;
    vrms = calloc(nv ? nv : 1, sizeof *vrms);
    poses = calloc(nv ? nv : 1, sizeof *poses);
    if (!vrms || !poses) {
        rc = PSDRX_EXIT_INTERNAL;
        goto out;
    }
    psdrx_intrinsics ic;
    char why[256];
    psdrx_status st = psdrx_calibrate_intrinsics(n, (const double (*)[2])tpl, nv,
                                                 (const double (*)[2])imp, cfg.model.psd.lx_mm,
                                                 cfg.model.psd.ly_mm, nonlin, f0, &ic, vrms,
                                                 poses, why, sizeof why);
    if (st != PSDRX_OK) {
        fprintf(stderr, "psdrx calibrate-intrinsics: %s: %s: %s (%zu views of %zu LEDs; need "
                        ">= %d non-parallel views of >= %d non-collinear LEDs)\n",
                views_path, psdrx_status_name(st), why, nv, n, PSDRX_INTR_MIN_VIEWS,
                PSDRX_INTR_MIN_POINTS);
        rc = PSDRX_EXIT_CALIB;
        goto out;
    }
    yyjson_mut_doc *res = yyjson_mut_doc_new(NULL);
    yyjson_mut_val *ro = res ? yyjson_mut_obj(res) : NULL;
    yyjson_mut_val *lens = res ? yyjson_mut_obj(res) : NULL;
    yyjson_mut_val *params = res ? yyjson_mut_arr(res) : NULL;
    yyjson_mut_val *views = res ? yyjson_mut_arr(res) : NULL;
    int ok = ro && lens && params && views;
    const char *lk[8] = {"f_mm", "fy_mm", "cx_mm", "cy_mm", "k1", "k2", "p1", "p2"};
    for (int i = 0; ok && i < 8; i++)
        ok = yyjson_mut_obj_add_real(res, lens, lk[i], ic.value[i]);
    for (int i = 0; ok && i < ic.n_params; i++) {
        yyjson_mut_val *e = yyjson_mut_obj(res);
        ok = e && yyjson_mut_obj_add_str(res, e, "name", psdrx_intr_param_name(i)) &&
             yyjson_mut_obj_add_real(res, e, "value", ic.value[i]) &&
             yyjson_mut_obj_add_real(res, e, "std", ic.std[i]) && yyjson_mut_arr_append(params, e);
    }
    for (size_t v = 0; ok && v < nv; v++) {
        yyjson_mut_val *e = yyjson_mut_obj(res);
        ok = e && yyjson_mut_obj_add_real(res, e, "rms_um", vrms[v]) &&
             yyjson_mut_obj_add_val(res, e, "rvec", yyjson_mut_arr_with_real(res, poses[v], 3)) &&
             yyjson_mut_obj_add_val(res, e, "t_mm",
                                    yyjson_mut_arr_with_real(res, poses[v] + 3, 3)) &&
             yyjson_mut_arr_append(views, e);
    }
    yyjson_mut_val *nlv = ok ? yyjson_mut_arr_with_real(res, ic.nonlin, PSDRX_N_NONLIN) : NULL;
    if (ok) {
        yyjson_mut_doc_set_root(res, ro);
        ok = yyjson_mut_obj_add_val(res, ro, "lens", lens) &&
             (!ic.nonlin_fitted || yyjson_mut_obj_add_val(res, ro, "psd_nonlin", nlv)) &&
             yyjson_mut_obj_add_val(res, ro, "params", params) &&
             yyjson_mut_obj_add_real(res, ro, "rms_um", ic.rms_um) &&
             yyjson_mut_obj_add_real(res, ro, "max_um", ic.max_um) &&
             yyjson_mut_obj_add_val(res, ro, "views", views) &&
             yyjson_mut_obj_add_int(res, ro, "n_views", (int64_t)nv) &&
             yyjson_mut_obj_add_int(res, ro, "n_points", (int64_t)n) &&
             yyjson_mut_obj_add_int(res, ro, "n_iter", ic.n_iter) &&
             yyjson_mut_obj_add_str(res, ro, "init", ic.init_zhang ? "zhang" : "centre");
    }
    /* the config's "lens" and "psd" (with "nonlin" set or removed), copied before emit */
    yyjson_mut_doc *cdoc = ok && wcfg ? yyjson_mut_doc_new(NULL) : NULL;
    yyjson_mut_val *lcopy = cdoc ? yyjson_mut_val_mut_copy(cdoc, lens) : NULL;
    yyjson_mut_val *pobj = cdoc ? yyjson_mut_obj(cdoc) : NULL;
    if (pobj) {
        ok = yyjson_mut_obj_add_real(cdoc, pobj, "lx_mm", cfg.model.psd.lx_mm) &&
             yyjson_mut_obj_add_real(cdoc, pobj, "ly_mm", cfg.model.psd.ly_mm) &&
             (!ic.nonlin_fitted ||
              yyjson_mut_obj_add_val(cdoc, pobj, "nonlin",
                                     yyjson_mut_arr_with_real(cdoc, ic.nonlin, PSDRX_N_NONLIN)));
    }
    if (!ok || (wcfg && (!lcopy || !pobj))) {
        fprintf(stderr, "psdrx calibrate-intrinsics: out of memory\n");
        yyjson_mut_doc_free(res);
        yyjson_mut_doc_free(cdoc);
        rc = PSDRX_EXIT_INTERNAL;
        goto out;
    }
    rc = emit(res, out_path, "calibrate-intrinsics");
    if (rc == PSDRX_EXIT_OK && wcfg) {
        rc = update_config(cfg_path, wcfg, "lens", lcopy, "calibrate-intrinsics");
        if (rc == PSDRX_EXIT_OK)
            rc = update_config(wcfg, wcfg, "psd", pobj, "calibrate-intrinsics");
    }
    yyjson_mut_doc_free(cdoc);
out:
    free(tpl);
    free(imp);
    free(vrms);
    free(poses);
    return rc;
}
