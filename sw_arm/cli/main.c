/* psdrx — command-line front end. `psdrx --help` lists the subcommands. */
#include <stdio.h>
#include <string.h>

#include "cli.h"

#ifndef PSDRX_VERSION_STRING
#define PSDRX_VERSION_STRING "0.1.0"
#endif

static void usage(FILE *o)
{
    fprintf(o,
            "usage: psdrx <command> [options]\n"
            "\n"
            "PSD optical positioning receiver: electrode amplitudes -> 3-D positions.\n"
            "\n"
            "commands:\n"
            "  solve                 JSON lines of electrode values -> JSON lines of positions\n"
            "  calibrate-plane       plane of motion from a >= 5 LED template (seed eq 6-12)\n"
            "  calibrate-electrical  per-channel gain / offset / noise floor from dark and\n"
            "                        flat-field captures\n"
            "  calibrate-intrinsics  lens intrinsics + PSD nonlinearity from >= 3 template views\n"
            "  run                   configure the PL, wait for results, stream positions\n"
            "  probe                 open a device, check MAGIC / VERSION, print ID registers\n"
            "  bearing               PCPA: JSON lines of 16 amplitudes -> beacon bearings\n"
            "  locate                PCPA: bearings of one instant -> x, y, heading\n"
            "  pcpa-calibrate        PCPA: LS calibration matrix from a rotation capture\n"
            "\n"
            "  psdrx <command> --help   options of one command\n"
            "  psdrx --version          program version\n"
            "\n"
            "exit codes: 0 ok, 1 internal error, 2 usage, 3 config, 4 input/output,\n"
            "            5 bad records (solve --strict), 6 calibration failed, 7 device error\n"
            "documentation: docs/app.md (config schema, statuses), docs/deploy.md\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return PSDRX_EXIT_USAGE;
    }
    const char *c = argv[1];
    if (!strcmp(c, "--help") || !strcmp(c, "-h") || !strcmp(c, "help")) {
        usage(stdout);
        return PSDRX_EXIT_OK;
    }
    if (!strcmp(c, "--version")) {
        printf("psdrx %s\n", PSDRX_VERSION_STRING);
        return PSDRX_EXIT_OK;
    }
    if (!strcmp(c, "solve"))
        return cmd_solve(argc - 1, argv + 1);
    if (!strcmp(c, "calibrate-plane"))
        return cmd_calibrate_plane(argc - 1, argv + 1);
    if (!strcmp(c, "calibrate-electrical"))
        return cmd_calibrate_electrical(argc - 1, argv + 1);
    if (!strcmp(c, "calibrate-intrinsics"))
        return cmd_calibrate_intrinsics(argc - 1, argv + 1);
    if (!strcmp(c, "run"))
        return cmd_run(argc - 1, argv + 1);
    if (!strcmp(c, "probe"))
        return cmd_probe(argc - 1, argv + 1);
    if (!strcmp(c, "bearing"))
        return cmd_bearing(argc - 1, argv + 1);
    if (!strcmp(c, "locate"))
        return cmd_locate(argc - 1, argv + 1);
    if (!strcmp(c, "pcpa-calibrate"))
        return cmd_pcpa_calibrate(argc - 1, argv + 1);
    fprintf(stderr, "psdrx: unknown command \"%s\" (see psdrx --help)\n", c);
    return PSDRX_EXIT_USAGE;
}
