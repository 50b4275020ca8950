/* psdrx bearing / locate / pcpa-calibrate: the PCPA subcommands (docs/pcpa.md).
 * The math is in src/pcpa.c; this file holds the PCPA.json parser and the JSON-lines I/O. */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "psdrx/pcpa.h"

/* exit codes: the same values as sw_arm/cli/cli.h (kept local so that this file links
 * without the dispatcher) */
enum {
    EX_OK = 0,
    EX_INTERNAL = 1,
    EX_USAGE = 2,
    EX_CONFIG = 3,
    EX_IO = 4,
    EX_RECORDS = 5,
    EX_CALIB = 6,
};

typedef enum { METHOD_LS = 0, METHOD_FD = 1 } pcpa_method;

typedef struct {
    size_t n;                              /* channels */
    pcpa_method method;
    int has_cal;
    psdrx_pcpa_cal cal;
    size_t nb;                             /* beacons */
    long long id[PSDRX_PCPA_MAX_BEACONS];
    double bx[PSDRX_PCPA_MAX_BEACONS], by[PSDRX_PCPA_MAX_BEACONS];
    int robust;
    double inlier_deg;
} pcpa_config;

static FILE *open_file(const char *path, const char *mode, const char *cmd, const char *what)
{
    if (!strcmp(path, "-"))
        return mode[0] == 'r' ? stdin : stdout;
    FILE *f = fopen(path, mode);
    if (!f)
        fprintf(stderr, "psdrx %s: cannot open %s \"%s\": %s\n", cmd, what, path,
                strerror(errno));
    return f;
}

static void close_file(FILE *f)
{
    if (f && f != stdin && f != stdout && f != stderr)
        fclose(f);
}

static int parse_method(const char *s, pcpa_method *m)
{
    if (!strcmp(s, "ls"))
        *m = METHOD_LS;
    else if (!strcmp(s, "fd"))
        *m = METHOD_FD;
    else
        return -1;
    return 0;
}

/* calibration object {"m": M, "R": [[M numbers] x N]} -> cal */
static int parse_calibration(json_t *c, size_t n, psdrx_pcpa_cal *cal, char *err, size_t el)
{
    json_t *r = json_object_get(c, "R");
    if (!json_is_array(r) || json_array_size(r) != n) {
        snprintf(err, el, "calibration.R must be an array of %zu rows (one per channel)", n);
        return -1;
    }
    size_t m = json_array_size(json_array_get(r, 0));
    json_t *mj = json_object_get(c, "m");
    if (mj && (!json_is_integer(mj) || (size_t)json_integer_value(mj) != m)) {
        snprintf(err, el, "calibration.m does not match the row length %zu", m);
        return -1;
    }
    if (m < 3 || m > PSDRX_PCPA_MAX_M) {
        snprintf(err, el, "calibration rows must have 3..%d columns", PSDRX_PCPA_MAX_M);
        return -1;
    }
    double *buf = malloc(n * m * sizeof(double));
    if (!buf) {
        snprintf(err, el, "out of memory");
        return -1;
    }
    for (size_t i = 0; i < n; i++) {
        json_t *row = json_array_get(r, i);
        if (!json_is_array(row) || json_array_size(row) != m) {
            snprintf(err, el, "calibration.R row %zu must have %zu numbers", i, m);
            free(buf);
            return -1;
        }
        for (size_t j = 0; j < m; j++) {
            json_t *x = json_array_get(row, j);
            if (!json_is_number(x)) {
                snprintf(err, el, "calibration.R[%zu][%zu] is not a number", i, j);
                free(buf);
                return -1;
            }
            buf[i * m + j] = json_number_value(x);
        }
    }
    psdrx_pcpa_status st = psdrx_pcpa_cal_init(cal, n, m, buf);
    free(buf);
    if (st != PSDRX_PCPA_OK) {
        snprintf(err, el, "calibration matrix rejected: %s", psdrx_pcpa_status_message(st));
        return -1;
    }
    return 0;
}

