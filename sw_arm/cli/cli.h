/* psdrx CLI internals: exit codes, the subcommands, their option framework and file helpers
 * (documented in docs/app.md). Every subcommand lives in sw_arm/cli/cmd_*.c. */
#ifndef PSDRX_CLI_H
#define PSDRX_CLI_H

#include <getopt.h>
#include <stdio.h>

enum {
    PSDRX_EXIT_OK = 0,        /* success (solve: every line processed, whatever its status) */
    PSDRX_EXIT_INTERNAL = 1,  /* unexpected internal error (out of memory) */
    PSDRX_EXIT_USAGE = 2,     /* bad command line */
    PSDRX_EXIT_CONFIG = 3,    /* configuration file missing, malformed or invalid */
    PSDRX_EXIT_IO = 4,        /* cannot open / read / write an input or output */
    PSDRX_EXIT_RECORDS = 5,   /* --strict: at least one line had a status other than ok */
    PSDRX_EXIT_CALIB = 6,     /* calibration failed (too few / degenerate points, bad captures) */
    PSDRX_EXIT_DEVICE = 7,    /* device open / MAGIC / VERSION / bus error / lost snapshots */
};

/* The subcommands: argv[0] is the subcommand name; each returns the process exit code. */
int cmd_solve(int argc, char **argv);                 /* cmd_solve.c */
int cmd_calibrate_plane(int argc, char **argv);       /* cmd_calibrate.c */
int cmd_calibrate_electrical(int argc, char **argv);
int cmd_calibrate_intrinsics(int argc, char **argv);
int cmd_run(int argc, char **argv);                   /* cmd_run.c */
int cmd_probe(int argc, char **argv);
int cmd_bearing(int argc, char **argv);               /* cmd_pcpa.c (docs/pcpa.md) */
int cmd_locate(int argc, char **argv);
int cmd_pcpa_calibrate(int argc, char **argv);

/* ---------------------------------------------------------------- option framework (cli_args.c)
 * Every command takes -h/--help and a subset of the common options selected by cli_cmd.common;
 * its own options come as getopt_long entries and are handed to its cli_opt_fn. */
enum {
    CLI_CONFIG = 1u << 0,       /* -c, --config FILE */
    CLI_INPUT = 1u << 1,        /* -i, --input FILE (default -) */
    CLI_OUTPUT = 1u << 2,       /* -o, --output FILE (default -) */
    CLI_RECORDS = 1u << 3,      /* --strict and -q, --quiet (commands with per-line statuses) */
    CLI_NEED_CONFIG = 1u << 4,  /* --config is required */
};

/* "go on" from an option handler and from cli_parse; anything else is an exit code */
#define CLI_GO_ON (-1)

typedef struct {
    const char *name;      /* the subcommand, in every message: "psdrx NAME: ..." */
    void (*usage)(FILE *); /* the command's --help text */
    unsigned common;       /* CLI_* flags */
    const char *need;      /* message for a missing required option or a left-over argument
                              (NULL: "--config is required" / "unexpected argument") */
    const char *cfg_path;  /* --config (NULL unless given) */
    const char *in_path;   /* --input, "-" unless given */
    const char *out_path;  /* --output, "-" unless given */
    int strict, quiet;     /* --strict, --quiet */
    FILE *in, *out;        /* the streams of cli_open_streams, closed by cli_finish */
} cli_cmd;

/* The command's own options: CLI_GO_ON, or the exit code to stop with (after a message). */
typedef int (*cli_opt_fn)(void *ctx, int opt, const char *arg);

/* Parses argv: the common options of c->common, then extra (long options ending with a zero
 * entry, may be NULL) and extra_short (getopt short options, "" for none) through fn(ctx).
 * Returns CLI_GO_ON, or the exit code (PSDRX_EXIT_OK after --help, PSDRX_EXIT_USAGE). */
int cli_parse(cli_cmd *c, int argc, char **argv, const struct option *extra,
              const char *extra_short, cli_opt_fn fn, void *ctx);
/* "psdrx NAME: msg" (msg may be NULL: none) and the usage on stderr; PSDRX_EXIT_USAGE */
int cli_usage_error(const cli_cmd *c, const char *msg);
/* a finite number option (> 0 when positive): CLI_GO_ON, or PSDRX_EXIT_USAGE with a message */
int cli_opt_number(const cli_cmd *c, const char *opt, const char *arg, int positive,
                   double *out);
/* a decimal whole number in lo .. hi (digits only, no overflow): CLI_GO_ON, or
 * PSDRX_EXIT_USAGE with a message naming opt */
int cli_opt_uint(const cli_cmd *c, const char *opt, const char *arg, unsigned long long lo,
                 unsigned long long hi, unsigned long long *out);

/* ---------------------------------------------------------------- files and streams (cli_io.c) */
/* Opens c->in (want_in) and c->out (want_out) from --input / --output: CLI_GO_ON, or
 * PSDRX_EXIT_IO (message on stderr, nothing left open). */
int cli_open_streams(cli_cmd *c, int want_in, int want_out);
/* The common end of a command that streams lines: a read error on c->in, a write error on
 * c->out, "N of TOTAL UNIT not ok", both streams closed, then --strict. rc: the status so far;
 * returns the exit code. */
int cli_finish(cli_cmd *c, int rc, unsigned long long nbad, unsigned long long total,
               const char *unit);

/* "-" is stdin (mode "r...") or stdout, else the file; on failure "psdrx CMD: cannot open
 * WHAT ..." on stderr and NULL */
FILE *cli_open(const char *cmd, const char *path, const char *mode, const char *what);
/* closes f unless it is NULL or a standard stream */
void cli_close(FILE *f);

#endif
