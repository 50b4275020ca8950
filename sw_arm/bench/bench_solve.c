/* bench_solve: positions per second of the core library (psdrx_solve) on records read from a
 * binary file of little-endian doubles (n x 4, order X1 X2 Y1 Y2), one host core.
 * usage: bench_solve CONFIG.json RECORDS.f64 [N]   (N: solve only the first N records)
 * Prints one JSON object: {"records", "ok", "seconds", "positions_per_s", "checksum"}. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "psdrx/config.h"
#include "psdrx/core.h"

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: bench_solve CONFIG.json RECORDS.f64 [N]\n");
        return 2;
    }
    psdrx_config cfg;
    char err[512];
    if (psdrx_config_load(argv[1], &cfg, err, sizeof err)) {
        fprintf(stderr, "bench_solve: %s\n", err);
        return 3;
    }
    FILE *f = fopen(argv[2], "rb");
    if (!f) {
        perror(argv[2]);
        return 4;
    }
    fseek(f, 0, SEEK_END);
    long bytes = ftell(f);
    fseek(f, 0, SEEK_SET);
    size_t n = (size_t)bytes / (4 * sizeof(double));
    if (argc > 3 && (size_t)strtoull(argv[3], NULL, 10) < n)
        n = (size_t)strtoull(argv[3], NULL, 10);
    double (*v)[4] = malloc(n * sizeof *v);
    if (!v || fread(v, sizeof *v, n, f) != n) {
        fprintf(stderr, "bench_solve: cannot read %zu records\n", n);
        return 4;
    }
    fclose(f);
    struct timespec t0, t1;
    size_t ok = 0;
    double sum = 0.0;
    psdrx_position p;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (size_t i = 0; i < n; i++) {
        if (psdrx_solve(&cfg.model, v[i], &p) == PSDRX_OK) {
            ok++;
            sum += p.x + p.y + p.z;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double s = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    printf("{\"records\": %zu, \"ok\": %zu, \"seconds\": %.6f, \"positions_per_s\": %.1f, "
           "\"checksum\": %.17g}\n",
           n, ok, s, s > 0 ? (double)n / s : 0.0, sum);
    free(v);
    return 0;
}