/* load PCPA.json (schema: docs/pcpa.md); need_cal: the LS calibration is required */
static int load_config(const char *path, pcpa_config *cfg, char *err, size_t el)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->n = 16;
    cfg->method = METHOD_LS;
    cfg->robust = 0;
    cfg->inlier_deg = 3.0;
    json_error_t je;
    json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &je);
    if (!root) {
        snprintf(err, el, "%.300s:%d: %.150s", path, je.line, je.text);
        return -1;
    }
    int rc = -1;
    if (!json_is_object(root)) {
        snprintf(err, el, "%s: top level must be an object", path);
        goto out;
    }
    json_t *n = json_object_get(root, "n_channels");
    if (n) {
        if (!json_is_integer(n) || json_integer_value(n) < 3 ||
            json_integer_value(n) > PSDRX_PCPA_MAX_CH) {
            snprintf(err, el, "n_channels must be an integer in 3..%d", PSDRX_PCPA_MAX_CH);
            goto out;
        }
        cfg->n = (size_t)json_integer_value(n);
    }
    json_t *m = json_object_get(root, "method");
    if (m && (!json_is_string(m) || parse_method(json_string_value(m), &cfg->method))) {
        snprintf(err, el, "method must be \"ls\" or \"fd\"");
        goto out;
    }
    json_t *c = json_object_get(root, "calibration");
    if (c && json_is_string(c)) {
        /* path relative to the config file's directory */
        char p[4096];
        const char *cp = json_string_value(c);
        const char *slash = strrchr(path, '/');
        if (cp[0] != '/' && slash)
            snprintf(p, sizeof p, "%.*s/%s", (int)(slash - path), path, cp);
        else
            snprintf(p, sizeof p, "%s", cp);
        json_t *cf = json_load_file(p, JSON_REJECT_DUPLICATES, &je);
        if (!cf) {
            snprintf(err, el, "calibration file %.300s:%d: %.150s", p, je.line, je.text);
            goto out;
        }
        int r = parse_calibration(cf, cfg->n, &cfg->cal, err, el);
        json_decref(cf);
        if (r)
            goto out;
        cfg->has_cal = 1;
    } else if (c && json_is_object(c)) {
        if (parse_calibration(c, cfg->n, &cfg->cal, err, el))
            goto out;
        cfg->has_cal = 1;
    } else if (c) {
        snprintf(err, el, "calibration must be an object or a file name");
        goto out;
    }
    json_t *b = json_object_get(root, "beacons");
    if (b) {
        if (!json_is_array(b) || json_array_size(b) > PSDRX_PCPA_MAX_BEACONS) {
            snprintf(err, el, "beacons must be an array of at most %d objects",
                     PSDRX_PCPA_MAX_BEACONS);
            goto out;
        }
        size_t i;
        json_t *e;
        json_array_foreach(b, i, e)
        {
            json_t *id = json_object_get(e, "id"), *x = json_object_get(e, "x"),
                   *y = json_object_get(e, "y");
            if (!json_is_integer(id) || !json_is_number(x) || !json_is_number(y)) {
                snprintf(err, el, "beacons[%zu] needs integer \"id\" and numbers \"x\", \"y\" [m]",
                         i);
                goto out;
            }
            for (size_t q = 0; q < i; q++)
                if (cfg->id[q] == json_integer_value(id)) {
                    snprintf(err, el, "beacons[%zu]: duplicate id %lld", i,
                             (long long)json_integer_value(id));
                    goto out;
                }
            cfg->id[i] = json_integer_value(id);
            cfg->bx[i] = json_number_value(x);
            cfg->by[i] = json_number_value(y);
        }
        cfg->nb = json_array_size(b);
    }
    json_t *l = json_object_get(root, "locate");
    if (l) {
        json_t *rb = json_object_get(l, "robust"), *th = json_object_get(l, "inlier_deg");
        if (!json_is_object(l) || (rb && !json_is_boolean(rb)) ||
            (th && (!json_is_number(th) || !(json_number_value(th) > 0.0)))) {
            snprintf(err, el, "locate must be {\"robust\": bool, \"inlier_deg\": > 0}");
            goto out;
        }
        if (rb)
            cfg->robust = json_is_true(rb);
        if (th)
            cfg->inlier_deg = json_number_value(th);
    }
    rc = 0;
out:
    json_decref(root);
    if (rc && cfg->has_cal) {
        psdrx_pcpa_cal_free(&cfg->cal);
        cfg->has_cal = 0;
    }
    return rc;
}

static void free_config(pcpa_config *cfg)
{
    if (cfg->has_cal)
        psdrx_pcpa_cal_free(&cfg->cal);
    cfg->has_cal = 0;
}

/* print a double or null */
static void put_num(FILE *o, double v)
{
    if (isfinite(v))
        fprintf(o, "%.17g", v);
    else
        fputs("null", o);
}

static void strip(char *line, ssize_t *len)
{
    while (*len > 0 && (line[*len - 1] == '\n' || line[*len - 1] == '\r'))
        (*len)--;
}

