/*
 * psdrx run loop: configure the PL through a psdrx_dev (register map psdrx_regs.h), wait
 * for result interrupts, read each snapshot (capture-on-read, sequence counter checked) and
 * turn every agent's four electrode amplitudes into a position with psdrx_solve().
 *
 * Amplitudes: tone agent on band b: V_c = sqrt(max(SUMSQ[b][c] - k_b SUMSQ[noise][c], 0)) (the
 * noise-reference band is subtracted when CAPS2.NOISE_BAND and run.noise_band; k_b = run.noise_k[b],
 * default 1); Gold agent on
 * slot s: V_c = MAG[s][c] (already sqrt(I^2 + Q^2)); then the config's electrical calibration.
 * Time stamps: t = SEQ * hop / fs (tone), SEQ * (2^n - 1) * 200 / fs (Gold), fs = 10 MS/s.
 * Register map v1.2: TONE_HOP = hop in decimated samples (hop_ms * fs / CAPS2.DECIM, whole),
 * TONE_WINDOW = window_ms / hop_ms hops (1 .. 32), written while CTRL.TONE_EN = 0.
 */
#ifndef PSDRX_RUN_H
#define PSDRX_RUN_H

#include <stdint.h>

#include "psdrx/config.h"
#include "psdrx/regio.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PSDRX_FS_HZ 10e6

typedef struct {
    unsigned nch, nbands, nslots, adc_bits;
    unsigned coefs_per_band, decim, noise_band;
} psdrx_pl_caps;

typedef struct {
    unsigned long long snapshots;     /* result sets read */
    unsigned long long positions;     /* lines emitted */
    unsigned long long lost_sets;     /* SEQ jumps > 1 */
    unsigned long long missed_irqs;   /* interrupt count jumps > 1 */
    unsigned long long spurious;      /* interrupts with no new set */
    uint32_t flags_seen;              /* OR of FLAGS read */
} psdrx_run_stats;

/* called for every agent of every snapshot with its raw amplitudes v (before electrical
 * calibration; NULL for an undetected Gold code); return non-zero to stop */
typedef int (*psdrx_emit_fn)(void *ctx, double t, int agent, const char *status,
                             const psdrx_position *pos, const double *v);

typedef struct {
    unsigned long long max_snapshots; /* 0: until stopped */
    int timeout_ms;                   /* per interrupt wait */
    int configure;                    /* 1: program the PL first */
    volatile int *stop;               /* set asynchronously to stop (may be NULL) */
} psdrx_run_opts;

int psdrx_pl_read_caps(psdrx_dev *d, psdrx_pl_caps *caps, char *err, size_t errlen);
/* Program windows, coefficients, Gold slots and codes, clear and enable the interrupts,
 * enable the paths. Checks the config against the capabilities. */
int psdrx_pl_configure(psdrx_dev *d, const psdrx_config *cfg, const psdrx_pl_caps *caps,
                       char *err, size_t errlen);
/* Returns PSDRX_DEV_OK when max_snapshots were read, stop was set or a replay trace ended;
 * else the device error (err filled). */
int psdrx_run_loop(psdrx_dev *d, const psdrx_config *cfg, const psdrx_pl_caps *caps,
                   const psdrx_run_opts *opts, psdrx_emit_fn emit, void *ctx,
                   psdrx_run_stats *stats, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
