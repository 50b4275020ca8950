/* psdrx run loop (see include/psdrx/run.h). */
#include "psdrx/run.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "psdrx/motion.h"
#include "psdrx_regs.h"

#define RD(off, var)                                                                           \
    do {                                                                                       \
        int rc_ = psdrx_dev_read32(d, (off), &(var));                                          \
        if (rc_) {                                                                             \
            snprintf(err, errlen, "%s", psdrx_dev_error(d));                                   \
            return rc_;                                                                        \
        }                                                                                      \
    } while (0)
#define WR(off, val)                                                                           \
    do {                                                                                       \
        int rc_ = psdrx_dev_write32(d, (off), (val));                                          \
        if (rc_) {                                                                             \
            snprintf(err, errlen, "%s", psdrx_dev_error(d));                                   \
            return rc_;                                                                        \
        }                                                                                      \
    } while (0)

static unsigned field(uint32_t v, uint32_t mask)
{
    while (mask && !(mask & 1u)) {
        mask >>= 1;
        v >>= 1;
    }
    return (unsigned)(v & mask);
}

int psdrx_pl_read_caps(psdrx_dev *d, psdrx_pl_caps *c, char *err, size_t errlen)
{
    uint32_t c0, c2, c3;
    uint32_t c1, ver;
    RD(PSDRX_VERSION_OFFSET, ver);
    RD(PSDRX_CAPS0_OFFSET, c0);
    RD(PSDRX_CAPS1_OFFSET, c1);
    RD(PSDRX_CAPS2_OFFSET, c2);
    RD(PSDRX_CAPS3_OFFSET, c3);
    c->nch = field(c0, PSDRX_CAPS0_NCH_MASK);
    c->nbands = field(c0, PSDRX_CAPS0_NBANDS_MASK);
    c->nslots = field(c0, PSDRX_CAPS0_NSLOTS_MASK);
    c->adc_bits = field(c0, PSDRX_CAPS0_ADC_BITS_MASK);
    c->noise_band = field(c2, PSDRX_CAPS2_NOISE_BAND_MASK);
    c->coefs_per_band = field(c2, PSDRX_CAPS2_COEFS_PER_BAND_MASK);
    c->decim = field(c2, PSDRX_CAPS2_DECIM_MASK);
    c->gold_sph = field(c3, PSDRX_CAPS3_GOLD_SPH_MASK);
    c->coef_bits = field(c1, PSDRX_CAPS1_COEF_BITS_MASK);
    c->gold_grid = (ver >> 16) == PSDRX_VERSION_MAJOR && (ver & 0xffffu) >= 4u;
    if (c->nch != 4) {
        snprintf(err, errlen, "PL reports %u channels (CAPS0 0x%08x); the app needs 4", c->nch,
                 c0);
        return PSDRX_DEV_E_ID;
    }
    if ((c->nbands + c->noise_band) * 4 > PSDRX_TONE_RES_SUMSQ_LO_COUNT ||
        c->nslots > PSDRX_GOLD_CODE_COUNT) {
        snprintf(err, errlen, "PL capabilities (%u bands, %u slots) exceed this register map",
                 c->nbands, c->nslots);
        return PSDRX_DEV_E_ID;
    }
    if (c->gold_sph == 0) {
        snprintf(err, errlen, "PL reports 0 samples per half chip (CAPS3 0x%08x)", c3);
        return PSDRX_DEV_E_ID;
    }
    return PSDRX_DEV_OK;
}