/* common option parsing: -c config, -i input, -o output, -q, -h, plus extra options */
typedef struct {
    const char *cfg, *in, *out;
    int quiet, strict;
} io_opts;

/* ---------------------------------------------------------------- bearing */
static void bearing_usage(FILE *o)
{
    fprintf(o,
            "usage: psdrx bearing --config PCPA.json [--method ls|fd] [--input FILE|-] "
            "[--output FILE|-] [--strict] [--quiet]\n"
            "\n"
            "Reads one JSON object per line: {\"t\": 0.01, \"beacon\": 1, \"v\": [N amplitudes]}\n"
            "(channel n faces n*360/N deg) and writes one line per input line, in order:\n"
            "  {\"t\", \"beacon\", \"bearing_deg\" (sensor frame, [-180, 180)), \"method\", "
            "\"status\"}\n"
            "status: ok, bad_json, missing_field, bad_field, bad_input, no_signal "
            "(bearing_deg null unless ok).\n"
            "\n"
            "  -c, --config FILE   PCPA configuration (docs/pcpa.md); LS needs \"calibration\"\n"
            "  -m, --method M      ls (least squares, seed 2.3) or fd (first DFT harmonic, 2.4);\n"
            "                      default: the config's \"method\", else ls\n"
            "  -i, --input FILE    default - (stdin)     -o, --output FILE   default - (stdout)\n"
            "      --strict        exit 5 if any line is not ok\n"
            "  -q, --quiet         no per-line messages on stderr\n"
            "exit codes: 0 ok, 2 usage, 3 config, 4 input/output, 5 bad lines with --strict\n");
}

/* parse one bearing input line; returns status name or NULL when ok */
static const char *parse_bearing_line(const char *line, size_t len, size_t n, double *t,
                                      int *has_t, long long *beacon, int *has_b, double *v,
                                      char *msg, size_t ml)
{
    json_error_t je;
    *has_t = *has_b = 0;
    json_t *root = json_loadb(line, len, JSON_REJECT_DUPLICATES, &je);
    if (!root || !json_is_object(root)) {
        snprintf(msg, ml, "not a JSON object%s%s", root ? "" : ": ", root ? "" : je.text);
        json_decref(root);
        return "bad_json";
    }
    const char *st = NULL;
    json_t *jt = json_object_get(root, "t"), *jb = json_object_get(root, "beacon"),
           *jv = json_object_get(root, "v");
    if (json_is_number(jt)) {
        *t = json_number_value(jt);
        *has_t = 1;
    }
    if (json_is_integer(jb)) {
        *beacon = json_integer_value(jb);
        *has_b = 1;
    }
    if (!jt || !jb || !jv) {
        snprintf(msg, ml, "needs \"t\", \"beacon\" and \"v\"");
        st = "missing_field";
    } else if (!*has_t || !*has_b || !json_is_array(jv) || json_array_size(jv) != n) {
        snprintf(msg, ml, "\"t\" must be a number, \"beacon\" an integer, \"v\" %zu numbers", n);
        st = "bad_field";
    } else {
        for (size_t i = 0; i < n; i++) {
            json_t *x = json_array_get(jv, i);
            if (!json_is_number(x)) {
                snprintf(msg, ml, "v[%zu] is not a number", i);
                st = "bad_field";
                break;
            }
            v[i] = json_number_value(x);
        }
    }
    json_decref(root);
    return st;
}

