/* psdrx calibrate-plane / calibrate-electrical. */
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "psdrx/config.h"

#define JSON_FLAGS (JSON_REAL_PRECISION(17) | JSON_INDENT(2))

static json_t *vec_json(const double *v, size_t n)
{
    json_t *a = json_array();
    for (size_t i = 0; i < n; i++)
        json_array_append_new(a, json_real(v[i]));
    return a;
}

/* Write obj (stolen) to path ("-" stdout). Returns exit code. */
static int emit(json_t *obj, const char *path, const char *who)
{
    int rc = PSDRX_EXIT_OK;
    FILE *f = cli_open(path, "w", "output");
    if (!f) {
        json_decref(obj);
        return PSDRX_EXIT_IO;
    }
    if (json_dumpf(obj, f, JSON_FLAGS) != 0 || fputc('\n', f) == EOF || fflush(f) != 0) {
        fprintf(stderr, "psdrx %s: write error on \"%s\"\n", who, path);
        rc = PSDRX_EXIT_IO;
    }
    if (f != stdout && fclose(f) != 0)
        rc = PSDRX_EXIT_IO;
    json_decref(obj);
    return rc;
}

/* Copy the config at cfg_path with one key replaced and write it to out_path. */
static int update_config(const char *cfg_path, const char *out_path, const char *key,
                         json_t *value, const char *who)
{
    json_error_t je;
    json_t *root = json_load_file(cfg_path, JSON_REJECT_DUPLICATES, &je);
    if (!root) {
        fprintf(stderr, "psdrx %s: cannot re-read \"%s\": %s\n", who, cfg_path, je.text);
        json_decref(value);
        return PSDRX_EXIT_CONFIG;
    }
    json_object_set_new(root, key, value);
    int rc = emit(root, out_path, who);
    return rc;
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
            "        \"max_residual_mm\", \"H\", \"n_points\"}; plane normalised |(A,B,C)| = 1, "
            "D <= 0.\n"
            "  -c, --config FILE        configuration (lens intrinsics are used)\n"
            "  -T, --template FILE      template measurements\n"
            "  -o, --output FILE        result (default - = stdout)\n"
            "  -w, --write-config FILE  also write CONFIG with \"plane\" replaced\n"
            "  -h, --help               this text\n"
            "exit codes: 0 ok, 2 usage, 3 config, 4 input/output, 6 calibration failed\n");
}

int cmd_calibrate_plane(int argc, char **argv)
{
    static const struct option opts[] = {{"config", required_argument, NULL, 'c'},
                                         {"template", required_argument, NULL, 'T'},
                                         {"output", required_argument, NULL, 'o'},
                                         {"write-config", required_argument, NULL, 'w'},
                                         {"help", no_argument, NULL, 'h'},
                                         {NULL, 0, NULL, 0}};
    const char *cfg_path = NULL, *tpl_path = NULL, *out_path = "-", *wcfg = NULL;
    int o;
    optind = 1;
    while ((o = getopt_long(argc, argv, "c:T:o:w:h", opts, NULL)) != -1) {
        switch (o) {
        case 'c': cfg_path = optarg; break;
        case 'T': tpl_path = optarg; break;
        case 'o': out_path = optarg; break;
        case 'w': wcfg = optarg; break;
        case 'h': plane_usage(stdout); return PSDRX_EXIT_OK;
        default: plane_usage(stderr); return PSDRX_EXIT_USAGE;
        }
    }
    if (optind != argc || !cfg_path || !tpl_path) {
        fprintf(stderr, "psdrx calibrate-plane: --config and --template are required\n");
        plane_usage(stderr);
        return PSDRX_EXIT_USAGE;
    }
    psdrx_config cfg;
    char err[512];
    if (psdrx_config_load(cfg_path, &cfg, err, sizeof err)) {
        fprintf(stderr, "psdrx calibrate-plane: config error: %s\n", err);
        return PSDRX_EXIT_CONFIG;
    }
    json_error_t je;
    json_t *root = json_load_file(tpl_path, JSON_REJECT_DUPLICATES, &je);
    if (!root) {
        fprintf(stderr, "psdrx calibrate-plane: %s: %s (line %d)\n", tpl_path, je.text, je.line);
        return PSDRX_EXIT_IO;
    }
    json_t *pts = json_object_get(root, "points");
    if (!json_is_array(pts)) {
        fprintf(stderr, "psdrx calibrate-plane: %s: key \"points\" must be an array\n", tpl_path);
        json_decref(root);
        return PSDRX_EXIT_IO;
    }
    size_t n = json_array_size(pts);
    double (*txy)[2] = calloc(n ? n : 1, sizeof *txy);
    double (*ixy)[2] = calloc(n ? n : 1, sizeof *ixy);
    int rc = PSDRX_EXIT_OK;
    if (!txy || !ixy) {
        rc = PSDRX_EXIT_INTERNAL;
        goto out;
    }
    for (size_t i = 0; i < n; i++) {
        json_t *p = json_array_get(pts, i);
        const char *keys[2] = {"template", "impact"};
        double *dst[2] = {txy[i], ixy[i]};
        for (int k = 0; k < 2; k++) {
            json_t *a = json_is_object(p) ? json_object_get(p, keys[k]) : NULL;
            if (!json_is_array(a) || json_array_size(a) != 2 ||
                !json_is_number(json_array_get(a, 0)) || !json_is_number(json_array_get(a, 1))) {
                fprintf(stderr,
                        "psdrx calibrate-plane: %s: points[%zu].%s must be an array of 2 "
                        "numbers\n",
                        tpl_path, i, keys[k]);
                rc = PSDRX_EXIT_IO;
                goto out;
            }
            dst[k][0] = json_number_value(json_array_get(a, 0));
            dst[k][1] = json_number_value(json_array_get(a, 1));
        }
    }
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
    json_t *res = json_object();
    json_object_set_new(res, "plane", vec_json(cal.plane, 4));
    json_t *R = json_array(), *H = json_array();
    for (int i = 0; i < 3; i++) {
        json_array_append_new(R, vec_json(cal.R[i], 3));
        json_array_append_new(H, vec_json(cal.H[i], 3));
    }
    json_object_set_new(res, "R", R);
    json_object_set_new(res, "t", vec_json(cal.t, 3));
    json_object_set_new(res, "rms_residual_mm", json_real(cal.rms_residual_mm));
    json_object_set_new(res, "max_residual_mm", json_real(cal.max_residual_mm));
    json_object_set_new(res, "rms_reproj_mm", json_real(cal.rms_reproj_mm));
    json_object_set_new(res, "H", H);
    json_object_set_new(res, "n_points", json_integer((json_int_t)n));
    rc = emit(res, out_path, "calibrate-plane");
    if (rc == PSDRX_EXIT_OK && wcfg)
        rc = update_config(cfg_path, wcfg, "plane", vec_json(cal.plane, 4), "calibrate-plane");
out:
    free(txy);
    free(ixy);
    json_decref(root);
    return rc;
}