int psdrx_pl_configure(psdrx_dev *d, const psdrx_config *cfg, const psdrx_pl_caps *c,
                       char *err, size_t errlen)
{
    const psdrx_run_config *r = &cfg->run;
    int tone = 0, gold = 0;
    unsigned slot_en = 0, need = 0; /* need: coefficient bands the tone agents use */
    for (unsigned i = 0; i < r->n_agents; i++) {
        if (r->agent[i].kind == 0) {
            tone = 1;
            if (r->agent[i].band >= c->nbands) {
                snprintf(err, errlen, "run.agents[%u]: band %u but the PL has %u tone bands", i,
                         r->agent[i].band, c->nbands);
                return PSDRX_DEV_E_ARG;
            }
            if (r->agent[i].band + 1 > need)
                need = r->agent[i].band + 1;
        } else {
            gold = 1;
            if (r->agent[i].slot >= c->nslots) {
                snprintf(err, errlen, "run.agents[%u]: gold_slot %u but the PL has %u slots", i,
                         r->agent[i].slot, c->nslots);
                return PSDRX_DEV_E_ARG;
            }
            slot_en |= 1u << r->agent[i].slot;
        }
    }
    if (r->n_coef_bands &&
        (r->n_coefs != c->coefs_per_band || r->n_coef_bands > c->nbands + c->noise_band)) {
        snprintf(err, errlen,
                 "run.tone_coefs: %u bands x %u words, the PL takes up to %u bands x %u words",
                 r->n_coef_bands, r->n_coefs, c->nbands + c->noise_band, c->coefs_per_band);
        return PSDRX_DEV_E_ARG;
    }
    /* A PL reset clears the band-pass coefficients: a tone band without its words (or, with
     * the noise reference in use, a bank without the reference band's) measures nothing and
     * every line would be no_signal. */
    if (tone && r->noise_band && c->noise_band)
        need = c->nbands + 1;
    if (tone && r->n_coef_bands < need) {
        snprintf(err, errlen,
                 "run.tone_coefs: %u bands of band-pass coefficients, the tone agents%s need "
                 "%u (a PL reset clears them): generate them with python -m psdrx.design "
                 "(docs/app.md)",
                 r->n_coef_bands, r->noise_band && c->noise_band ? " and the noise reference" : "",
                 need);
        return PSDRX_RUN_E_CONFIG;
    }
    if (tone) { /* the tone sets can be unmixed with this PL's bands (run.tone_leak) */
        double u[PSDRX_MAX_BANDS + 1][PSDRX_MAX_BANDS + 1];
        unsigned nu;
        int rc = psdrx_tone_unmix(r, c->nbands, r->noise_band && c->noise_band, u, &nu, err,
                                  errlen);
        if (rc)
            return rc;
    }
    if (r->n_gold_leak_bands &&
        (r->n_gold_leak_bands != c->nbands || r->n_gold_leak_slots > c->nslots)) {
        snprintf(err, errlen,
                 "run.gold_leak: %u bands x %u slots, the PL has %u tone bands and %u slots "
                 "(python -m psdrx.design writes it for the config's bank)",
                 r->n_gold_leak_bands, r->n_gold_leak_slots, c->nbands, c->nslots);
        return PSDRX_RUN_E_CONFIG;
    }
    /* TONE_HOP in decimated samples, TONE_WINDOW in hops (docs/regmap.md) */
    double hop_adc = r->hop_ms * 1e-3 * PSDRX_FS_HZ;
    double hop_dec = c->decim ? hop_adc / c->decim : 0.0;
    double hops = r->window_ms / r->hop_ms;
    uint32_t hop_max = PSDRX_TONE_HOP_SAMPLES_MASK >> PSDRX_TONE_HOP_SAMPLES_SHIFT;
    uint32_t hops_max = PSDRX_TONE_WINDOW_HOPS_MASK >> PSDRX_TONE_WINDOW_HOPS_SHIFT;
    if (tone && (c->decim == 0 || fabs(hop_dec - floor(hop_dec + 0.5)) > 1e-9 || hop_dec < 1.0 ||
                 hop_dec > hop_max || llround(hops) < 1 || llround(hops) > (long long)hops_max)) {
        snprintf(err, errlen,
                 "run.hop_ms %.6g ms = %.6g decimated samples (DECIM %u) must be a whole number "
                 "in 1 .. %u, and window_ms / hop_ms = %.6g in 1 .. %u",
                 r->hop_ms, hop_dec, c->decim, hop_max, hops, hops_max);
        return PSDRX_DEV_E_ARG;
    }
    WR(PSDRX_CTRL_OFFSET, 0);
    WR(PSDRX_IRQ_EN_OFFSET, 0);
    WR(PSDRX_FLAGS_OFFSET, 0xffffffffu); /* W1C: start from clean sticky flags */
    if (tone) {
        WR(PSDRX_TONE_WINDOW_OFFSET, (uint32_t)llround(hops));
        WR(PSDRX_TONE_HOP_OFFSET, (uint32_t)llround(hop_dec));
    }
    for (unsigned b = 0; b < r->n_coef_bands; b++)
        for (unsigned k = 0; k < r->n_coefs; k++) {
            WR(PSDRX_TONE_COEF_ADDR_OFFSET, b * c->coefs_per_band + k);
            WR(PSDRX_TONE_COEF_DATA_OFFSET, r->coefs[b][k]);
        }
    WR(PSDRX_TONE_COMMIT_OFFSET, PSDRX_TONE_COMMIT_COMMIT_MASK);
    if (gold) {
        for (unsigned i = 0; i < r->n_agents; i++)
            if (r->agent[i].kind == 1)
                WR(PSDRX_GOLD_CODE_OFFSET(r->agent[i].slot), r->agent[i].code);
        WR(PSDRX_GOLD_THRESH_OFFSET, (r->gold_thresh_mean << 16) | r->gold_thresh_peak2);
        if (c->gold_grid)
            WR(PSDRX_GOLD_GRID_OFFSET, 0); /* the grid as after reset until the loop moves it */
        WR(PSDRX_GOLD_CFG_OFFSET, (uint32_t)r->gold_n | (slot_en << PSDRX_GOLD_CFG_SLOT_EN_SHIFT) |
                                      (r->gold_acq_shift << PSDRX_GOLD_CFG_ACQ_SHIFT_SHIFT));
        WR(PSDRX_GOLD_APPLY_OFFSET, PSDRX_GOLD_APPLY_APPLY_MASK);
    }
    /* the PL rejects out-of-range words, windows, codes with FLAGS.CFG_ERR */
    uint32_t fl;
    RD(PSDRX_FLAGS_OFFSET, fl);
    if (fl & PSDRX_FLAGS_CFG_ERR_MASK) {
        uint32_t tf, gf;
        RD(PSDRX_TONE_FLAGS_OFFSET, tf);
        RD(PSDRX_GOLD_FLAGS_OFFSET, gf);
        snprintf(err, errlen,
                 "the PL rejected the configuration: FLAGS 0x%08x (CFG_ERR), TONE_FLAGS 0x%08x, "
                 "GOLD_FLAGS 0x%08x (docs/regmap.md; check run.tone_coefs, window/hop, codes)",
                 fl, tf, gf);
        return PSDRX_DEV_E_ARG;
    }
    WR(PSDRX_IRQ_STATUS_OFFSET, 0xffffffffu);
    WR(PSDRX_IRQ_EN_OFFSET, (tone ? PSDRX_IRQ_EN_TONE_MASK : 0u) |
                                (gold ? PSDRX_IRQ_EN_GOLD_MASK : 0u));
    /* One write enables the paths and the ADC capture together, so both paths see the same
     * first sample. */
    WR(PSDRX_CTRL_OFFSET, (tone ? PSDRX_CTRL_TONE_EN_MASK : 0u) |
                              (gold ? PSDRX_CTRL_GOLD_EN_MASK : 0u) | PSDRX_CTRL_ADC_EN_MASK);
    /* last: a reset during the configuration leaves SCRATCH at its reset value */
    WR(PSDRX_SCRATCH_OFFSET, PSDRX_RUN_SIGNATURE);
    return PSDRX_DEV_OK;
}

double psdrx_band_centre_hz(const psdrx_run_config *r, unsigned b, const psdrx_pl_caps *c)
{
    unsigned bits = c->coef_bits;
    if (b >= r->n_coef_bands || r->n_coefs < 4 || bits < 2 || bits > 32 || c->decim == 0)
        return NAN;
    double sum = 0.0;
    unsigned nsec = r->n_coefs / 4;
    for (unsigned s = 0; s < nsec; s++) {
        double ab[2];
        for (unsigned k = 0; k < 2; k++) { /* COEF_BITS-bit two's complement, zero- or
                                              sign-extended to 32 bits */
            uint64_t w = r->coefs[b][4 * s + k] & ((bits == 32 ? 0 : 1ull << bits) - 1ull);
            ab[k] = (double)(int64_t)w - ((w >> (bits - 1)) & 1u ? (double)(1ull << bits) : 0.0);
        }
        sum += atan2(ab[1], ab[0]);
    }
    return sum / nsec * (PSDRX_FS_HZ / c->decim) / 6.283185307179586; /* 2 pi */
}