int psdrx_cmd_bearing(int argc, char **argv)
{
    static const struct option opts[] = {
        {"config", required_argument, NULL, 'c'}, {"method", required_argument, NULL, 'm'},
        {"input", required_argument, NULL, 'i'},  {"output", required_argument, NULL, 'o'},
        {"strict", no_argument, NULL, 's'},       {"quiet", no_argument, NULL, 'q'},
        {"help", no_argument, NULL, 'h'},         {NULL, 0, NULL, 0}};
    io_opts io = {NULL, "-", "-", 0, 0};
    const char *method_s = NULL;
    int o;
    optind = 1;
    while ((o = getopt_long(argc, argv, "c:m:i:o:qh", opts, NULL)) != -1) {
        switch (o) {
        case 'c': io.cfg = optarg; break;
        case 'm': method_s = optarg; break;
        case 'i': io.in = optarg; break;
        case 'o': io.out = optarg; break;
        case 's': io.strict = 1; break;
        case 'q': io.quiet = 1; break;
        case 'h': bearing_usage(stdout); return EX_OK;
        default: bearing_usage(stderr); return EX_USAGE;
        }
    }
    if (optind != argc || !io.cfg) {
        fprintf(stderr, "psdrx bearing: %s\n",
                !io.cfg ? "--config is required" : "unexpected argument");
        bearing_usage(stderr);
        return EX_USAGE;
    }
    pcpa_config cfg;
    char err[512];
    if (load_config(io.cfg, &cfg, err, sizeof err)) {
        fprintf(stderr, "psdrx bearing: config error: %s\n", err);
        return EX_CONFIG;
    }
    if (method_s && parse_method(method_s, &cfg.method)) {
        fprintf(stderr, "psdrx bearing: --method must be ls or fd\n");
        free_config(&cfg);
        return EX_USAGE;
    }
    if (cfg.method == METHOD_LS && !cfg.has_cal) {
        fprintf(stderr, "psdrx bearing: config error: method ls needs \"calibration\" "
                        "(build it with psdrx pcpa-calibrate)\n");
        free_config(&cfg);
        return EX_CONFIG;
    }
    FILE *in = open_file(io.in, "r", "bearing", "input");
    FILE *out = in ? open_file(io.out, "w", "bearing", "output") : NULL;
    if (!in || !out) {
        close_file(in);
        free_config(&cfg);
        return EX_IO;
    }
    const char *mname = cfg.method == METHOD_LS ? "ls" : "fd";
    char *line = NULL;
    size_t cap = 0;
    ssize_t len;
    unsigned long long lineno = 0, nbad = 0;
    double v[PSDRX_PCPA_MAX_CH];
    char msg[256];
    while ((len = getline(&line, &cap, in)) >= 0) {
        lineno++;
        strip(line, &len);
        double t = 0.0, b = NAN;
        long long beacon = 0;
        int has_t, has_b;
        const char *st = parse_bearing_line(line, (size_t)len, cfg.n, &t, &has_t, &beacon,
                                            &has_b, v, msg, sizeof msg);
        if (!st) {
            psdrx_pcpa_status ps;
            if (cfg.method == METHOD_LS) {
                psdrx_pcpa_ls_result r;
                ps = psdrx_pcpa_bearing_ls(&cfg.cal, v, &r);
                b = r.bearing_deg;
            } else {
                psdrx_pcpa_fd_result r;
                ps = psdrx_pcpa_bearing_fd(cfg.n, v, &r);
                b = r.bearing_deg;
            }
            st = psdrx_pcpa_status_name(ps);
            if (ps != PSDRX_PCPA_OK) {
                snprintf(msg, sizeof msg, "%s", psdrx_pcpa_status_message(ps));
                b = NAN;
            }
        }
        if (strcmp(st, "ok")) {
            nbad++;
            b = NAN;
            if (!io.quiet)
                fprintf(stderr, "psdrx bearing: line %llu: %s: %s\n", lineno, st, msg);
        }
        fputs("{\"t\": ", out);
        put_num(out, has_t ? t : NAN);
        if (has_b)
            fprintf(out, ", \"beacon\": %lld", beacon);
        else
            fputs(", \"beacon\": null", out);
        fputs(", \"bearing_deg\": ", out);
        put_num(out, b);
        fprintf(out, ", \"method\": \"%s\", \"status\": \"%s\"}\n", mname, st);
    }
    int rc = EX_OK;
    if (ferror(in)) {
        fprintf(stderr, "psdrx bearing: read error on input \"%s\"\n", io.in);
        rc = EX_IO;
    }
    free(line);
    if ((fflush(out) != 0 || ferror(out)) && rc == EX_OK) {
        fprintf(stderr, "psdrx bearing: write error on output \"%s\"\n", io.out);
        rc = EX_IO;
    }
    if (nbad)
        fprintf(stderr, "psdrx bearing: %llu of %llu lines not ok\n", nbad, lineno);
    close_file(in);
    if (out != stdout && fclose(out) != 0 && rc == EX_OK)
        rc = EX_IO;
    free_config(&cfg);
    if (rc == EX_OK && io.strict && nbad)
        rc = EX_RECORDS;
    return rc;
}

