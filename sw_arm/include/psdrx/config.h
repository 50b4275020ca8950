/*
 * psdrx configuration file (JSON, parsed with yyjson through psdrx/json.h). Schema: docs/app.md.
 * psdrx_config_load() validates every key and fills a psdrx_model; on error it returns -1
 * and writes a message naming the file, the key and the problem into err.
 */
#ifndef PSDRX_CONFIG_H
#define PSDRX_CONFIG_H

#include <stddef.h>

#include "psdrx/core.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PSDRX_MAX_AGENTS 16

#define PSDRX_MAX_COEFS 64
#define PSDRX_MAX_BANDS 8
#define PSDRX_MAX_TONE_DELAY 1000000   /* run.tone_delay limit [ADC samples] (0.1 s) */
#define PSDRX_MAX_TONE_LEAK 0.01       /* run.tone_leak limit off the diagonal (-20 dB) */
#define PSDRX_MAX_GOLD_SLOTS 8          /* run.gold_leak columns */
#define PSDRX_MAX_GOLD_LEAK 1.0         /* run.gold_leak entry limit */

typedef struct {
    int present;                      /* 1 when the optional "run" section exists */
    unsigned n_agents;
    struct {
        int id;                       /* agent id echoed in the output "agent" field */
        int kind;                     /* 0 tone, 1 gold */
        unsigned band;                /* tone band index in the PL (kind 0) */
        unsigned slot;                /* Gold code slot in the PL (kind 1) */
        unsigned code;                /* Gold code index in the family (kind 1) */
    } agent[PSDRX_MAX_AGENTS];
    double window_ms;                 /* tone sum-of-squares window [ms], default 10 */
    double hop_ms;                    /* hop between tone result sets [ms], default 1 */
    int noise_band;                   /* 1: subtract the PL's noise-reference band (default) */
    double noise_k[PSDRX_MAX_BANDS];  /* noise-power gain of band b relative to the reference
                                         band (default 1): V^2 = SUMSQ_b - noise_k[b] SUMSQ_ref */
    unsigned n_leak_bands;            /* run.tone_leak: its tone bands B (0: absent, no
                                         cross-band leakage) */
    double tone_leak[PSDRX_MAX_BANDS + 1][PSDRX_MAX_BANDS]; /* [b][j]: band b's power gain at
                                         band j's tone relative to band j's own (row B: the
                                         noise-reference band; python -m psdrx.design writes
                                         it); psdrx run unmixes it (tone_unmix in run.c) */
    unsigned n_gold_leak_bands, n_gold_leak_slots; /* run.gold_leak: rows, columns (0: absent) */
    double gold_leak[PSDRX_MAX_BANDS][PSDRX_MAX_GOLD_SLOTS]; /* [b][s]: the largest unmixed
                                         power sum_c S_b,c slot s's code alone puts into tone
                                         band b per unit of sum_c MAG_c^2 (python -m
                                         psdrx.design); a tone set within the detected codes'
                                         leakage is no_signal (sw_arm/src/run.c) */
    unsigned tone_delay[PSDRX_MAX_BANDS]; /* ADC samples from the pins to band b's sum of
                                         squares (default 0): a tone set is dated at its window
                                         end minus it (python -m psdrx.design writes it) */
    double min_snr_db;                /* tone band power over its noise floor below which a set
                                         is "no_signal" [dB], default 10 (sw_arm/src/run.c) */
    int gold_n;                       /* 9 or 10 */
    int gold_track;                   /* 1: psdrx run's grid tracking loop follows the agent of
                                         Gold slot 0 (default; psdrx/motion.h) */
    unsigned gold_thresh_peak2, gold_thresh_mean;   /* GOLD_THRESH fields (docs/gold_path.md) */
    unsigned gold_acq_shift;          /* GOLD_CFG.ACQ_SHIFT: right shift of the acquisition sum */
    unsigned n_coef_bands, n_coefs;   /* tone_coefs: bands x words (0: keep the PL's) */
    unsigned coefs[PSDRX_MAX_BANDS][PSDRX_MAX_COEFS];
} psdrx_run_config;

/* optional section "output": where `psdrx run` publishes besides its line output (docs/site.md) */
typedef struct {
    char mqtt[256];                   /* output.mqtt: broker URL ("" = none) */
    char receiver_id[65];             /* output.receiver_id: topic level psdrx/<id>/... */
    char mqtt_cafile[256];            /* output.mqtt_cafile: CA file for mqtts:// */
    double amp_sigma[PSDRX_NCH];      /* output.amp_sigma: RMS noise of the raw amplitudes (a
                                         number or 4), for the published covariance; 0 = none */
} psdrx_output_config;

typedef struct {
    psdrx_model model;
    psdrx_run_config run;
    psdrx_output_config output;
} psdrx_config;

/* Load and validate CONFIG.json. Returns 0 or -1 (err filled). */
int psdrx_config_load(const char *path, psdrx_config *cfg, char *err, size_t errlen);
/* Same from a NUL-terminated JSON text (name is used in messages). */
int psdrx_config_parse(const char *text, const char *name, psdrx_config *cfg, char *err,
                       size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
