/* psdrx solve: JSON lines of electrode values -> JSON lines of positions. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "psdrx/config.h"
#include "psdrx/records.h"

static void solve_usage(FILE *o)
{
    fprintf(o,
            "usage: psdrx solve --config CONFIG.json [--input FILE|-] [--output FILE|-] "
            "[--strict] [--quiet] [--meas]\n"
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
            "\n"
            "  -c, --config FILE   configuration (schema: docs/app.md)\n"
            "  -i, --input FILE    input JSON lines (default - = stdin)\n"
            "  -o, --output FILE   output JSON lines (default - = stdout)\n"
            "      --strict        exit 5 if any line's status is not ok (default: exit 0)\n"
            "      --meas          add \"meas\": [x, y], the measured impact point (eq 1-2, before\n"
            "                      undistortion) to ok lines: the input of calibrate-plane\n"
            "  -q, --quiet         no per-line messages on stderr (only a summary)\n"
            "  -h, --help          this text\n"
            "exit codes: 0 ok, 2 usage, 3 config, 4 input/output, 5 bad lines with --strict\n");
}

int cmd_solve(int argc, char **argv)
{
    static const struct option opts[] = {{"config", required_argument, NULL, 'c'},
                                         {"input", required_argument, NULL, 'i'},
                                         {"output", required_argument, NULL, 'o'},
                                         {"strict", no_argument, NULL, 's'},
                                         {"quiet", no_argument, NULL, 'q'},
                                         {"meas", no_argument, NULL, 'm'},
                                         {"help", no_argument, NULL, 'h'},
                                         {NULL, 0, NULL, 0}};
    const char *cfg_path = NULL, *in_path = "-", *out_path = "-";
    int strict = 0, quiet = 0, meas = 0, o;
    optind = 1;
    while ((o = getopt_long(argc, argv, "c:i:o:qh", opts, NULL)) != -1) {
        switch (o) {
        case 'c': cfg_path = optarg; break;
        case 'i': in_path = optarg; break;
        case 'o': out_path = optarg; break;
        case 's': strict = 1; break;
        case 'q': quiet = 1; break;
        case 'm': meas = 1; break;
        case 'h': solve_usage(stdout); return PSDRX_EXIT_OK;
        default: solve_usage(stderr); return PSDRX_EXIT_USAGE;
        }
    }
    if (optind != argc || !cfg_path) {
        fprintf(stderr, "psdrx solve: %s\n",
                !cfg_path ? "--config is required" : "unexpected argument");
        solve_usage(stderr);
        return PSDRX_EXIT_USAGE;
    }
    psdrx_config cfg;
    char err[512];
    if (psdrx_config_load(cfg_path, &cfg, err, sizeof err)) {
        fprintf(stderr, "psdrx solve: config error: %s\n", err);
        return PSDRX_EXIT_CONFIG;
    }
    FILE *in = cli_open(in_path, "r", "input");
    if (!in)
        return PSDRX_EXIT_IO;
    FILE *out = cli_open(out_path, "w", "output");
    if (!out) {
        cli_close(in);
        return PSDRX_EXIT_IO;
    }
    static char obuf[1 << 16];
    setvbuf(out, obuf, _IOFBF, sizeof obuf);

    char *line = NULL;
    size_t cap = 0;
    ssize_t len;
    unsigned long long lineno = 0, nbad = 0;
    char msg[256], res[512];
    psdrx_record rec;
    psdrx_position pos;
    int rc = PSDRX_EXIT_OK;
    while ((len = getline(&line, &cap, in)) >= 0) {
        lineno++;
        while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r'))
            len--;
        const char *status;
        psdrx_rec_status rs = psdrx_record_parse(line, (size_t)len, &rec, msg, sizeof msg);
        if (rs != PSDRX_REC_OK) {
            status = psdrx_rec_status_name(rs);
        } else {
            psdrx_status st = psdrx_solve(&cfg.model, rec.v, &pos);
            status = psdrx_status_name(st);
            if (st != PSDRX_OK)
                snprintf(msg, sizeof msg, "%s", psdrx_status_message(st));
        }
        if (strcmp(status, "ok") != 0) {
            nbad++;
            if (!quiet)
                fprintf(stderr, "psdrx solve: line %llu: %s: %s\n", lineno, status, msg);
        }
        size_t n = psdrx_format_result_ex(res, sizeof res, &rec, status, &pos, meas);
        if (n == 0 || fwrite(res, 1, n, out) != n) {
            fprintf(stderr, "psdrx solve: write error on output \"%s\"\n", out_path);
            rc = PSDRX_EXIT_IO;
            break;
        }
    }
    if (rc == PSDRX_EXIT_OK && ferror(in)) {
        fprintf(stderr, "psdrx solve: read error on input \"%s\"\n", in_path);
        rc = PSDRX_EXIT_IO;
    }
    free(line);
    if (fflush(out) != 0 && rc == PSDRX_EXIT_OK) {
        fprintf(stderr, "psdrx solve: write error on output \"%s\"\n", out_path);
        rc = PSDRX_EXIT_IO;
    }
    if (nbad)
        fprintf(stderr, "psdrx solve: %llu of %llu lines not ok\n", nbad, lineno);
    cli_close(in);
    if (out != stdout && fclose(out) != 0 && rc == PSDRX_EXIT_OK) {
        fprintf(stderr, "psdrx solve: write error on output \"%s\"\n", out_path);
        rc = PSDRX_EXIT_IO;
    }
    if (rc == PSDRX_EXIT_OK && strict && nbad)
        rc = PSDRX_EXIT_RECORDS;
    return rc;
}
