/* psdrx CLI: the option framework of every subcommand (cli.h). */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

/* the common options and the most a command takes in all */
#define CLI_MAX_OPTS 32

int cli_parse(cli_cmd *c, int argc, char **argv, const struct option *extra,
              const char *extra_short, cli_opt_fn fn, void *ctx)
{
    static const struct {
        unsigned flag;
        struct option o;
        const char *shortopt;
    } common[] = {{CLI_CONFIG, {"config", required_argument, NULL, 'c'}, "c:"},
                  {CLI_INPUT, {"input", required_argument, NULL, 'i'}, "i:"},
                  {CLI_OUTPUT, {"output", required_argument, NULL, 'o'}, "o:"},
                  {CLI_RECORDS, {"strict", no_argument, NULL, 's'}, ""},
                  {CLI_RECORDS, {"quiet", no_argument, NULL, 'q'}, "q"},
                  {0, {"help", no_argument, NULL, 'h'}, "h"}};
    const char *xs = extra_short ? extra_short : "";
    struct option all[CLI_MAX_OPTS + 1];
    char shortopts[2 * CLI_MAX_OPTS + 1] = "";
    size_t k = 0;
    for (size_t i = 0; i < sizeof common / sizeof common[0]; i++)
        if (!common[i].flag || (c->common & common[i].flag)) {
            all[k++] = common[i].o;
            strcat(shortopts, common[i].shortopt);
        }
    for (; extra && extra->name; extra++) {
        if (k == CLI_MAX_OPTS)
            break;
        all[k++] = *extra;
    }
    if ((extra && extra->name) || strlen(shortopts) + strlen(xs) >= sizeof shortopts) {
        fprintf(stderr, "psdrx %s: internal error: more than %d options\n", c->name,
                CLI_MAX_OPTS);
        return PSDRX_EXIT_INTERNAL;
    }
    all[k] = (struct option){NULL, 0, NULL, 0};
    strcat(shortopts, xs);
    if (c->common & CLI_INPUT)
        c->in_path = "-";
    if (c->common & CLI_OUTPUT)
        c->out_path = "-";
    int o;
    optind = 1;
    while ((o = getopt_long(argc, argv, shortopts, all, NULL)) != -1) {
        switch (o) {
        case 'c': c->cfg_path = optarg; break;
        case 'i': c->in_path = optarg; break;
        case 'o': c->out_path = optarg; break;
        case 's': c->strict = 1; break;
        case 'q': c->quiet = 1; break;
        case 'h': c->usage(stdout); return PSDRX_EXIT_OK;
        case '?': c->usage(stderr); return PSDRX_EXIT_USAGE;
        default: {
            int rc = fn ? fn(ctx, o, optarg) : PSDRX_EXIT_USAGE;
            if (rc != CLI_GO_ON)
                return rc;
        }
        }
    }
    if ((c->common & CLI_NEED_CONFIG) && !c->cfg_path)
        return cli_usage_error(c, c->need ? c->need : "--config is required");
    if (optind != argc)
        return cli_usage_error(c, c->need ? c->need : "unexpected argument");
    return CLI_GO_ON;
}

int cli_usage_error(const cli_cmd *c, const char *msg)
{
    if (msg)
        fprintf(stderr, "psdrx %s: %s\n", c->name, msg);
    c->usage(stderr);
    return PSDRX_EXIT_USAGE;
}

int cli_opt_number(const cli_cmd *c, const char *opt, const char *arg, int positive,
                   double *out)
{
    char *end;
    double v = strtod(arg, &end);
    if (*end || end == arg || !isfinite(v) || (positive && !(v > 0.0))) {
        fprintf(stderr, "psdrx %s: %s must be a number%s\n", c->name, opt,
                positive ? " > 0" : "");
        return PSDRX_EXIT_USAGE;
    }
    *out = v;
    return CLI_GO_ON;
}

int cli_opt_uint(const cli_cmd *c, const char *opt, const char *arg, unsigned long long lo,
                 unsigned long long hi, unsigned long long *out)
{
    unsigned long long v = 0;
    int ok = *arg != '\0';
    for (const char *p = arg; ok && *p; p++) {
        if (*p < '0' || *p > '9' || v > (ULLONG_MAX - (unsigned)(*p - '0')) / 10) {
            ok = 0;
            break;
        }
        v = v * 10 + (unsigned)(*p - '0');
    }
    if (!ok || v < lo || v > hi) {
        fprintf(stderr, "psdrx %s: %s needs a whole number in %llu .. %llu, got \"%s\"\n",
                c->name, opt, lo, hi, arg);
        return PSDRX_EXIT_USAGE;
    }
    *out = v;
    return CLI_GO_ON;
}
