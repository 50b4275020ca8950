/* psdrx solve: JSON lines of electrode values -> JSON lines of positions. */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "psdrx/config.h"
#include "psdrx/lines.h"
#include "psdrx/motion.h"
#include "psdrx/run.h"
#include "psdrx/records.h"

static void solve_usage(FILE *o)
{
    fprintf(o,
            "usage: psdrx solve --config CONFIG.json [--input FILE|-] [--output FILE|-] "
            "[--strict] [--quiet] [--meas]\n"
            "                   [--max-line BYTES]\n"
            "\n"
            "Reads one JSON object per line: {\"t\": 0.01, \"agent\": 1, \"v\": [VX1, VX2, VY1, "
            "VY2]}\n"
            "and writes one line per input line, in order:\n"
            "  {\"t\", \"agent\", \"x\", \"y\", \"z\" (mm, receiver frame), \"theta_x\", "
            "\"theta_y\" (rad),\n"
            "   \"impact\": [x, y] (mm on the sensor, calibrated and undistorted), \"status\": "
            "\"ok\"}\n"
            "A line that cannot be solved gets {\"t\", \"agent\", \"status\": NAME} (t/agent "
            "null if unreadable)\n"
            "and a message on stderr. NAME is one of: bad_json, missing_field, bad_field,\n"
            "non_finite, sum_not_positive, off_sensor, not_undistortable, ray_misses_plane,\n"
            "plane_behind_receiver.\n"
            "Lines of psdrx run (--raw) keep their keys and statuses: \"seq\", \"set\", \"wall\"\n"
            "are copied; \"status\": \"adc_saturated\" is solved and kept; no_signal, not_detected,\n"
            "pl_restart (no \"agent\") and solver statuses pass through unsolved.\n"
            "\n"
            "  -c, --config FILE   configuration (schema: docs/app.md)\n"
            "  -i, --input FILE    input JSON lines (default - = stdin)\n"
            "  -o, --output FILE   output JSON lines (default - = stdout)\n"
            "      --strict        exit 5 if any line's status is not ok (default: exit 0)\n"
            "      --max-line BYTES  longest input line (default 65536, 64 .. 2^30): a longer\n"
            "                      line gives one bad_json line and is skipped\n"
            "      --meas          add \"meas\": [x, y], the measured impact point (eq 1-2, before\n"
            "                      undistortion) to ok lines: the input of calibrate-plane\n"
            "  -q, --quiet         no per-line messages on stderr (only a summary)\n"
            "  -h, --help          this text\n"
            "exit codes: 0 ok, 2 usage, 3 config, 4 input/output, 5 bad lines with --strict\n");
}

/* Block I/O: input read in large blocks and split at '\n' (psdrx/lines.h); output lines
 * formatted into one block and written with one fwrite per block. */
#define SOLVE_IN_BLOCK (1u << 20)
#define SOLVE_OUT_BLOCK (1u << 20)

typedef struct {
    const psdrx_model *model;
    FILE *out;
    const char *out_path;
    int quiet, meas, werr;
    psdrx_motion motion;              /* Gold agents' previous periods (psdrx/motion.h) */
    double gold_period;               /* run.gold_n's period at the product's half chip [s] */
    size_t max_line;
    char *obuf;
    size_t olen;
    unsigned long long lineno, nbad;
} solve_ctx;

static int flush_out(solve_ctx *c)
{
    if (c->werr)
        return -1;
    if (c->olen && fwrite(c->obuf, 1, c->olen, c->out) != c->olen) {
        fprintf(stderr, "psdrx solve: write error on output \"%s\"\n", c->out_path);
        c->werr = 1;
        return -1;
    }
    c->olen = 0;
    return 0;
}

/* one input line (without its '\n'): parse, solve, format into the output block. A line that
 * carries a status of psdrx run keeps it: ok / adc_saturated are solved (adc_saturated stays
 * on the line with its position when the solver succeeds), the others pass through. */
static int solve_line(void *vc, const char *line, size_t len, int too_long)
{
    solve_ctx *c = vc;
    char msg[256];
    psdrx_record rec;
    psdrx_position pos;
    const psdrx_position *ppos = NULL;
    const char *status;
    c->lineno++;
    psdrx_rec_status rs;
    if (too_long) {
        memset(&rec, 0, sizeof rec);
        rs = PSDRX_REC_BAD_JSON;
        snprintf(msg, sizeof msg, "line longer than %zu bytes (--max-line), skipped",
                 c->max_line);
    } else {
        while (len > 0 && line[len - 1] == '\r')
            len--;
        rs = psdrx_record_parse(line, len, &rec, msg, sizeof msg);
    }
    if (rs != PSDRX_REC_OK) {
        status = psdrx_rec_status_name(rs);
    } else if (!psdrx_rec_solves(rec.status)) {
        status = rec.status;
        snprintf(msg, sizeof msg, "status from upstream, passed through");
    } else {
        psdrx_status st = psdrx_solve(c->model, rec.v, &pos);
        status = psdrx_status_name(st);
        if (st != PSDRX_OK) {
            snprintf(msg, sizeof msg, "%s", psdrx_status_message(st));
        } else {
            ppos = &pos;
            if (rec.status && rec.status[0] == 'a') { /* adc_saturated */
                status = rec.status;
                snprintf(msg, sizeof msg, "position computed, window may hold clipped samples");
            }
        }
    }
    /* a Gold line (with "dt", or not_detected) moves its position to the period's centre */
    if (rs == PSDRX_REC_OK && rec.has_agent &&
        (rec.has_dt || (rec.status && strcmp(rec.status, "not_detected") == 0)))
        psdrx_motion_correct(&c->motion, rec.agent, rec.t, c->gold_period, rec.dt,
                             rec.has_dt && ppos && strcmp(status, "ok") == 0, &pos);
    if (status[0] != 'o' || status[1] != 'k' || status[2]) {
        c->nbad++;
        if (!c->quiet)
            fprintf(stderr, "psdrx solve: line %llu: %s: %s\n", c->lineno, status, msg);
    }
    if (SOLVE_OUT_BLOCK - c->olen < PSDRX_REC_LINE_MAX && flush_out(c) != 0)
        return -1;
    size_t n = psdrx_format_result_ex(c->obuf + c->olen, SOLVE_OUT_BLOCK - c->olen, &rec,
                                      status, ppos, c->meas);
    if (n == 0) {
        fprintf(stderr, "psdrx solve: line %llu: cannot format the output line\n", c->lineno);
        c->werr = 1;
        return -1;
    }
    c->olen += n;
    return 0;
}