/* ---------------------------------------------------------------- locate */
static void locate_usage(FILE *o)
{
    fprintf(o,
            "usage: psdrx locate --config PCPA.json [--robust|--no-robust] [--inlier-deg D] "
            "[--input FILE|-] [--output FILE|-] [--strict] [--quiet]\n"
            "\n"
            "Reads the output of psdrx bearing: {\"t\", \"beacon\", \"bearing_deg\", "
            "\"status\"} per line; consecutive\n"
            "lines with the same \"t\" are one instant. Lines whose status is not ok, or whose "
            "beacon is not in\n"
            "the config, are skipped. Writes one line per instant:\n"
            "  {\"t\", \"x\", \"y\" [m], \"heading_deg\", \"status\", \"n_beacons\", \"rms_deg\", "
            "\"outliers\": [ids]}\n"
            "status: ok, too_few, collinear, degenerate, no_convergence, no_consensus, "
            "bad_input, bad_json.\n"
            "\n"
            "  -c, --config FILE   PCPA configuration with \"beacons\" (docs/pcpa.md)\n"
            "      --robust        exhaustive RANSAC over 3-beacon subsets (default: the config's\n"
            "                      locate.robust, else off)\n"
            "      --no-robust     plain least squares over all beacons\n"
            "      --inlier-deg D  RANSAC inlier threshold [deg] (config default, else 3)\n"
            "  -i, --input FILE    default -     -o, --output FILE   default -\n"
            "      --strict        exit 5 if any instant is not ok\n"
            "  -q, --quiet         no per-line messages on stderr\n"
            "exit codes: 0 ok, 2 usage, 3 config, 4 input/output, 5 bad instants with --strict\n");
}

typedef struct {
    double t;
    size_t k;
    long long id[PSDRX_PCPA_MAX_BEACONS];
    double bx[PSDRX_PCPA_MAX_BEACONS], by[PSDRX_PCPA_MAX_BEACONS], b[PSDRX_PCPA_MAX_BEACONS];
    int bad_json;
} instant;

static int emit_instant(FILE *out, const instant *g, const pcpa_config *cfg, int quiet,
                        unsigned long long *nbad)
{
    psdrx_pcpa_pose pose;
    unsigned char inl[PSDRX_PCPA_MAX_BEACONS];
    psdrx_pcpa_status ps;
    memset(inl, 1, sizeof inl);
    if (cfg->robust)
        ps = psdrx_pcpa_locate_ransac(g->k, g->bx, g->by, g->b, cfg->inlier_deg, &pose, inl);
    else
        ps = psdrx_pcpa_locate(g->k, g->bx, g->by, g->b, &pose);
    const char *st = psdrx_pcpa_status_name(ps);
    fputs("{\"t\": ", out);
    put_num(out, g->t);
    if (ps == PSDRX_PCPA_OK) {
        fputs(", \"x\": ", out);
        put_num(out, pose.x);
        fputs(", \"y\": ", out);
        put_num(out, pose.y);
        fputs(", \"heading_deg\": ", out);
        put_num(out, pose.heading_deg);
    } else {
        (*nbad)++;
        if (!quiet)
            fprintf(stderr, "psdrx locate: t=%.17g: %s: %s\n", g->t, st,
                    psdrx_pcpa_status_message(ps));
        fputs(", \"x\": null, \"y\": null, \"heading_deg\": null", out);
    }
    fprintf(out, ", \"status\": \"%s\", \"n_beacons\": %zu, \"rms_deg\": ", st, g->k);
    put_num(out, ps == PSDRX_PCPA_OK ? pose.rms_deg : NAN);
    fputs(", \"outliers\": [", out);
    int first = 1;
    if (ps == PSDRX_PCPA_OK)
        for (size_t i = 0; i < g->k; i++)
            if (!inl[i]) {
                fprintf(out, first ? "%lld" : ", %lld", g->id[i]);
                first = 0;
            }
    fputs("]}\n", out);
    return 0;
}