/* append to msg (capacity cap, *len used), truncating */
static void appendf(char *msg, size_t cap, size_t *len, const char *fmt, ...)
{
    if (cap == 0 || *len + 1 >= cap)
        return;
    va_list ap;
    va_start(ap, fmt);
    int w = vsnprintf(msg + *len, cap - *len, fmt, ap);
    va_end(ap);
    if (w > 0)
        *len += (size_t)w < cap - 1 - *len ? (size_t)w : cap - 1 - *len;
}

unsigned psdrx_gold_tone_overlap(const psdrx_run_config *r, const psdrx_pl_caps *c, char *msg,
                                 size_t msglen)
{
    int tone = 0, gold = 0;
    unsigned used = 0; /* bit b: band b in use */
    for (unsigned i = 0; i < r->n_agents; i++) {
        if (r->agent[i].kind == 0) {
            tone = 1;
            if (r->agent[i].band < 32)
                used |= 1u << r->agent[i].band;
        } else
            gold = 1;
    }
    if (msglen)
        msg[0] = '\0';
    if (!tone || !gold || c->gold_sph == 0 || c->decim == 0)
        return 0;
    if (r->noise_band && c->noise_band && c->nbands < 32)
        used |= 1u << c->nbands;
    double fc = PSDRX_FS_HZ / (2.0 * c->gold_sph), nyq = PSDRX_FS_HZ / c->decim / 2.0;
    unsigned n = 0;
    size_t len = 0;
    for (unsigned b = 0; b < 32; b++) {
        if (!(used & (1u << b)))
            continue;
        double f = psdrx_band_centre_hz(r, b, c);
        double k = floor(f / fc + 0.5);
        if (!isfinite(f) || (k >= 2.0 && fabs(f - k * fc) <= 0.01 * fc))
            continue; /* no words (the PL's kept, --no-configure): nothing to judge */
        n++;
        appendf(msg, msglen, &len, "%s%s %u (%.1f kHz)", n == 1 ? "" : ", ",
                b == c->nbands ? "noise reference band" : "tone band", b, f / 1e3);
    }
    if (n) {
        appendf(msg, msglen, &len,
                ": inside the %.1f kHz Gold carrier's BPSK spectrum, the Gold agents' light "
                "biases their powers (docs/tone_path.md, \"Tones beside Gold codes\"); bands "
                "on the carrier's harmonics below %.1f kHz:", fc / 1e3, nyq / 1e3);
        for (double k = 2.0; k * fc < nyq; k += 1.0)
            appendf(msg, msglen, &len, " %.1f kHz", k * fc / 1e3);
    }
    return n;
}

/* CLOCK_REALTIME [s since the epoch] */
static double wall_now(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_REALTIME, &ts) != 0)
        return 0.0;
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int read64(psdrx_dev *d, uint32_t lo_off, uint32_t hi_off, double *out, char *err,
                  size_t errlen)
{
    uint32_t lo, hi;
    RD(lo_off, lo);
    RD(hi_off, hi);
    *out = (double)(((uint64_t)hi << 32) | lo);
    return PSDRX_DEV_OK;
}

/* The four channels' sums of squares of tone band (or noise band) j */
static int read_band(psdrx_dev *d, unsigned j, double out[4], char *err, size_t errlen)
{
    for (unsigned ch = 0; ch < 4; ch++) {
        unsigned i = j * 4 + ch;
        int rc = read64(d, PSDRX_TONE_RES_SUMSQ_LO_OFFSET(i), PSDRX_TONE_RES_SUMSQ_HI_OFFSET(i),
                        &out[ch], err, errlen);
        if (rc)
            return rc;
    }
    return PSDRX_DEV_OK;
}

/* State of one run: sequence counters, the PL time seen, the saturation intervals and the
 * epoch (PL time before the last restart). Times are PL time since the paths were enabled [s]. */
#define SAT_MAX 64
typedef struct {
    int have_t, have_g;
    uint32_t last_t, last_g;
    double t_seen;       /* end of the newest set read since the (re)enable */
    double flags_lo;     /* t_seen when FLAGS was last read (or cleared by the configuration) */
    int open;            /* a FLAGS read saw ADC_SAT; upper end not known yet */
    double open_lo;
    double sat_lo[SAT_MAX], sat_hi[SAT_MAX];
    unsigned nsat, sat_next;
    uint32_t last_fl;
    double epoch;        /* added to every t: PL time accumulated before the last restart */
    int restart;         /* restart detected: reprogram before the next wait */
    psdrx_motion motion; /* the Gold agents' previous periods (psdrx/motion.h) */
    double gold_m2[PSDRX_MAX_GOLD_SLOTS]; /* sum_c MAG_c^2 of each slot's newest detected
                                            period, ending at gold_t (for run.gold_leak) */
    double gold_t[PSDRX_MAX_GOLD_SLOTS];
    int gold_have[PSDRX_MAX_GOLD_SLOTS];
    psdrx_grid grid;     /* the Gold grid tracking loop (psdrx/motion.h) */
    int grid_have;       /* grid_last holds the INFO.GRID of the newest Gold period */
    unsigned grid_last;
    unsigned long long slipped; /* ADC samples the Gold path dropped since its (re)enable */
} run_state;

/* The unmixing of the tone sets, fixed for the run */
typedef struct {
    int use_noise;       /* the noise-reference band is subtracted (run.noise_band, CAPS2) */
    unsigned n;          /* rows of u: the tone bands (+ the noise band with use_noise) */
    double u[PSDRX_MAX_BANDS + 1][PSDRX_MAX_BANDS + 1]; /* psdrx_tone_unmix */
} tone_unmix_t;

