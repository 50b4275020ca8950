/* psdrx CLI: files and streams of the subcommands (cli.h). */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"

FILE *cli_open(const char *cmd, const char *path, const char *mode, const char *what)
{
    if (!strcmp(path, "-"))
        return mode[0] == 'r' ? stdin : stdout;
    FILE *f = fopen(path, mode);
    if (!f)
        fprintf(stderr, "psdrx %s: cannot open %s \"%s\": %s\n", cmd, what, path,
                strerror(errno));
    return f;
}

void cli_close(FILE *f)
{
    if (f && f != stdin && f != stdout && f != stderr)
        fclose(f);
}

int cli_open_streams(cli_cmd *c, int want_in, int want_out)
{
    if (want_in && !(c->in = cli_open(c->name, c->in_path, "r", "input")))
        return PSDRX_EXIT_IO;
    if (want_out && !(c->out = cli_open(c->name, c->out_path, "w", "output"))) {
        cli_close(c->in);
        c->in = NULL;
        return PSDRX_EXIT_IO;
    }
    return CLI_GO_ON;
}

int cli_finish(cli_cmd *c, int rc, unsigned long long nbad, unsigned long long total,
               const char *unit)
{
    if (c->in && ferror(c->in) && rc == PSDRX_EXIT_OK) {
        fprintf(stderr, "psdrx %s: read error on input \"%s\"\n", c->name, c->in_path);
        rc = PSDRX_EXIT_IO;
    }
    if (c->out && (fflush(c->out) != 0 || ferror(c->out)) && rc == PSDRX_EXIT_OK) {
        fprintf(stderr, "psdrx %s: write error on output \"%s\"\n", c->name, c->out_path);
        rc = PSDRX_EXIT_IO;
    }
    if (nbad)
        fprintf(stderr, "psdrx %s: %llu of %llu %s not ok\n", c->name, nbad, total, unit);
    cli_close(c->in);
    if (c->out && c->out != stdout && fclose(c->out) != 0 && rc == PSDRX_EXIT_OK) {
        fprintf(stderr, "psdrx %s: write error on output \"%s\"\n", c->name, c->out_path);
        rc = PSDRX_EXIT_IO;
    }
    c->in = c->out = NULL;
    if (rc == PSDRX_EXIT_OK && c->strict && nbad)
        rc = PSDRX_EXIT_RECORDS;
    return rc;
}
