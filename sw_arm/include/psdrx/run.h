/*
 * psdrx run loop: configure the PL through a psdrx_dev (register map psdrx_regs.h), wait
 * for result interrupts, read each snapshot (capture-on-read, sequence counter checked) and
 * turn every agent's four electrode amplitudes into a position with psdrx_solve().
 *
 * Amplitudes: tone agent on band b: V_c = sqrt(max(SUMSQ[b][c] - k_b SUMSQ[noise][c], 0)) (the
 * noise-reference band is subtracted when CAPS2.NOISE_BAND and run.noise_band; k_b = run.noise_k[b],
 * default 1); Gold agent on
 * slot s: V_c = MAG[s][c] (already sqrt(I^2 + Q^2)); then the config's electrical calibration.
 * Time stamps, one per set: t = end of the set's window, (SEQ + K - 1) * hop / fs (tone, K hops
 * per window) minus the mean run.tone_delay of the bands the tone agents use, SEQ * (2^n - 1) *
 * (samples per chip) / fs (Gold), fs = 10 MS/s, plus the epoch after a PL restart; wall =
 * CLOCK_REALTIME when the set was read.
 *
 * Fault statuses (docs/faults.md): a tone set whose floor-removed band power is below
 * run.min_snr_db over its noise floor is "no_signal"; a Gold slot without detection is
 * "not_detected"; a set whose window may contain a saturated ADC sample (FLAGS.ADC_SAT, read
 * and cleared at every interrupt) is "adc_saturated" (position still computed); a PL that lost
 * its configuration (SCRATCH signature gone, or SEQ going backwards) gives one "pl_restart"
 * line (agent PSDRX_RUN_NO_AGENT), is reprogrammed and the run continues.
 * Register map (docs/regmap.md): TONE_HOP = hop in decimated samples (hop_ms * fs / CAPS2.DECIM, whole),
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
/* the duration of a Gold code period of degree n at sph ADC samples per half chip [s] */
static inline double psdrx_gold_period_s(int n, unsigned sph)
{
    return (double)((1u << n) - 1u) * (2.0 * (double)sph) / PSDRX_FS_HZ;
}
/* written to SCRATCH by psdrx_pl_configure: its loss means the PL was reset or reloaded */
#define PSDRX_RUN_SIGNATURE 0x5053524Eu
/* agent argument of the emit callback for a line that concerns no agent (pl_restart) */
#define PSDRX_RUN_NO_AGENT (-2147483647 - 1)
/* upper bound of the PL's publish latency (last sample of a window -> SEQ), added to the
 * saturation interval; the latencies themselves are measured on the RTL by `make test-tone`
 * (tone path, docs/tone_path.md) and `make bench-gold` (Gold path, docs/gold_path.md) */
#define PSDRX_RUN_PUBLISH_MARGIN_S 100e-6
/* livelock bounds: this many interrupts in a row without a new result set (IRQ_STATUS and
 * SEQ unchanged), or this many PL restarts in a row without a result set between them, end
 * the run with PSDRX_DEV_E_STUCK (psdrx run: exit 7, docs/faults.md) */
#define PSDRX_RUN_MAX_EMPTY_IRQS 1000
#define PSDRX_RUN_MAX_RESTARTS 8
/* psdrx_pl_configure: the config lacks what this PL needs to measure (band-pass coefficients
 * of a tone band in use); a configuration error, not a device error */
#define PSDRX_RUN_E_CONFIG 64

typedef struct {
    unsigned nch, nbands, nslots, adc_bits;
    unsigned coefs_per_band, decim, noise_band;
    unsigned gold_sph; /* ADC samples per half chip (CAPS3.GOLD_SPH): a chip is 2 * gold_sph */
    unsigned coef_bits; /* bits of one tone coefficient word (CAPS1.COEF_BITS) */
    unsigned gold_grid; /* 1: GOLD_GRID, INFO.GRID and the TRACK words exist (VERSION 1.4 on) */
} psdrx_pl_caps;

typedef struct {
    unsigned long long snapshots;     /* result sets read */
    unsigned long long positions;     /* lines emitted */
    unsigned long long lost_sets;     /* SEQ jumps > 1 */
    unsigned long long missed_irqs;   /* interrupt count jumps > 1 */
    unsigned long long spurious;      /* interrupts with no new set */
    unsigned long long no_signal;     /* tone lines with status no_signal */
    unsigned long long not_detected;  /* Gold lines with status not_detected */
    unsigned long long saturated;     /* lines with status adc_saturated */
    unsigned long long restarts;      /* PL restarts handled (pl_restart lines) */
    uint32_t flags_seen;              /* OR of FLAGS read */
} psdrx_run_stats;