static void state_enable(run_state *rs)
{
    double epoch = rs->epoch;
    memset(rs, 0, sizeof *rs);
    rs->epoch = epoch;
    rs->flags_lo = -INFINITY; /* FLAGS cleared before the paths were enabled */
}

/* A FLAGS read: if it saw ADC_SAT, saturated samples arrived after the previous read, whose
 * PL time was at least flags_lo; the interval stays open until the next set is read. */
static void sat_note_read(run_state *rs, uint32_t fl)
{
    if ((fl & PSDRX_FLAGS_ADC_SAT_MASK) && !rs->open) {
        rs->open = 1;
        rs->open_lo = rs->flags_lo;
    }
    rs->flags_lo = rs->t_seen;
}

/* A set ending at t_end with period T was read after the FLAGS read: the read happened before
 * the next set (t_end + T) was published, which bounds the open interval. */
static void sat_close(run_state *rs, double t_end, double T)
{
    if (!rs->open)
        return;
    double lo = rs->open_lo, hi = t_end + T + PSDRX_RUN_PUBLISH_MARGIN_S;
    rs->open = 0;
    unsigned last = (rs->sat_next + SAT_MAX - 1) % SAT_MAX;
    if (rs->nsat && lo <= rs->sat_hi[last]) { /* continues the previous interval */
        if (hi > rs->sat_hi[last])
            rs->sat_hi[last] = hi;
        return;
    }
    rs->sat_lo[rs->sat_next] = lo;
    rs->sat_hi[rs->sat_next] = hi;
    rs->sat_next = (rs->sat_next + 1) % SAT_MAX;
    if (rs->nsat < SAT_MAX)
        rs->nsat++;
}

/* may the window (a, b] contain a saturated sample? */
static int sat_hit(const run_state *rs, double a, double b)
{
    if (rs->open && b > rs->open_lo)
        return 1;
    for (unsigned i = 0; i < rs->nsat; i++)
        if (rs->sat_lo[i] < b && rs->sat_hi[i] > a)
            return 1;
    return 0;
}

/* check a SEQ value against the previous one; returns 1 if it is a new set; a SEQ below the
 * previous one means the PL was reset (rs->restart) */
static int seq_step(uint32_t seq, int *have, uint32_t *last, psdrx_run_stats *st,
                    run_state *rs, const char *area)
{
    if (*have && seq < *last) {
        fprintf(stderr, "psdrx run: %s SEQ went back from %u to %u: PL restarted\n", area,
                *last, seq);
        rs->restart = 1;
        return 0;
    }
    if (seq == 0 || (*have && seq == *last))
        return 0;
    if (*have && seq - *last > 1u) {
        st->lost_sets += seq - *last - 1u;
        fprintf(stderr, "psdrx run: %s result sets %u .. %u lost (read too slowly)\n", area,
                *last + 1u, seq - 1u);
    }
    *have = 1;
    *last = seq;
    return 1;
}

/* The line of agent a in the set ln: status NULL solves v (ok, a solver status, or
 * adc_saturated with the position when sat says the window may hold clipped samples); a
 * status given (no_signal, not_detected) is the line's. v NULL: a line without amplitudes. */
/* mo: the Gold lines' motion state (NULL for a tone line), period_s the Gold period */
static void emit_agent(const psdrx_config *cfg, unsigned a, const char *status, const double *v,
                       int sat, int last, psdrx_emit_line *ln, psdrx_emit_fn emit, void *ctx,
                       psdrx_run_stats *st, int *stop_req, psdrx_motion *mo, double period_s)
{
    psdrx_position pos;
    int solved_ok = 0;
    if (!status) {
        psdrx_status s = psdrx_solve(&cfg->model, v, &pos);
        status = psdrx_status_name(s);
        solved_ok = s == PSDRX_OK && !sat;
        if (s == PSDRX_OK && sat) {
            status = "adc_saturated";
            st->saturated++;
        }
    }
    if (mo) /* the position stands for the period's centre (psdrx/motion.h) */
        psdrx_motion_correct(mo, cfg->run.agent[a].id, ln->t, period_s, ln->has_dt ? ln->dt : 0.0,
                             solved_ok && ln->has_dt, &pos);
    st->positions++;
    ln->agent = cfg->run.agent[a].id;
    ln->status = status;
    ln->pos = &pos;
    ln->v = v;
    ln->last = last;
    if (emit(ctx, ln))
        *stop_req = 1;
    ln->pos = NULL;
}

int psdrx_tone_unmix(const psdrx_run_config *r, unsigned nbands, int use_noise,
                     double u[PSDRX_MAX_BANDS + 1][PSDRX_MAX_BANDS + 1], unsigned *n_out,
                     char *err, size_t errlen)
{
    if (nbands < 1 || nbands > PSDRX_MAX_BANDS) {
        snprintf(err, errlen, "the PL has %u tone bands, psdrx takes 1 .. %d", nbands,
                 PSDRX_MAX_BANDS);
        return PSDRX_RUN_E_CONFIG;
    }
    if (r->n_leak_bands && r->n_leak_bands != nbands) {
        snprintf(err, errlen,
                 "run.tone_leak is for %u tone bands, the PL has %u: generate it for this "
                 "band plan with python -m psdrx.design (docs/app.md)",
                 r->n_leak_bands, nbands);
        return PSDRX_RUN_E_CONFIG;
    }
    /* [M | I] with M[b][j] = leak (identity without run.tone_leak), M[b][B] = noise_k[b],
     * M[B][B] = 1; Gauss-Jordan without pivoting, as psdrx.calib.tone_unmix (the same bits) */
    unsigned n = nbands + (use_noise ? 1u : 0u);
    double a[PSDRX_MAX_BANDS + 1][2 * (PSDRX_MAX_BANDS + 1)];
    for (unsigned i = 0; i < n; i++) {
        for (unsigned j = 0; j < nbands; j++)
            a[i][j] = r->n_leak_bands ? r->tone_leak[i][j] : (i == j ? 1.0 : 0.0);
        if (use_noise)
            a[i][nbands] = i < nbands ? r->noise_k[i] : 1.0;
        for (unsigned j = 0; j < n; j++)
            a[i][n + j] = i == j ? 1.0 : 0.0;
    }
    for (unsigned col = 0; col < n; col++) {
        double piv = a[col][col];
        if (!(fabs(piv) >= 0.5)) {
            snprintf(err, errlen,
                     "run.tone_leak with run.noise_k cannot be unmixed (pivot %.17g at band %u): "
                     "the leakage must be a small perturbation of the identity",
                     piv, col);
            return PSDRX_RUN_E_CONFIG;
        }
        for (unsigned j = 0; j < 2 * n; j++)
            a[col][j] = a[col][j] / piv;
        for (unsigned i = 0; i < n; i++) {
            double f = a[i][col];
            if (i != col && f != 0.0)
                for (unsigned j = 0; j < 2 * n; j++)
                    a[i][j] = a[i][j] - f * a[col][j];
        }
    }
    for (unsigned i = 0; i < n; i++)
        for (unsigned j = 0; j < n; j++)
            u[i][j] = a[i][n + j];
    *n_out = n;
    return PSDRX_DEV_OK;
}