int psdrx_cmd_locate(int argc, char **argv)
{
    static const struct option opts[] = {
        {"config", required_argument, NULL, 'c'}, {"input", required_argument, NULL, 'i'},
        {"output", required_argument, NULL, 'o'}, {"robust", no_argument, NULL, 'r'},
        {"no-robust", no_argument, NULL, 'n'},    {"inlier-deg", required_argument, NULL, 'd'},
        {"strict", no_argument, NULL, 's'},       {"quiet", no_argument, NULL, 'q'},
        {"help", no_argument, NULL, 'h'},         {NULL, 0, NULL, 0}};
    io_opts io = {NULL, "-", "-", 0, 0};
    int robust = -1, o;
    double inlier = NAN;
    optind = 1;
    while ((o = getopt_long(argc, argv, "c:i:o:qh", opts, NULL)) != -1) {
        switch (o) {
        case 'c': io.cfg = optarg; break;
        case 'i': io.in = optarg; break;
        case 'o': io.out = optarg; break;
        case 'r': robust = 1; break;
        case 'n': robust = 0; break;
        case 'd': {
            char *end;
            inlier = strtod(optarg, &end);
            if (*end || !(inlier > 0.0) || !isfinite(inlier)) {
                fprintf(stderr, "psdrx locate: --inlier-deg must be a number > 0\n");
                return EX_USAGE;
            }
            break;
        }
        case 's': io.strict = 1; break;
        case 'q': io.quiet = 1; break;
        case 'h': locate_usage(stdout); return EX_OK;
        default: locate_usage(stderr); return EX_USAGE;
        }
    }
    if (optind != argc || !io.cfg) {
        fprintf(stderr, "psdrx locate: %s\n",
                !io.cfg ? "--config is required" : "unexpected argument");
        locate_usage(stderr);
        return EX_USAGE;
    }
    pcpa_config cfg;
    char err[512];
    if (load_config(io.cfg, &cfg, err, sizeof err)) {
        fprintf(stderr, "psdrx locate: config error: %s\n", err);
        return EX_CONFIG;
    }
    if (cfg.nb < 3) {
        fprintf(stderr, "psdrx locate: config error: \"beacons\" must list >= 3 beacons\n");
        free_config(&cfg);
        return EX_CONFIG;
    }
    if (robust >= 0)
        cfg.robust = robust;
    if (isfinite(inlier))
        cfg.inlier_deg = inlier;
    FILE *in = open_file(io.in, "r", "locate", "input");
    FILE *out = in ? open_file(io.out, "w", "locate", "output") : NULL;
    if (!in || !out) {
        close_file(in);
        free_config(&cfg);
        return EX_IO;
    }
    char *line = NULL;
    size_t cap = 0;
    ssize_t len;
    unsigned long long lineno = 0, nbad = 0, ninst = 0;
    instant g;
    int open = 0;
    while ((len = getline(&line, &cap, in)) >= 0) {
        lineno++;
        strip(line, &len);
        json_error_t je;
        json_t *root = json_loadb(line, (size_t)len, JSON_REJECT_DUPLICATES, &je);
        json_t *jt = root ? json_object_get(root, "t") : NULL;
        if (!root || !json_is_object(root) || !json_is_number(jt)) {
            if (!io.quiet)
                fprintf(stderr, "psdrx locate: line %llu: bad_json: needs an object with a "
                                "numeric \"t\"; skipped\n",
                        lineno);
            json_decref(root);
            continue;
        }
        double t = json_number_value(jt);
        if (open && t != g.t) {
            emit_instant(out, &g, &cfg, io.quiet, &nbad);
            ninst++;
            open = 0;
        }
        if (!open) {
            memset(&g, 0, sizeof g);
            g.t = t;
            open = 1;
        }
        json_t *jb = json_object_get(root, "beacon"), *jd = json_object_get(root, "bearing_deg"),
               *js = json_object_get(root, "status");
        const char *why = NULL;
        if (js && (!json_is_string(js) || strcmp(json_string_value(js), "ok")))
            why = "status not ok";
        else if (!json_is_integer(jb) || !json_is_number(jd))
            why = "needs integer \"beacon\" and numeric \"bearing_deg\"";
        size_t bi = cfg.nb;
        if (!why) {
            for (bi = 0; bi < cfg.nb; bi++)
                if (cfg.id[bi] == json_integer_value(jb))
                    break;
            if (bi == cfg.nb)
                why = "beacon not in the config";
        }
        if (!why)
            for (size_t q = 0; q < g.k; q++)
                if (g.id[q] == json_integer_value(jb))
                    why = "beacon repeated within the instant";
        if (!why && g.k >= PSDRX_PCPA_MAX_BEACONS)
            why = "too many beacons in one instant";
        if (why) {
            if (!io.quiet)
                fprintf(stderr, "psdrx locate: line %llu: %s; skipped\n", lineno, why);
        } else {
            g.id[g.k] = cfg.id[bi];
            g.bx[g.k] = cfg.bx[bi];
            g.by[g.k] = cfg.by[bi];
            g.b[g.k] = json_number_value(jd);
            g.k++;
        }
        json_decref(root);
    }
    if (open) {
        emit_instant(out, &g, &cfg, io.quiet, &nbad);
        ninst++;
    }
    int rc = EX_OK;
    if (ferror(in))
        rc = EX_IO;
    free(line);
    if ((fflush(out) != 0 || ferror(out)) && rc == EX_OK)
        rc = EX_IO;
    if (rc != EX_OK)
        fprintf(stderr, "psdrx locate: input/output error\n");
    if (nbad)
        fprintf(stderr, "psdrx locate: %llu of %llu instants not ok\n", nbad, ninst);
    close_file(in);
    if (out != stdout && fclose(out) != 0 && rc == EX_OK)
        rc = EX_IO;
    free_config(&cfg);
    if (rc == EX_OK && io.strict && nbad)
        rc = EX_RECORDS;
    return rc;
}