/* Load the "v" arrays of a JSON-lines capture. Returns count, or (size_t)-1 on error. */
static size_t load_capture(const char *path, double (**out)[PSDRX_NCH])
{
    FILE *f = cli_open(path, "r", "capture");
    if (!f)
        return (size_t)-1;
    size_t n = 0, cap = 0;
    double (*v)[PSDRX_NCH] = NULL;
    char *line = NULL;
    size_t lcap = 0;
    ssize_t len;
    unsigned long lineno = 0;
    while ((len = getline(&line, &lcap, f)) >= 0) {
        lineno++;
        json_error_t je;
        json_t *r = json_loadb(line, (size_t)len, 0, &je);
        json_t *a = r ? json_object_get(r, "v") : NULL;
        int ok = json_is_array(a) && json_array_size(a) == PSDRX_NCH;
        double tmp[PSDRX_NCH];
        for (size_t i = 0; ok && i < PSDRX_NCH; i++) {
            json_t *e = json_array_get(a, i);
            ok = json_is_number(e) && isfinite(json_number_value(e));
            if (ok)
                tmp[i] = json_number_value(e);
        }
        json_decref(r);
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

int cmd_calibrate_electrical(int argc, char **argv)
{
    static const struct option opts[] = {{"dark", required_argument, NULL, 'd'},
                                         {"flat", required_argument, NULL, 'f'},
                                         {"mode", required_argument, NULL, 'm'},
                                         {"output", required_argument, NULL, 'o'},
                                         {"config", required_argument, NULL, 'c'},
                                         {"write-config", required_argument, NULL, 'w'},
                                         {"help", no_argument, NULL, 'h'},
                                         {NULL, 0, NULL, 0}};
    const char *dark_p = NULL, *flat_p = NULL, *out_path = "-", *cfg_path = NULL, *wcfg = NULL;
    int o;
    psdrx_capture_mode mode = PSDRX_CAPTURE_ADC;
    optind = 1;
    while ((o = getopt_long(argc, argv, "d:f:m:o:c:w:h", opts, NULL)) != -1) {
        switch (o) {
        case 'd': dark_p = optarg; break;
        case 'f': flat_p = optarg; break;
        case 'm':
            if (!strcmp(optarg, "adc"))
                mode = PSDRX_CAPTURE_ADC;
            else if (!strcmp(optarg, "linear"))
                mode = PSDRX_CAPTURE_LINEAR;
            else if (!strcmp(optarg, "rms"))
                mode = PSDRX_CAPTURE_RMS;
            else {
                fprintf(stderr, "psdrx calibrate-electrical: --mode must be adc, linear or rms\n");
                return PSDRX_EXIT_USAGE;
            }
            break;
        case 'o': out_path = optarg; break;
        case 'c': cfg_path = optarg; break;
        case 'w': wcfg = optarg; break;
        case 'h': elec_usage(stdout); return PSDRX_EXIT_OK;
        default: elec_usage(stderr); return PSDRX_EXIT_USAGE;
        }
    }
    if (optind != argc || !dark_p || !flat_p || (wcfg && !cfg_path)) {
        fprintf(stderr, "psdrx calibrate-electrical: --dark and --flat are required "
                        "(--write-config needs --config)\n");
        elec_usage(stderr);
        return PSDRX_EXIT_USAGE;
    }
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
    if (st != PSDRX_OK) {
        fprintf(stderr,
                "psdrx calibrate-electrical: %s: %s (dark %zu, flat %zu records; every "
                "channel of the flat field must exceed the dark level)\n",
                psdrx_status_name(st), psdrx_status_message(st), nd, nf);
        return PSDRX_EXIT_CALIB;
    }
    json_t *e = json_object();
    json_object_set_new(e, "gain", vec_json(el.gain, 4));
    json_object_set_new(e, "offset", vec_json(el.offset, 4));
    json_object_set_new(e, "noise_floor", vec_json(el.noise_floor, 4));
    json_t *res = json_object();
    json_object_set(res, "electrical", e);
    json_object_set_new(res, "noise_var", vec_json(nvar, 4));
    json_object_set_new(res, "n_dark", json_integer((json_int_t)nd));
    json_object_set_new(res, "n_flat", json_integer((json_int_t)nf));
    int rc = emit(res, out_path, "calibrate-electrical");
    if (rc == PSDRX_EXIT_OK && wcfg)
        rc = update_config(cfg_path, wcfg, "electrical", json_incref(e), "calibrate-electrical");
    json_decref(e);
    return rc;
}