static int do_tone(psdrx_dev *d, const psdrx_config *cfg, const psdrx_pl_caps *c,
                   const tone_unmix_t *tu, psdrx_emit_fn emit, void *ctx, psdrx_run_stats *st,
                   run_state *rs, int *stop_req, char *err, size_t errlen)
{
    const psdrx_run_config *r = &cfg->run;
    uint32_t seq;
    RD(PSDRX_TONE_RES_SEQ_OFFSET, seq); /* latches the set */
    if (!seq_step(seq, &rs->have_t, &rs->last_t, st, rs, "tone"))
        return PSDRX_DEV_OK;
    st->snapshots++;
    /* Set SEQ (1, 2, ...) is the window of hops SEQ-1 .. SEQ+K-2 (K hops per window): t_end is
     * the PL time of the end of that window since the paths were enabled.  A band's samples
     * reach its sums run.tone_delay[b] ADC samples late, so its line is dated
     * t = t_end - delay (the input that window measured ends there). */
    double hop_n = (double)llround(r->hop_ms * 1e-3 * PSDRX_FS_HZ), hop_s = hop_n / PSDRX_FS_HZ;
    double k = (double)llround(r->window_ms / r->hop_ms);
    double end_n = ((double)seq + k - 1.0) * hop_n;              /* exact: an integer */
    double t_end = end_n / PSDRX_FS_HZ;                          /* as the model chain rounds it */
    double gold_p = psdrx_gold_period_s(r->gold_n, c->gold_sph);
    sat_close(rs, t_end, hop_s);
    if (t_end > rs->t_seen)
        rs->t_seen = t_end;
    /* the sums of squares of the bands the unmixing needs, each read once (the noise band
     * first, then in the agents' order): ss[j][ch] valid when have[j] */
    unsigned nu = tu->n, nb_ref = c->nbands;
    double ss[PSDRX_MAX_BANDS + 1][4];
    int have[PSDRX_MAX_BANDS + 1] = {0};
    if (tu->use_noise) {
        int rc = read_band(d, nb_ref, ss[nb_ref], err, errlen);
        if (rc)
            return rc;
        have[nb_ref] = 1;
    }
    double thr = pow(10.0, r->min_snr_db / 10.0);
    /* one t for the set: the window end minus the mean delay of the bands in use */
    double dsum = 0.0;
    unsigned ntone = 0, last_a = 0;
    for (unsigned a = 0; a < r->n_agents; a++)
        if (r->agent[a].kind == 0) {
            dsum += (double)r->tone_delay[r->agent[a].band];
            ntone++;
            last_a = a;
        }
    psdrx_emit_line ln = {.set = st->snapshots + st->restarts,
                          .t = rs->epoch + (end_n - (ntone ? dsum / ntone : 0.0)) / PSDRX_FS_HZ,
                          .wall = wall_now()};
    for (unsigned a = 0; a < r->n_agents && !*stop_req; a++) {
        if (r->agent[a].kind != 0)
            continue;
        double v[4], sig = 0.0, floor_p = 0.0;
        double t = (end_n - (double)r->tone_delay[r->agent[a].band]) / PSDRX_FS_HZ;
        /* a clipped sample in the window's input or during the delay after it disturbs it */
        int sat = sat_hit(rs, t - k * hop_s, t_end);
        unsigned b = r->agent[a].band;
        for (unsigned j = 0; j < nu; j++)
            if (!have[j] && (tu->u[b][j] != 0.0 ||
                             (tu->use_noise && tu->u[nb_ref][j] != 0.0))) {
                int rc = read_band(d, j, ss[j], err, errlen);
                if (rc)
                    return rc;
                have[j] = 1;
            }
        for (unsigned ch = 0; ch < 4; ch++) {
            /* the band's own power S_b and the noise floor n: rows b and B of U . SS */
            double net = 0.0, noise = 0.0;
            for (unsigned j = 0; j < nu; j++) {
                if (tu->u[b][j] != 0.0)
                    net = net + tu->u[b][j] * ss[j][ch];
                if (tu->use_noise && tu->u[nb_ref][j] != 0.0)
                    noise = noise + tu->u[nb_ref][j] * ss[j][ch];
            }
            double fl = tu->use_noise ? r->noise_k[b] * noise : 0.0;
            v[ch] = net > 0.0 ? sqrt(net) : 0.0;
            sig += net;
            floor_p += fl;
        }
        /* the Gold codes' leakage into the band: the detected slots' magnitudes of the last
         * two periods through run.gold_leak */
        double leak = 0.0;
        if (b < r->n_gold_leak_bands)
            for (unsigned s = 0; s < r->n_gold_leak_slots; s++)
                if (rs->gold_have[s] && t_end - rs->gold_t[s] <= 2.0 * gold_p)
                    leak += r->gold_leak[b][s] * rs->gold_m2[s];
        /* no_signal: the floor-removed band power below min_snr_db over the noise floor the
         * noise-reference band measured in this band (without a noise band: no power), or
         * within what the Gold codes leak into it */
        const char *status = NULL;
        if (!(sig > 0.0) || sig < thr * floor_p || sig <= leak) {
            status = "no_signal";
            st->no_signal++;
        }
        emit_agent(cfg, a, status, v, sat, a == last_a, &ln, emit, ctx, st, stop_req, NULL, 0.0);
    }
    return PSDRX_DEV_OK;
}