/* Every line of in, in order; the last line may lack its '\n'. The input is read with read(2):
 * a regular file in 1 MiB blocks, a pipe or terminal as soon as data arrives; for those the
 * output is flushed after every chunk, so `psdrx run --raw | psdrx solve` streams. */
static int solve_stream(solve_ctx *c, FILE *in, const char *in_path)
{
    int fd = fileno(in);
    struct stat sb;
    int streaming = fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode);
    psdrx_lines lr;
    char msg[160];
    if (psdrx_lines_init(&lr, c->max_line, SOLVE_IN_BLOCK, msg, sizeof msg) != 0) {
        fprintf(stderr, "psdrx solve: %s\n", msg);
        return PSDRX_EXIT_INTERNAL;
    }
    c->obuf = malloc(SOLVE_OUT_BLOCK);
    if (!c->obuf) {
        psdrx_lines_free(&lr);
        fprintf(stderr, "psdrx solve: out of memory\n");
        return PSDRX_EXIT_INTERNAL;
    }
    int rc = PSDRX_EXIT_OK;
    for (;;) {
        size_t room;
        char *at = psdrx_lines_space(&lr, &room);
        ssize_t got;
        do
            got = read(fd, at, room);
        while (got < 0 && errno == EINTR);
        if (got < 0) {
            fprintf(stderr, "psdrx solve: read error on input \"%s\": %s\n", in_path,
                    strerror(errno));
            rc = PSDRX_EXIT_IO;
            break;
        }
        int eof = got == 0;
        if (psdrx_lines_feed(&lr, (size_t)got, eof, solve_line, c) != 0) {
            rc = PSDRX_EXIT_IO;
            break;
        }
        if (eof)
            break;
        if (streaming && (flush_out(c) != 0 || fflush(c->out) != 0)) {
            if (!c->werr)
                fprintf(stderr, "psdrx solve: write error on output \"%s\"\n", c->out_path);
            c->werr = 1;
            rc = PSDRX_EXIT_IO;
            break;
        }
    }
    psdrx_lines_free(&lr);
    return rc;
}

typedef struct {
    const cli_cmd *cli;
    int meas;
    size_t max_line;
} solve_opts;

static int solve_opt(void *ctx, int o, const char *arg)
{
    solve_opts *so = ctx;
    char *end;
    switch (o) {
    case 'm': so->meas = 1; return CLI_GO_ON;
    case 'L': {
        unsigned long long v = strtoull(arg, &end, 10);
        if (*end || !*arg || arg[0] == '-' || v < PSDRX_LINES_MIN_MAX ||
            v > PSDRX_LINES_MAX_MAX) {
            fprintf(stderr, "psdrx solve: --max-line needs a number of bytes in %u .. %u, "
                            "got \"%s\"\n",
                    PSDRX_LINES_MIN_MAX, PSDRX_LINES_MAX_MAX, arg);
            return PSDRX_EXIT_USAGE;
        }
        so->max_line = (size_t)v;
        return CLI_GO_ON;
    }
    default: return PSDRX_EXIT_USAGE;
    }
}

int cmd_solve(int argc, char **argv)
{
    static const struct option extra[] = {{"meas", no_argument, NULL, 'm'},
                                          {"max-line", required_argument, NULL, 'L'},
                                          {NULL, 0, NULL, 0}};
    cli_cmd cc = {.name = "solve", .usage = solve_usage,
                  .common = CLI_CONFIG | CLI_NEED_CONFIG | CLI_INPUT | CLI_OUTPUT | CLI_RECORDS};
    solve_opts so = {&cc, 0, PSDRX_LINES_DEFAULT_MAX};
    int rc = cli_parse(&cc, argc, argv, extra, "", solve_opt, &so);
    if (rc != CLI_GO_ON)
        return rc;
    psdrx_config cfg;
    char err[512];
    if (psdrx_config_load(cc.cfg_path, &cfg, err, sizeof err)) {
        fprintf(stderr, "psdrx solve: config error: %s\n", err);
        return PSDRX_EXIT_CONFIG;
    }
    if (cli_open_streams(&cc, 1, 1) != CLI_GO_ON)
        return PSDRX_EXIT_IO;
    int gold_n = cfg.run.present ? cfg.run.gold_n : 10;
    solve_ctx c = {.model = &cfg.model, .out = cc.out, .out_path = cc.out_path,
                   .quiet = cc.quiet, .meas = so.meas, .max_line = so.max_line,
                   .gold_period = psdrx_gold_period_s(gold_n, PSDRX_GOLD_SPH)};
    psdrx_motion_init(&c.motion);
    rc = solve_stream(&c, cc.in, cc.in_path);
    if (flush_out(&c) != 0 && rc == PSDRX_EXIT_OK)
        rc = PSDRX_EXIT_IO;
    free(c.obuf);
    return cli_finish(&cc, rc, c.nbad, c.lineno, "lines");
}