/* ---------------------------------------------------------------- pcpa-calibrate */
static void calib_usage(FILE *o)
{
    fprintf(o,
            "usage: psdrx pcpa-calibrate --config PCPA.json [--m M] [--beacon-deg B] "
            "[--max-gap-deg G] [--input FILE|-] [--output FILE|-]\n"
            "\n"
            "Builds the LS calibration matrix R (N x M) from a rotation capture: one JSON "
            "object per line,\n"
            "  {\"angle_deg\": turntable angle (CCW), \"v\": [N amplitudes]}  or  "
            "{\"bearing_deg\": sensor-frame bearing, \"v\": [...]}\n"
            "of one reference beacon at world azimuth B (bearing = B - angle). Repeated angles "
            "are averaged,\n"
            "columns interpolated linearly at m*360/M, R scaled to a largest entry of 1. Writes "
            "{\"m\": M, \"n\": N, \"R\": [[...]]},\n"
            "usable as the config's \"calibration\" (inline or as a file name).\n"
            "\n"
            "  -c, --config FILE     PCPA configuration (for n_channels)\n"
            "      --m M             calibration columns (default 360)\n"
            "      --beacon-deg B    world azimuth of the reference beacon (default 0)\n"
            "      --max-gap-deg G   largest allowed gap between capture bearings (default 10)\n"
            "  -i, --input FILE      default -      -o, --output FILE   default -\n"
            "exit codes: 0 ok, 2 usage, 3 config, 4 input/output, 6 calibration failed\n");
}