/* The grid tracking loop on the agent of Gold slot 0 (psdrx/motion.h): its period's PEAK_LAG,
 * TRACK words and detect flag in, the next GOLD_GRID target out (run.gold_track, default on). */
static int track_grid(psdrx_dev *d, const psdrx_run_config *r, const psdrx_pl_caps *caps,
                      run_state *rs, uint32_t seq, char *err, size_t errlen)
{
    if (!r->gold_track || !caps->gold_grid || caps->gold_sph == 0)
        return PSDRX_DEV_OK;
    int tracked = 0;
    for (unsigned a = 0; a < r->n_agents; a++)
        if (r->agent[a].kind == 1 && r->agent[a].slot == 0)
            tracked = 1;
    if (!tracked)
        return PSDRX_DEV_OK;
    if (rs->grid.sph != caps->gold_sph)
        psdrx_grid_init(&rs->grid, caps->gold_sph);
    uint32_t det, lag, even, odd;
    RD(PSDRX_GOLD_RES_SLOT_DET_OFFSET(0), det);
    RD(PSDRX_GOLD_RES_SLOT_PEAK_LAG_OFFSET(0), lag);
    RD(PSDRX_GOLD_RES_TRACK_EVEN_OFFSET, even);
    RD(PSDRX_GOLD_RES_TRACK_ODD_OFFSET, odd);
    int target = psdrx_grid_update(&rs->grid, seq, rs->slipped, lag, (1u << r->gold_n) - 1u,
                                   even, odd, (det & PSDRX_GOLD_RES_SLOT_DET_DETECT_MASK) != 0);
    if (target >= 0)
        WR(PSDRX_GOLD_GRID_OFFSET, (uint32_t)target);
    return PSDRX_DEV_OK;
}

static int do_gold(psdrx_dev *d, const psdrx_config *cfg, const psdrx_pl_caps *caps,
                   psdrx_emit_fn emit, void *ctx, psdrx_run_stats *st, run_state *rs,
                   int *stop_req, char *err, size_t errlen)
{
    const psdrx_run_config *r = &cfg->run;
    uint32_t seq;
    RD(PSDRX_GOLD_RES_SEQ_OFFSET, seq);
    if (!seq_step(seq, &rs->have_g, &rs->last_g, st, rs, "Gold"))
        return PSDRX_DEV_OK;
    st->snapshots++;
    double spc = 2.0 * caps->gold_sph; /* ADC samples per chip */
    double P = psdrx_gold_period_s(r->gold_n, caps->gold_sph);
    /* the samples the grid dropped before this period: INFO.GRID steps by each drop modulo
       SPH, and one target is written per period read, so one drop at most lies between two
       periods read */
    uint32_t info = 0;
    if (caps->gold_grid)
        RD(PSDRX_GOLD_RES_INFO_OFFSET, info);
    unsigned grid = (info & PSDRX_GOLD_RES_INFO_GRID_MASK) >> PSDRX_GOLD_RES_INFO_GRID_SHIFT;
    if (rs->grid_have && caps->gold_sph)
        rs->slipped += (grid + caps->gold_sph - rs->grid_last % caps->gold_sph) % caps->gold_sph;
    rs->grid_have = 1;
    rs->grid_last = grid;
    double t = ((double)seq * (double)((1u << r->gold_n) - 1u) * spc + (double)rs->slipped) /
               PSDRX_FS_HZ;
    sat_close(rs, t, P);
    if (t > rs->t_seen)
        rs->t_seen = t;
    int sat = sat_hit(rs, t - P, t);
    unsigned last_a = 0;
    for (unsigned a = 0; a < r->n_agents; a++)
        if (r->agent[a].kind == 1)
            last_a = a;
    psdrx_emit_line ln = {.set = st->snapshots + st->restarts, .t = rs->epoch + t,
                          .wall = wall_now()};
    for (unsigned a = 0; a < r->n_agents && !*stop_req; a++) {
        if (r->agent[a].kind != 1)
            continue;
        unsigned s = r->agent[a].slot;
        uint32_t det;
        RD(PSDRX_GOLD_RES_SLOT_DET_OFFSET(s), det);
        double v[4];
        ln.has_dt = 0;
        if (!(det & PSDRX_GOLD_RES_SLOT_DET_DETECT_MASK)) {
            st->not_detected++;
            emit_agent(cfg, a, "not_detected", NULL, sat, a == last_a, &ln, emit, ctx, st,
                       stop_req, &rs->motion, P);
            continue;
        }
        for (unsigned ch = 0; ch < 4; ch++) {
            int rc = read64(d, PSDRX_GOLD_RES_SLOT_MAG_LO_OFFSET(s, ch),
                            PSDRX_GOLD_RES_SLOT_MAG_HI_OFFSET(s, ch), &v[ch], err, errlen);
            if (rc)
                return rc;
        }
        if (s < PSDRX_MAX_GOLD_SLOTS) { /* for the tone bands' leakage floor (run.gold_leak) */
            rs->gold_m2[s] = v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3];
            rs->gold_t[s] = t;
            rs->gold_have[s] = 1;
        }
        /* the centroid of the period's chip weights (psdrx/motion.h) */
        uint32_t lag, mw[4];
        RD(PSDRX_GOLD_RES_SLOT_PEAK_LAG_OFFSET(s), lag);
        RD(PSDRX_GOLD_RES_SLOT_SUM_I_OFFSET(s), mw[0]);
        RD(PSDRX_GOLD_RES_SLOT_SUM_Q_OFFSET(s), mw[1]);
        RD(PSDRX_GOLD_RES_SLOT_HALF_I_OFFSET(s), mw[2]);
        RD(PSDRX_GOLD_RES_SLOT_HALF_Q_OFFSET(s), mw[3]);
        ln.dt = psdrx_gold_dt((int32_t)mw[0], (int32_t)mw[1], (int32_t)mw[2], (int32_t)mw[3], lag,
                              (1u << r->gold_n) - 1u, (double)caps->gold_sph / PSDRX_FS_HZ);
        ln.has_dt = 1;
        emit_agent(cfg, a, NULL, v, sat, a == last_a, &ln, emit, ctx, st, stop_req, &rs->motion,
                   P);
    }
    return track_grid(d, r, caps, rs, seq, err, errlen);
}

