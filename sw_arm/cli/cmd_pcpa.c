/* psdrx bearing / locate / pcpa-calibrate: the PCPA subcommands (docs/pcpa.md).
 * The math is in src/pcpa.c; this file holds the PCPA.json parser and the JSON-lines I/O. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "psdrx/json.h"
#include "psdrx/numconv.h"
#include "psdrx/pcpa.h"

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

/* JSON integer in the signed 64-bit range (is_int) and its value (0 otherwise) */
static int is_int(yyjson_val *v)
{
    long long x;
    return psdrx_json_get_int(v, &x);
}

static long long int_val(yyjson_val *v)
{
    long long x = 0;
    psdrx_json_get_int(v, &x);
    return x;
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
static int parse_calibration(yyjson_val *c, size_t n, psdrx_pcpa_cal *cal, char *err, size_t el)
{
    yyjson_val *r = yyjson_obj_get(c, "R");
    if (!yyjson_is_arr(r) || yyjson_arr_size(r) != n) {
        snprintf(err, el, "calibration.R must be an array of %zu rows (one per channel)", n);
        return -1;
    }
    size_t m = yyjson_arr_size(yyjson_arr_get(r, 0));
    yyjson_val *mj = yyjson_obj_get(c, "m");
    if (mj && (!is_int(mj) || (size_t)int_val(mj) != m)) {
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
        yyjson_val *row = yyjson_arr_get(r, i);
        if (!yyjson_is_arr(row) || yyjson_arr_size(row) != m) {
            snprintf(err, el, "calibration.R row %zu must have %zu numbers", i, m);
            free(buf);
            return -1;
        }
        for (size_t j = 0; j < m; j++) {
            yyjson_val *x = yyjson_arr_get(row, j);
            if (!yyjson_is_num(x)) {
                snprintf(err, el, "calibration.R[%zu][%zu] is not a number", i, j);
                free(buf);
                return -1;
            }
            buf[i * m + j] = yyjson_get_num(x);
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
    psdrx_json_error je;
    yyjson_doc *doc = psdrx_json_read_file(path, &je);
    if (!doc) {
        if (je.status == PSDRX_JSON_E_IO || je.status == PSDRX_JSON_E_SIZE)
            snprintf(err, el, "%.300s: cannot read: %.150s", path, je.msg);
        else
            snprintf(err, el, "%.300s:%zu: %.150s", path, je.line, je.msg);
        return -1;
    }
    yyjson_val *root = yyjson_doc_get_root(doc);
    int rc = -1;
    if (!yyjson_is_obj(root)) {
        snprintf(err, el, "%s: top level must be an object", path);
        goto out;
    }
    yyjson_val *n = yyjson_obj_get(root, "n_channels");
    if (n) {
        if (!is_int(n) || int_val(n) < 3 ||
            int_val(n) > PSDRX_PCPA_MAX_CH) {
            snprintf(err, el, "n_channels must be an integer in 3..%d", PSDRX_PCPA_MAX_CH);
            goto out;
        }
        cfg->n = (size_t)int_val(n);
    }
    yyjson_val *m = yyjson_obj_get(root, "method");
    if (m && (!yyjson_is_str(m) || parse_method(yyjson_get_str(m), &cfg->method))) {
        snprintf(err, el, "method must be \"ls\" or \"fd\"");
        goto out;
    }
    yyjson_val *c = yyjson_obj_get(root, "calibration");
    if (c && yyjson_is_str(c)) {
        /* path relative to the config file's directory */
        char p[4096];
        const char *cp = yyjson_get_str(c);
        const char *slash = strrchr(path, '/');
        if (cp[0] != '/' && slash)
            snprintf(p, sizeof p, "%.*s/%s", (int)(slash - path), path, cp);
        else
            snprintf(p, sizeof p, "%s", cp);
        yyjson_doc *cf = psdrx_json_read_file(p, &je);
        if (!cf) {
            if (je.status == PSDRX_JSON_E_IO || je.status == PSDRX_JSON_E_SIZE)
                snprintf(err, el, "calibration file %.300s: cannot read: %.150s", p, je.msg);
            else
                snprintf(err, el, "calibration file %.300s:%zu: %.150s", p, je.line, je.msg);
            goto out;
        }
        int r = parse_calibration(yyjson_doc_get_root(cf), cfg->n, &cfg->cal, err, el);
        yyjson_doc_free(cf);
        if (r)
            goto out;
        cfg->has_cal = 1;
    } else if (c && yyjson_is_obj(c)) {
        if (parse_calibration(c, cfg->n, &cfg->cal, err, el))
            goto out;
        cfg->has_cal = 1;
    } else if (c) {
        snprintf(err, el, "calibration must be an object or a file name");
        goto out;
    }
    yyjson_val *b = yyjson_obj_get(root, "beacons");
    if (b) {
        if (!yyjson_is_arr(b) || yyjson_arr_size(b) > PSDRX_PCPA_MAX_BEACONS) {
            snprintf(err, el, "beacons must be an array of at most %d objects",
                     PSDRX_PCPA_MAX_BEACONS);
            goto out;
        }
        size_t i, imax;
        yyjson_val *e;
        yyjson_arr_foreach(b, i, imax, e) {
            yyjson_val *id = yyjson_obj_get(e, "id"), *x = yyjson_obj_get(e, "x"),
                   *y = yyjson_obj_get(e, "y");
            if (!is_int(id) || !yyjson_is_num(x) || !yyjson_is_num(y)) {
                snprintf(err, el, "beacons[%zu] needs integer \"id\" and numbers \"x\", \"y\" [m]",
                         i);
                goto out;
            }
            for (size_t q = 0; q < i; q++)
                if (cfg->id[q] == int_val(id)) {
                    snprintf(err, el, "beacons[%zu]: duplicate id %lld", i,
                             (long long)int_val(id));
                    goto out;
                }
            cfg->id[i] = int_val(id);
            cfg->bx[i] = yyjson_get_num(x);
            cfg->by[i] = yyjson_get_num(y);
        }
        cfg->nb = yyjson_arr_size(b);
    }
    yyjson_val *l = yyjson_obj_get(root, "locate");
    if (l) {
        yyjson_val *rb = yyjson_obj_get(l, "robust"), *th = yyjson_obj_get(l, "inlier_deg");
        if (!yyjson_is_obj(l) || (rb && !yyjson_is_bool(rb)) ||
            (th && (!yyjson_is_num(th) || !(yyjson_get_num(th) > 0.0)))) {
            snprintf(err, el, "locate must be {\"robust\": bool, \"inlier_deg\": > 0}");
            goto out;
        }
        if (rb)
            cfg->robust = yyjson_is_true(rb);
        if (th)
            cfg->inlier_deg = yyjson_get_num(th);
    }
    rc = 0;
out:
    yyjson_doc_free(doc);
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

/* print a double (shortest round trip, psdrx/numconv.h) or null */
static void put_num(FILE *o, double v)
{
    char buf[PSDRX_NUM_ROOM];
    size_t n = psdrx_write_double(buf, v);
    if (n)
        fwrite(buf, 1, n, o);
    else
        fputs("null", o);
}

static void strip(char *line, ssize_t *len)
{
    while (*len > 0 && (line[*len - 1] == '\n' || line[*len - 1] == '\r'))
        (*len)--;
}

/* ---------------------------------------------------------------- shared command scaffolding
 * Every PCPA subcommand: the cli.h options -c/--config (required), -i/--input, -o/--output
 * (bearing and locate also --strict, -q/--quiet) plus its own; PCPA.json; a JSON-lines loop
 * over the input; the cli_finish end. */
typedef struct {
    cli_cmd cli;
    pcpa_config cfg;
    char *line;
    size_t cap;
    unsigned long long lineno;
} pcpa_cmd;

/* PCPA.json -> c->cfg; PSDRX_EXIT_CONFIG (message on stderr) or CLI_GO_ON */
static int cmd_load(pcpa_cmd *c)
{
    char err[512];
    if (load_config(c->cli.cfg_path, &c->cfg, err, sizeof err)) {
        fprintf(stderr, "psdrx %s: config error: %s\n", c->cli.name, err);
        return PSDRX_EXIT_CONFIG;
    }
    return CLI_GO_ON;
}

/* config-level error after loading: message, config freed, PSDRX_EXIT_CONFIG */
static int cmd_config_error(pcpa_cmd *c, const char *msg)
{
    fprintf(stderr, "psdrx %s: config error: %s\n", c->cli.name, msg);
    free_config(&c->cfg);
    return PSDRX_EXIT_CONFIG;
}

/* next input line without its line end (NUL-terminated), or NULL at the end of the input */
static char *cmd_next_line(pcpa_cmd *c, size_t *len)
{
    ssize_t n = getline(&c->line, &c->cap, c->cli.in);
    if (n < 0)
        return NULL;
    c->lineno++;
    strip(c->line, &n);
    c->line[n] = '\0';
    *len = (size_t)n;
    return c->line;
}

/* cli_finish, then the line buffer and the config freed */
static int cmd_finish(pcpa_cmd *c, int rc, unsigned long long nbad, unsigned long long total,
                      const char *unit)
{
    rc = cli_finish(&c->cli, rc, nbad, total, unit);
    free(c->line);
    c->line = NULL;
    free_config(&c->cfg);
    return rc;
}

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
            "  -m, --method M      ls (least squares, seed 2.3) or fd (first DFT harmonic, 2.4;\n"
            "                      calibrated from \"calibration\" when the config has one);\n"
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
    psdrx_json_error je;
    *has_t = *has_b = 0;
    yyjson_doc *doc = psdrx_json_read(line, len, NULL, &je);
    yyjson_val *root = yyjson_doc_get_root(doc);
    if (!yyjson_is_obj(root)) {
        snprintf(msg, ml, "not a JSON object%s%s", doc ? "" : ": ", doc ? "" : je.msg);
        yyjson_doc_free(doc);
        return "bad_json";
    }
    const char *st = NULL;
    yyjson_val *jt = yyjson_obj_get(root, "t"), *jb = yyjson_obj_get(root, "beacon"),
           *jv = yyjson_obj_get(root, "v");
    if (yyjson_is_num(jt)) {
        *t = yyjson_get_num(jt);
        *has_t = 1;
    }
    if (is_int(jb)) {
        *beacon = int_val(jb);
        *has_b = 1;
    }
    if (!jt || !jb || !jv) {
        snprintf(msg, ml, "needs \"t\", \"beacon\" and \"v\"");
        st = "missing_field";
    } else if (!*has_t || !*has_b || !yyjson_is_arr(jv) || yyjson_arr_size(jv) != n) {
        snprintf(msg, ml, "\"t\" must be a number, \"beacon\" an integer, \"v\" %zu numbers", n);
        st = "bad_field";
    } else {
        for (size_t i = 0; i < n; i++) {
            yyjson_val *x = yyjson_arr_get(jv, i);
            if (!yyjson_is_num(x)) {
                snprintf(msg, ml, "v[%zu] is not a number", i);
                st = "bad_field";
                break;
            }
            v[i] = yyjson_get_num(x);
        }
    }
    yyjson_doc_free(doc);
    return st;
}

static int bearing_opt(void *ctx, int o, const char *arg)
{
    if (o != 'm')
        return PSDRX_EXIT_USAGE;
    *(const char **)ctx = arg;
    return CLI_GO_ON;
}

int cmd_bearing(int argc, char **argv)
{
    static const struct option extra[] = {{"method", required_argument, NULL, 'm'},
                                          {NULL, 0, NULL, 0}};
    pcpa_cmd c = {.cli = {.name = "bearing", .usage = bearing_usage,
                          .common = CLI_CONFIG | CLI_NEED_CONFIG | CLI_INPUT | CLI_OUTPUT |
                                    CLI_RECORDS}};
    const char *method_s = NULL;
    int rc = cli_parse(&c.cli, argc, argv, extra, "m:", bearing_opt, &method_s);
    if (rc != CLI_GO_ON || (rc = cmd_load(&c)) != CLI_GO_ON)
        return rc;
    if (method_s && parse_method(method_s, &c.cfg.method)) {
        fprintf(stderr, "psdrx bearing: --method must be ls or fd\n");
        free_config(&c.cfg);
        return PSDRX_EXIT_USAGE;
    }
    if (c.cfg.method == METHOD_LS && !c.cfg.has_cal)
        return cmd_config_error(&c, "method ls needs \"calibration\" (build it with psdrx "
                                    "pcpa-calibrate)");
    if (cli_open_streams(&c.cli, 1, 1) != CLI_GO_ON) {
        free_config(&c.cfg);
        return PSDRX_EXIT_IO;
    }
    const char *mname = c.cfg.method == METHOD_LS ? "ls" : "fd";
    if (c.cfg.method != METHOD_LS && c.cfg.has_cal && !c.cfg.cal.fd_ok)
        fprintf(stderr, "psdrx bearing: the calibration allows no calibrated FD (a column "
                        "without first harmonic, or FD angles not increasing): plain FD\n");
    unsigned long long nbad = 0;
    double v[PSDRX_PCPA_MAX_CH];
    char msg[256], *line;
    size_t len;
    while ((line = cmd_next_line(&c, &len)) != NULL) {
        double t = 0.0, b = NAN;
        long long beacon = 0;
        int has_t, has_b;
        const char *st = parse_bearing_line(line, len, c.cfg.n, &t, &has_t, &beacon, &has_b, v,
                                            msg, sizeof msg);
        if (!st) {
            psdrx_pcpa_status ps;
            if (c.cfg.method == METHOD_LS) {
                psdrx_pcpa_ls_result r;
                ps = psdrx_pcpa_bearing_ls(&c.cfg.cal, v, &r);
                b = r.bearing_deg;
            } else {
                psdrx_pcpa_fd_result r;     /* calibrated FD when R allows it */
                ps = (c.cfg.has_cal && c.cfg.cal.fd_ok)
                         ? psdrx_pcpa_bearing_fd_cal(&c.cfg.cal, v, &r)
                         : psdrx_pcpa_bearing_fd(c.cfg.n, v, &r);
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
            if (!c.cli.quiet)
                fprintf(stderr, "psdrx bearing: line %llu: %s: %s\n", c.lineno, st, msg);
        }
        fputs("{\"t\": ", c.cli.out);
        put_num(c.cli.out, has_t ? t : NAN);
        if (has_b)
            fprintf(c.cli.out, ", \"beacon\": %lld", beacon);
        else
            fputs(", \"beacon\": null", c.cli.out);
        fputs(", \"bearing_deg\": ", c.cli.out);
        put_num(c.cli.out, b);
        fprintf(c.cli.out, ", \"method\": \"%s\", \"status\": \"%s\"}\n", mname, st);
    }
    return cmd_finish(&c, PSDRX_EXIT_OK, nbad, c.lineno, "lines");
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
        /* mm, like psdrx solve (the beacon positions of PCPA.json are in metres) */
        fputs(", \"x\": ", out);
        put_num(out, pose.x * 1e3);
        fputs(", \"y\": ", out);
        put_num(out, pose.y * 1e3);
        fputs(", \"heading_deg\": ", out);
        put_num(out, pose.heading_deg);
    } else {
        (*nbad)++;
        if (!quiet) {
            char tb[PSDRX_NUM_ROOM + 1];
            size_t tn = psdrx_write_double(tb, g->t);
            tb[tn] = '\0';
            fprintf(stderr, "psdrx locate: t=%s: %s: %s\n", tn ? tb : "null", st,
                    psdrx_pcpa_status_message(ps));
        }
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

typedef struct {
    const cli_cmd *cli;
    int robust;                        /* -1: the config's */
    double inlier;                     /* NaN: the config's */
} locate_opts;

static int locate_opt(void *ctx, int o, const char *arg)
{
    locate_opts *lo = ctx;
    switch (o) {
    case 'r': lo->robust = 1; return CLI_GO_ON;
    case 'n': lo->robust = 0; return CLI_GO_ON;
    case 'd': return cli_opt_number(lo->cli, "--inlier-deg", arg, 1, &lo->inlier);
    default: return PSDRX_EXIT_USAGE;
    }
}

int cmd_locate(int argc, char **argv)
{
    static const struct option extra[] = {{"robust", no_argument, NULL, 'r'},
                                          {"no-robust", no_argument, NULL, 'n'},
                                          {"inlier-deg", required_argument, NULL, 'd'},
                                          {NULL, 0, NULL, 0}};
    pcpa_cmd c = {.cli = {.name = "locate", .usage = locate_usage,
                          .common = CLI_CONFIG | CLI_NEED_CONFIG | CLI_INPUT | CLI_OUTPUT |
                                    CLI_RECORDS}};
    locate_opts lo = {&c.cli, -1, NAN};
    int rc = cli_parse(&c.cli, argc, argv, extra, "", locate_opt, &lo);
    if (rc != CLI_GO_ON || (rc = cmd_load(&c)) != CLI_GO_ON)
        return rc;
    if (c.cfg.nb < 3)
        return cmd_config_error(&c, "\"beacons\" must list >= 3 beacons");
    if (lo.robust >= 0)
        c.cfg.robust = lo.robust;
    if (isfinite(lo.inlier))
        c.cfg.inlier_deg = lo.inlier;
    if (cli_open_streams(&c.cli, 1, 1) != CLI_GO_ON) {
        free_config(&c.cfg);
        return PSDRX_EXIT_IO;
    }
    const pcpa_config *cfg = &c.cfg;
    unsigned long long nbad = 0, ninst = 0;
    instant g;
    int open = 0;
    char *line;
    size_t len;
    while ((line = cmd_next_line(&c, &len)) != NULL) {
        psdrx_json_error je;
        yyjson_doc *doc = psdrx_json_read(line, len, NULL, &je);
        yyjson_val *root = yyjson_doc_get_root(doc);
        yyjson_val *jt = yyjson_obj_get(root, "t");
        if (!yyjson_is_obj(root) || !yyjson_is_num(jt)) {
            if (!c.cli.quiet)
                fprintf(stderr, "psdrx locate: line %llu: bad_json: needs an object with a "
                                "numeric \"t\"; skipped\n",
                        c.lineno);
            yyjson_doc_free(doc);
            continue;
        }
        double t = yyjson_get_num(jt);
        if (open && t != g.t) {
            emit_instant(c.cli.out, &g, cfg, c.cli.quiet, &nbad);
            ninst++;
            open = 0;
        }
        if (!open) {
            memset(&g, 0, sizeof g);
            g.t = t;
            open = 1;
        }
        yyjson_val *jb = yyjson_obj_get(root, "beacon"), *jd = yyjson_obj_get(root, "bearing_deg"),
               *js = yyjson_obj_get(root, "status");
        const char *why = NULL;
        if (js && (!yyjson_is_str(js) || strcmp(yyjson_get_str(js), "ok")))
            why = "status not ok";
        else if (!is_int(jb) || !yyjson_is_num(jd))
            why = "needs integer \"beacon\" and numeric \"bearing_deg\"";
        size_t bi = cfg->nb;
        if (!why) {
            for (bi = 0; bi < cfg->nb; bi++)
                if (cfg->id[bi] == int_val(jb))
                    break;
            if (bi == cfg->nb)
                why = "beacon not in the config";
        }
        if (!why)
            for (size_t q = 0; q < g.k; q++)
                if (g.id[q] == int_val(jb))
                    why = "beacon repeated within the instant";
        if (!why && g.k >= PSDRX_PCPA_MAX_BEACONS)
            why = "too many beacons in one instant";
        if (why) {
            if (!c.cli.quiet)
                fprintf(stderr, "psdrx locate: line %llu: %s; skipped\n", c.lineno, why);
        } else {
            g.id[g.k] = cfg->id[bi];
            g.bx[g.k] = cfg->bx[bi];
            g.by[g.k] = cfg->by[bi];
            g.b[g.k] = yyjson_get_num(jd);
            g.k++;
        }
        yyjson_doc_free(doc);
    }
    if (open) {
        emit_instant(c.cli.out, &g, cfg, c.cli.quiet, &nbad);
        ninst++;
    }
    return cmd_finish(&c, PSDRX_EXIT_OK, nbad, ninst, "instants");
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

typedef struct {
    const cli_cmd *cli;
    long m;
    double beacon_deg, max_gap;
} calib_opts;

static int calib_opt(void *ctx, int o, const char *arg)
{
    calib_opts *co = ctx;
    char *end;
    switch (o) {
    case 'M':
        co->m = strtol(arg, &end, 10);
        if (*end || co->m < 3 || co->m > PSDRX_PCPA_MAX_M) {
            fprintf(stderr, "psdrx pcpa-calibrate: --m must be an integer in 3..%d\n",
                    PSDRX_PCPA_MAX_M);
            return PSDRX_EXIT_USAGE;
        }
        return CLI_GO_ON;
    case 'b': return cli_opt_number(co->cli, "--beacon-deg", arg, 0, &co->beacon_deg);
    case 'g': return cli_opt_number(co->cli, "--max-gap-deg", arg, 1, &co->max_gap);
    default: return PSDRX_EXIT_USAGE;
    }
}

int cmd_pcpa_calibrate(int argc, char **argv)
{
    static const struct option extra[] = {{"m", required_argument, NULL, 'M'},
                                          {"beacon-deg", required_argument, NULL, 'b'},
                                          {"max-gap-deg", required_argument, NULL, 'g'},
                                          {NULL, 0, NULL, 0}};
    pcpa_cmd c = {.cli = {.name = "pcpa-calibrate", .usage = calib_usage,
                          .common = CLI_CONFIG | CLI_NEED_CONFIG | CLI_INPUT | CLI_OUTPUT}};
    calib_opts co = {&c.cli, 360, 0.0, 10.0};
    int rc = cli_parse(&c.cli, argc, argv, extra, "", calib_opt, &co);
    if (rc != CLI_GO_ON || (rc = cmd_load(&c)) != CLI_GO_ON)
        return rc;
    const long m = co.m;
    const double beacon_deg = co.beacon_deg, max_gap = co.max_gap;
    size_t n = c.cfg.n;
    free_config(&c.cfg);
    if (cli_open_streams(&c.cli, 1, 0) != CLI_GO_ON)
        return PSDRX_EXIT_IO;
    rc = PSDRX_EXIT_OK;
    size_t cap_n = 0, cnt = 0, len;
    double *bear = NULL, *vec = NULL;
    char *line;
    while ((line = cmd_next_line(&c, &len)) != NULL) {
        if (len == 0)
            continue;
        psdrx_json_error je;
        yyjson_doc *doc = psdrx_json_read(line, len, NULL, &je);
        yyjson_val *root = yyjson_doc_get_root(doc);
        yyjson_val *ja = yyjson_obj_get(root, "angle_deg");
        yyjson_val *jbr = yyjson_obj_get(root, "bearing_deg");
        yyjson_val *jv = yyjson_obj_get(root, "v");
        int ok = yyjson_is_obj(root) && (yyjson_is_num(ja) != yyjson_is_num(jbr)) &&
                 yyjson_is_arr(jv) && yyjson_arr_size(jv) == n;
        if (ok && cnt == cap_n) {
            size_t nc = cap_n ? 2 * cap_n : 1024;
            double *nb = realloc(bear, nc * sizeof(double));
            if (nb)
                bear = nb;
            double *nv = nb ? realloc(vec, nc * n * sizeof(double)) : NULL;
            if (nv)
                vec = nv;
            if (!nb || !nv) {
                yyjson_doc_free(doc);
                fprintf(stderr, "psdrx pcpa-calibrate: out of memory\n");
                rc = PSDRX_EXIT_INTERNAL;
                break;
            }
            cap_n = nc;
        }
        for (size_t i = 0; ok && i < n; i++) {
            yyjson_val *x = yyjson_arr_get(jv, i);
            if (!yyjson_is_num(x))
                ok = 0;
            else
                vec[cnt * n + i] = yyjson_get_num(x);
        }
        if (!ok) {
            fprintf(stderr,
                    "psdrx pcpa-calibrate: line %llu: needs {\"angle_deg\" or \"bearing_deg\", "
                    "\"v\": [%zu numbers]}\n",
                    c.lineno, n);
            yyjson_doc_free(doc);
            rc = PSDRX_EXIT_CALIB;
            break;
        }
        bear[cnt] = yyjson_is_num(ja) ? beacon_deg - yyjson_get_num(ja)
                                       : yyjson_get_num(jbr);
        cnt++;
        yyjson_doc_free(doc);
    }
    rc = cmd_finish(&c, rc, 0, 0, "lines"); /* input: read error, closed */
    double *r = NULL;
    if (rc == PSDRX_EXIT_OK) {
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
            rc = st == PSDRX_PCPA_E_NOMEM ? PSDRX_EXIT_INTERNAL : PSDRX_EXIT_CALIB;
        }
    }
    if (rc == PSDRX_EXIT_OK) {
        if (cli_open_streams(&c.cli, 0, 1) != CLI_GO_ON) {
            rc = PSDRX_EXIT_IO;
        } else {
            fprintf(c.cli.out, "{\"m\": %ld, \"n\": %zu, \"captures\": %zu, \"R\": [", m, n, cnt);
            for (size_t i = 0; i < n; i++) {
                fputs(i ? ",\n  [" : "\n  [", c.cli.out);
                for (long j = 0; j < m; j++) {
                    if (j)
                        fputs(", ", c.cli.out);
                    put_num(c.cli.out, r[i * (size_t)m + (size_t)j]);
                }
                fputc(']', c.cli.out);
            }
            fputs("]}\n", c.cli.out);
            rc = cmd_finish(&c, rc, 0, 0, "lines"); /* output: write error, closed */
        }
    }
    free(r);
    free(bear);
    free(vec);
    return rc;
}