int psdrx_cmd_pcpa_calibrate(int argc, char **argv)
{
    static const struct option opts[] = {
        {"config", required_argument, NULL, 'c'}, {"input", required_argument, NULL, 'i'},
        {"output", required_argument, NULL, 'o'}, {"m", required_argument, NULL, 'M'},
        {"beacon-deg", required_argument, NULL, 'b'},
        {"max-gap-deg", required_argument, NULL, 'g'},
        {"help", no_argument, NULL, 'h'},         {NULL, 0, NULL, 0}};
    io_opts io = {NULL, "-", "-", 0, 0};
    long m = 360;
    double beacon_deg = 0.0, max_gap = 10.0;
    int o;
    char *end;
    optind = 1;
    while ((o = getopt_long(argc, argv, "c:i:o:h", opts, NULL)) != -1) {
        switch (o) {
        case 'c': io.cfg = optarg; break;
        case 'i': io.in = optarg; break;
        case 'o': io.out = optarg; break;
        case 'M':
            m = strtol(optarg, &end, 10);
            if (*end || m < 3 || m > PSDRX_PCPA_MAX_M) {
                fprintf(stderr, "psdrx pcpa-calibrate: --m must be an integer in 3..%d\n",
                        PSDRX_PCPA_MAX_M);
                return EX_USAGE;
            }
            break;
        case 'b':
            beacon_deg = strtod(optarg, &end);
            if (*end || !isfinite(beacon_deg)) {
                fprintf(stderr, "psdrx pcpa-calibrate: --beacon-deg must be a number\n");
                return EX_USAGE;
            }
            break;
        case 'g':
            max_gap = strtod(optarg, &end);
            if (*end || !(max_gap > 0.0) || !isfinite(max_gap)) {
                fprintf(stderr, "psdrx pcpa-calibrate: --max-gap-deg must be a number > 0\n");
                return EX_USAGE;
            }
            break;
        case 'h': calib_usage(stdout); return EX_OK;
        default: calib_usage(stderr); return EX_USAGE;
        }
    }
    if (optind != argc || !io.cfg) {
        fprintf(stderr, "psdrx pcpa-calibrate: %s\n",
                !io.cfg ? "--config is required" : "unexpected argument");
        calib_usage(stderr);
        return EX_USAGE;
    }
    pcpa_config cfg;
    char err[512];
    if (load_config(io.cfg, &cfg, err, sizeof err)) {
        fprintf(stderr, "psdrx pcpa-calibrate: config error: %s\n", err);
        return EX_CONFIG;
    }
    size_t n = cfg.n;
    free_config(&cfg);
    FILE *in = open_file(io.in, "r", "pcpa-calibrate", "input");
    if (!in)
        return EX_IO;
    size_t cap_n = 0, cnt = 0;
    double *bear = NULL, *vec = NULL;
    char *line = NULL;
    size_t cap = 0;
    ssize_t len;
    unsigned long long lineno = 0;
    int rc = EX_OK;
    while ((len = getline(&line, &cap, in)) >= 0) {
        lineno++;
        strip(line, &len);
        if (len == 0)
            continue;
        json_error_t je;
        json_t *root = json_loadb(line, (size_t)len, JSON_REJECT_DUPLICATES, &je);
        json_t *ja = root ? json_object_get(root, "angle_deg") : NULL;
        json_t *jbr = root ? json_object_get(root, "bearing_deg") : NULL;
        json_t *jv = root ? json_object_get(root, "v") : NULL;
        int ok = root && json_is_object(root) && (json_is_number(ja) != json_is_number(jbr)) &&
                 json_is_array(jv) && json_array_size(jv) == n;
        if (ok && cnt == cap_n) {
            size_t nc = cap_n ? 2 * cap_n : 1024;
            double *nb = realloc(bear, nc * sizeof(double));
            if (nb)
                bear = nb;
            double *nv = nb ? realloc(vec, nc * n * sizeof(double)) : NULL;
            if (nv)
                vec = nv;
            if (!nb || !nv) {
                json_decref(root);
                fprintf(stderr, "psdrx pcpa-calibrate: out of memory\n");
                rc = EX_INTERNAL;
                break;
            }
            cap_n = nc;
        }
        for (size_t i = 0; ok && i < n; i++) {
            json_t *x = json_array_get(jv, i);
            if (!json_is_number(x))
                ok = 0;
            else
                vec[cnt * n + i] = json_number_value(x);
        }
        if (!ok) {
            fprintf(stderr,
                    "psdrx pcpa-calibrate: line %llu: needs {\"angle_deg\" or \"bearing_deg\", "
                    "\"v\": [%zu numbers]}\n",
                    lineno, n);
            json_decref(root);
            rc = EX_CALIB;
            break;
        }
        bear[cnt] = json_is_number(ja) ? beacon_deg - json_number_value(ja)
                                       : json_number_value(jbr);
        cnt++;
        json_decref(root);
    }
    free(line);
    if (rc == EX_OK && ferror(in)) {
        fprintf(stderr, "psdrx pcpa-calibrate: read error on input \"%s\"\n", io.in);
        rc = EX_IO;
    }
    close_file(in);
    double *r = NULL;
    if (rc == EX_OK) {
        r = malloc(n * (size_t)m * sizeof(double));
        double gap = NAN;
        psdrx_pcpa_status st =
            r ? psdrx_pcpa_build_calibration(n, cnt, bear, vec, (size_t)m, max_gap, r, &gap)
              : PSDRX_PCPA_E_NOMEM;
        if (st != PSDRX_PCPA_OK) {
            fprintf(stderr, "psdrx pcpa-calibrate: %s: %s", psdrx_pcpa_status_name(st),
                    cnt == 0 ? "no captures" : psdrx_pcpa_status_message(st));
            if (st == PSDRX_PCPA_E_CALIB_GAP)
                fprintf(stderr, " (largest gap %.3f deg, --max-gap-deg %.3f)", gap, max_gap);
            fputc('\n', stderr);
            rc = st == PSDRX_PCPA_E_NOMEM ? EX_INTERNAL : EX_CALIB;
        }
    }
    if (rc == EX_OK) {
        FILE *out = open_file(io.out, "w", "pcpa-calibrate", "output");
        if (!out) {
            rc = EX_IO;
        } else {
            fprintf(out, "{\"m\": %ld, \"n\": %zu, \"captures\": %zu, \"R\": [", m, n, cnt);
            for (size_t i = 0; i < n; i++) {
                fputs(i ? ",\n  [" : "\n  [", out);
                for (long j = 0; j < m; j++) {
                    if (j)
                        fputs(", ", out);
                    put_num(out, r[i * (size_t)m + (size_t)j]);
                }
                fputc(']', out);
            }
            fputs("]}\n", out);
            if (fflush(out) != 0 || ferror(out))
                rc = EX_IO;
            if (out != stdout && fclose(out) != 0)
                rc = EX_IO;
            if (rc == EX_IO)
                fprintf(stderr, "psdrx pcpa-calibrate: write error on output \"%s\"\n", io.out);
        }
    }
    free(r);
    free(bear);
    free(vec);
    return rc;
}