/* FLAGS at every interrupt, before the sets are read (the saturation rule, docs/faults.md):
 * read, clear what was seen (W1C), note the read for the ADC_SAT intervals. */
static int read_flags(psdrx_dev *d, run_state *rs, psdrx_run_stats *st, char *err,
                      size_t errlen)
{
    uint32_t fl;
    RD(PSDRX_FLAGS_OFFSET, fl);
    if (fl) {
        st->flags_seen |= fl;
        if (fl & ~rs->last_fl)
            fprintf(stderr, "psdrx run: PL FLAGS 0x%08x (docs/regmap.md)\n", fl);
        WR(PSDRX_FLAGS_OFFSET, fl);
    }
    rs->last_fl = fl;
    sat_note_read(rs, fl);
    return PSDRX_DEV_OK;
}

/* Is the PL still configured by us? Sets rs->restart when the SCRATCH signature is gone. */
static int check_signature(psdrx_dev *d, run_state *rs, char *err, size_t errlen)
{
    uint32_t sig;
    RD(PSDRX_SCRATCH_OFFSET, sig);
    if (sig != PSDRX_RUN_SIGNATURE) {
        fprintf(stderr, "psdrx run: SCRATCH 0x%08x, not the signature 0x%08x: PL restarted\n",
                sig, PSDRX_RUN_SIGNATURE);
        rs->restart = 1;
    }
    return PSDRX_DEV_OK;
}

/* After a PL reset or reload: one pl_restart line, the same capabilities, the configuration
 * again, and a new epoch (the PL time restarts at 0 with the paths). */
static int handle_restart(psdrx_dev *d, const psdrx_config *cfg, const psdrx_pl_caps *caps,
                          psdrx_emit_fn emit, void *ctx, psdrx_run_stats *st, run_state *rs,
                          int *stop_req, char *err, size_t errlen)
{
    double t = rs->epoch + rs->t_seen;
    st->restarts++;
    psdrx_emit_line ln = {.set = st->snapshots + st->restarts, .t = t, .wall = wall_now(),
                          .agent = PSDRX_RUN_NO_AGENT, .status = "pl_restart", .last = 1};
    if (emit(ctx, &ln))
        *stop_req = 1;
    psdrx_pl_caps now;
    int rc = psdrx_pl_read_caps(d, &now, err, errlen);
    if (rc)
        return rc;
    if (memcmp(&now, caps, sizeof now) != 0) {
        snprintf(err, errlen, "the PL restarted with other capabilities (%u bands, %u slots, "
                              "DECIM %u; was %u, %u, %u): restart psdrx run",
                 now.nbands, now.nslots, now.decim, caps->nbands, caps->nslots, caps->decim);
        return PSDRX_DEV_E_ID;
    }
    rc = psdrx_pl_configure(d, cfg, caps, err, errlen);
    if (rc)
        return rc;
    fprintf(stderr, "psdrx run: PL reprogrammed after restart %llu (t = %.6f s)\n",
            st->restarts, t);
    rs->epoch = t;
    state_enable(rs);
    return PSDRX_DEV_OK;
}

/* Wait up to o->timeout_ms for the interrupt in slices of slice_ms; between slices (when the
 * run configured the PL) check the signature: returns PSDRX_DEV_E_TIMEOUT with rs->restart set
 * for a reset PL, PSDRX_DEV_E_TIMEOUT (error text in err) after the whole timeout, or the
 * wait's result. */
static int wait_watching(psdrx_dev *d, const psdrx_run_opts *o, int slice_ms, uint32_t *cnt,
                         uint32_t *missed, run_state *rs, char *err, size_t errlen)
{
    int waited = 0;
    for (;;) {
        int left = o->timeout_ms - waited;
        int w = (o->configure && slice_ms < left) ? slice_ms : left;
        int rc = psdrx_dev_wait_irq(d, w, cnt, missed);
        if (rc != PSDRX_DEV_E_TIMEOUT) {
            if (rc != PSDRX_DEV_OK && rc != PSDRX_DEV_E_UNSUPPORTED && rc != PSDRX_DEV_E_EOF)
                snprintf(err, errlen, "%s", psdrx_dev_error(d));
            return rc;
        }
        waited += w;
        if (o->stop && *o->stop)
            return rc;
        if (!o->configure) {
            snprintf(err, errlen, "%s (PL clocked and enabled? source active?)",
                     psdrx_dev_error(d));
            return rc;
        }
        /* a reset PL has its interrupts disabled: was it reset? */
        int rc2 = check_signature(d, rs, err, errlen);
        if (rc2)
            return rc2;
        if (rs->restart)
            return PSDRX_DEV_E_TIMEOUT;
        if (waited >= o->timeout_ms) {
            snprintf(err, errlen, "no interrupt within %d ms (PL clocked and enabled? source "
                     "active?)",
                     o->timeout_ms);
            return rc;
        }
    }
}