/* One output line: every agent of every result set, and one line per PL restart. */
typedef struct {
    unsigned long long set;           /* number of the result set in this run, 1, 2, ... (a
                                         pl_restart line takes a number of its own) */
    double t;                         /* PL time of the set [s], one value for all its lines */
    double wall;                      /* CLOCK_REALTIME when the set was read [s since epoch] */
    int agent;                        /* PSDRX_RUN_NO_AGENT on the pl_restart line */
    const char *status;
    const psdrx_position *pos;        /* the position when status is ok / adc_saturated */
    const double *v;                  /* raw amplitudes (before electrical calibration); NULL
                                         for an undetected Gold code and pl_restart */
    int last;                         /* the last line of its set (the caller may flush) */
    int has_dt;                       /* a detected Gold line: */
    double dt;                        /* its chip weights' centroid minus the period's centre [s]
                                         (psdrx_gold_dt); its position is corrected for it */
} psdrx_emit_line;

/* called for every line; return non-zero to stop */
typedef int (*psdrx_emit_fn)(void *ctx, const psdrx_emit_line *line);

typedef struct {
    unsigned long long max_snapshots; /* 0: until stopped */
    int timeout_ms;                   /* longest wait without an interrupt (the wait is cut into
                                         slices of a few result periods, the PL signature
                                         checked after each when configure) */
    int configure;                    /* 1: the caller programmed the PL with
                                         psdrx_pl_configure: watch the SCRATCH signature and
                                         reprogram the PL after a restart */
    volatile int *stop;               /* set asynchronously to stop (may be NULL) */
} psdrx_run_opts;

int psdrx_pl_read_caps(psdrx_dev *d, psdrx_pl_caps *caps, char *err, size_t errlen);
/* Program windows, coefficients, Gold slots and codes, clear and enable the interrupts,
 * enable the paths. Checks the config against the capabilities; PSDRX_RUN_E_CONFIG when a tone
 * band in use (or the noise reference) has no run.tone_coefs words. */
int psdrx_pl_configure(psdrx_dev *d, const psdrx_config *cfg, const psdrx_pl_caps *caps,
                       char *err, size_t errlen);
/* The unmixing of a tone set (psdrx.calib.tone_unmix, docs/app.md): u (n x n, n = nbands +
 * use_noise) with [S_0 .. S_{B-1}, n_floor] = u . [SUMSQ_0 .. SUMSQ_{B-1}, SUMSQ_ref] per
 * channel, inverting SUMSQ_b = sum_j run.tone_leak[b][j] S_j + run.noise_k[b] n_floor and
 * SUMSQ_ref = sum_j run.tone_leak[B][j] S_j + n_floor (without run.tone_leak: no leakage, so
 * S_b = SUMSQ_b - noise_k[b] SUMSQ_ref).  PSDRX_RUN_E_CONFIG (err filled) when run.tone_leak
 * is for another number of bands than the PL's, or cannot be inverted without pivoting. */
int psdrx_tone_unmix(const psdrx_run_config *r, unsigned nbands, int use_noise,
                     double u[PSDRX_MAX_BANDS + 1][PSDRX_MAX_BANDS + 1], unsigned *n,
                     char *err, size_t errlen);
/* The centre of tone band b's band-pass [Hz] from its run.tone_coefs words: the mean pole
 * angle of its sections (words alpha, beta of a section: poles r e^(+-j theta), alpha =
 * r cos theta, beta = r sin theta) at the decimated rate; NAN without words for band b. */
double psdrx_band_centre_hz(const psdrx_run_config *r, unsigned b, const psdrx_pl_caps *caps);
/* Tone bands in use beside Gold agents that are not on a harmonic (2, 3, ...) of the Gold
 * carrier, within 1 % of it: inside the carrier's BPSK spectrum a Gold agent's light biases
 * the band's powers far above the noise (docs/tone_path.md, "Tones beside Gold codes"). The
 * bands of the tone agents and, when it is used, the noise reference (index caps->nbands) are
 * checked (those with run.tone_coefs words), only when the config has both tone and Gold
 * agents. Returns how many bands lie off the harmonics; msg names them and the harmonics
 * below the tone path's Nyquist limit. */
unsigned psdrx_gold_tone_overlap(const psdrx_run_config *r, const psdrx_pl_caps *caps,
                                 char *msg, size_t msglen);
/* Returns PSDRX_DEV_OK when max_snapshots were read, stop was set (also when a signal ended
 * a device wait, PSDRX_DEV_E_INTR) or a replay trace ended; PSDRX_DEV_E_STUCK at a livelock
 * bound; PSDRX_RUN_E_CONFIG when the tone sets cannot be unmixed (psdrx_tone_unmix); else the
 * device error (err filled). */
int psdrx_run_loop(psdrx_dev *d, const psdrx_config *cfg, const psdrx_pl_caps *caps,
                   const psdrx_run_opts *opts, psdrx_emit_fn emit, void *ctx,
                   psdrx_run_stats *stats, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