static int run_loop(psdrx_dev *d, const psdrx_config *cfg, const psdrx_pl_caps *caps,
                    const psdrx_run_opts *o, psdrx_emit_fn emit, void *ctx, psdrx_run_stats *st,
                    char *err, size_t errlen)
{
    /* livelock bounds: interrupts without a new set, restarts without a set between them */
    unsigned long long empty_run = 0, restart_run = 0, sets_at_restart = 0;
    int stop_req = 0, polling = 0;
    run_state rs = {0};
    state_enable(&rs);
    int tone = 0, gold = 0;
    for (unsigned i = 0; i < cfg->run.n_agents; i++)
        cfg->run.agent[i].kind ? (gold = 1) : (tone = 1);
    tone_unmix_t tu = {.use_noise = cfg->run.noise_band && caps->noise_band};
    if (tone) {
        int rc = psdrx_tone_unmix(&cfg->run, caps->nbands, tu.use_noise, tu.u, &tu.n, err,
                                  errlen);
        if (rc)
            return rc;
    }
    /* the interrupt wait is cut into slices of four result periods of the fastest path in
     * use (at least 5 ms): a reset PL has its interrupts off, and the signature is checked
     * after every slice, so a restart is noticed within a few periods, not after timeout_ms */
    double period_ms = gold ? psdrx_gold_period_s(cfg->run.gold_n, caps->gold_sph) * 1e3 : 1e9;
    if (tone && cfg->run.hop_ms < period_ms)
        period_ms = cfg->run.hop_ms;
    int slice_ms = (int)ceil(4.0 * period_ms);
    if (slice_ms < 5)
        slice_ms = 5;
    while (!stop_req && !(o->stop && *o->stop)) {
        if (rs.restart) {
            restart_run = st->snapshots == sets_at_restart && st->restarts ? restart_run + 1 : 1;
            sets_at_restart = st->snapshots;
            empty_run = 0;
            if (restart_run > PSDRX_RUN_MAX_RESTARTS) {
                snprintf(err, errlen,
                         "%s: the PL lost its configuration %d times in a row without one "
                         "result set between (SCRATCH does not keep the signature 0x%08x): "
                         "giving up (PL held in reset? wrong bitstream?)",
                         psdrx_dev_kind(d), PSDRX_RUN_MAX_RESTARTS + 1, PSDRX_RUN_SIGNATURE);
                return PSDRX_DEV_E_STUCK;
            }
            int rc = handle_restart(d, cfg, caps, emit, ctx, st, &rs, &stop_req, err, errlen);
            if (rc == PSDRX_DEV_E_EOF)
                return PSDRX_DEV_OK;
            if (rc)
                return rc;
            continue;
        }
        if (o->max_snapshots && st->snapshots >= o->max_snapshots)
            break;
        uint32_t cnt = 0, missed = 0, irq = 0;
        if (!polling) {
            int rc = wait_watching(d, o, slice_ms, &cnt, &missed, &rs, err, errlen);
            if (rc == PSDRX_DEV_E_UNSUPPORTED) {
                polling = 1; /* devmem: poll the sequence counters */
                fprintf(stderr, "psdrx run: no interrupt on this backend, polling SEQ\n");
                continue;
            }
            if (rc == PSDRX_DEV_E_EOF)
                return PSDRX_DEV_OK;
            if (rc == PSDRX_DEV_E_TIMEOUT && rs.restart)
                continue;
            if (rc == PSDRX_DEV_E_TIMEOUT && o->stop && *o->stop)
                break;
            if (rc)
                return rc; /* err says what */
            if (missed) {
                st->missed_irqs += missed;
                fprintf(stderr, "psdrx run: %u interrupt(s) missed (count %u)\n", missed, cnt);
            }
            int rc2 = psdrx_dev_read32(d, PSDRX_IRQ_STATUS_OFFSET, &irq);
            if (rc2 == PSDRX_DEV_OK)
                rc2 = psdrx_dev_write32(d, PSDRX_IRQ_STATUS_OFFSET, irq); /* W1C */
            if (rc2 == PSDRX_DEV_E_EOF)
                return PSDRX_DEV_OK;
            if (rc2) {
                snprintf(err, errlen, "%s", psdrx_dev_error(d));
                return rc2;
            }
        } else {
            struct timespec ts = {0, 1000000L};
            nanosleep(&ts, NULL);
            irq = PSDRX_IRQ_STATUS_TONE_MASK | PSDRX_IRQ_STATUS_GOLD_MASK;
        }
        int rc = o->configure ? check_signature(d, &rs, err, errlen) : PSDRX_DEV_OK;
        if (rc == PSDRX_DEV_OK && !rs.restart)
            rc = read_flags(d, &rs, st, err, errlen);
        unsigned long long before = st->snapshots;
        if (rc == PSDRX_DEV_OK && !rs.restart && tone && (irq & PSDRX_IRQ_STATUS_TONE_MASK))
            rc = do_tone(d, cfg, caps, &tu, emit, ctx, st, &rs, &stop_req, err, errlen);
        if (rc == PSDRX_DEV_OK && !rs.restart && gold && (irq & PSDRX_IRQ_STATUS_GOLD_MASK))
            rc = do_gold(d, cfg, caps, emit, ctx, st, &rs, &stop_req, err, errlen);
        if (rc == PSDRX_DEV_E_EOF)
            return PSDRX_DEV_OK;
        if (rc)
            return rc;
        if (!polling && !rs.restart && st->snapshots == before) {
            st->spurious++;
            if (++empty_run >= PSDRX_RUN_MAX_EMPTY_IRQS) {
                snprintf(err, errlen,
                         "%s: %d interrupts in a row without a new result set (IRQ_STATUS "
                         "0x%08x, tone SEQ %u, Gold SEQ %u unchanged): interrupt stuck, giving "
                         "up",
                         psdrx_dev_kind(d), PSDRX_RUN_MAX_EMPTY_IRQS, irq, rs.last_t, rs.last_g);
                return PSDRX_DEV_E_STUCK;
            }
        } else if (st->snapshots != before) {
            empty_run = 0;
        }
    }
    return PSDRX_DEV_OK;
}

int psdrx_run_loop(psdrx_dev *d, const psdrx_config *cfg, const psdrx_pl_caps *caps,
                   const psdrx_run_opts *o, psdrx_emit_fn emit, void *ctx, psdrx_run_stats *st,
                   char *err, size_t errlen)
{
    memset(st, 0, sizeof *st);
    int rc = run_loop(d, cfg, caps, o, emit, ctx, st, err, errlen);
    /* a signal that ended a device wait or transfer: the stop the caller asked for */
    if (rc == PSDRX_DEV_E_INTR && o->stop && *o->stop)
        rc = PSDRX_DEV_OK;
    return rc;
}
