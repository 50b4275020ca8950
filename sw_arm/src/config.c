/* psdrx configuration loader (yyjson through psdrx/json.h: strict, duplicate keys rejected). */
#include "psdrx/config.h"

#include <math.h>
#include <stdint.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "psdrx/json.h"
#include "psdrx_regs.h"

/* agent bands and Gold slots the register map has room for (psdrx_regs.h) */
#define PSDRX_CFG_MAX_BAND (PSDRX_TONE_RES_SUMSQ_LO_COUNT / 4 - 1)
#define PSDRX_CFG_MAX_SLOT (PSDRX_GOLD_CODE_COUNT - 1)
/* window_ms / hop_ms */
#define PSDRX_MAX_WINDOW_HOPS 1000000

typedef struct {
    const char *file;
    char *err;
    size_t errlen;
} ctx_t;

static int fail(ctx_t *c, const char *fmt, ...)
{
    va_list ap;
    int k = snprintf(c->err, c->errlen, "%s: ", c->file);
    if (k < 0 || (size_t)k >= c->errlen)
        return -1;
    va_start(ap, fmt);
    vsnprintf(c->err + k, c->errlen - (size_t)k, fmt, ap);
    va_end(ap);
    return -1;
}

/* The documented range of every numeric key (docs/app.md, "range" column), checked at load
 * by get_num / get_vec with the key's name in the message. Integer keys carry theirs in the
 * get_uint calls. */
static const struct {
    const char *key, *unit;
    double lo, hi;
} k_ranges[] = {
    {"psd.lx_mm", "mm", 0.01, 1000.0},
    {"psd.ly_mm", "mm", 0.01, 1000.0},
    {"lens.f_mm", "mm", 0.1, 10000.0},
    {"lens.cx_mm", "mm", -1000.0, 1000.0},
    {"lens.cy_mm", "mm", -1000.0, 1000.0},
    {"lens.k1", "", -1000.0, 1000.0},
    {"lens.k2", "", -1000.0, 1000.0},
    {"lens.fy_mm", "mm", 0.1, 10000.0},
    {"lens.p1", "", -1000.0, 1000.0},
    {"lens.p2", "", -1000.0, 1000.0},
    {"psd.nonlin", "mm", -1000.0, 1000.0},
    /* homogeneous: any scale whose squares stay finite; the distance is checked after
       normalisation (PLANE_MAX_DIST_MM) */
    {"plane", "", -1e100, 1e100},
    {"electrical.gain", "", 1e-12, 1e12},
    {"electrical.offset", "", -1e20, 1e20},
    {"electrical.noise_floor", "", 0.0, 1e20},
    {"run.window_ms", "ms", 1e-4, 60000.0},
    {"run.hop_ms", "ms", 1e-4, 60000.0},
    {"run.min_snr_db", "dB", -30.0, 60.0},
    {"run.noise_k", "", 0.0, 1e6},
};

/* distance of the plane from the lens centre: (0, 10 km] */
#define PLANE_MAX_DIST_MM 1e7

/* check v against the range of sect.key (a key without an entry has none) */
static int check_range(ctx_t *c, const char *sect, const char *key, long idx, double v)
{
    char name[96];
    snprintf(name, sizeof name, "%s%s%s", sect, *sect ? "." : "", key);
    for (size_t i = 0; i < sizeof k_ranges / sizeof k_ranges[0]; i++) {
        if (strcmp(k_ranges[i].key, name) != 0)
            continue;
        if (v >= k_ranges[i].lo && v <= k_ranges[i].hi)
            return 0;
        char at[24] = "";
        if (idx >= 0)
            snprintf(at, sizeof at, "[%ld]", idx);
        return fail(c, "key \"%s\"%s must be in %g .. %g%s%s (got %g)", name, at,
                    k_ranges[i].lo, k_ranges[i].hi, *k_ranges[i].unit ? " " : "",
                    k_ranges[i].unit, v);
    }
    return 0;
}

static int get_num(ctx_t *c, yyjson_val *obj, const char *sect, const char *key, double *out,
                   int required, double dflt)
{
    yyjson_val *v = yyjson_obj_get(obj, key);
    if (!v) {
        if (!required) {
            *out = dflt;
            return 0;
        }
        return fail(c, "missing key \"%s.%s\"", sect, key);
    }
    if (!yyjson_is_num(v))
        return fail(c, "key \"%s.%s\" must be a number", sect, key);
    double d = yyjson_get_num(v);
    if (!isfinite(d))
        return fail(c, "key \"%s.%s\" is not finite", sect, key);
    if (check_range(c, sect, key, -1, d))
        return -1;
    *out = d;
    return 0;
}

static int get_vec(ctx_t *c, yyjson_val *obj, const char *sect, const char *key, double *out,
                   size_t n, int required, double dflt)
{
    yyjson_val *a = obj ? yyjson_obj_get(obj, key) : NULL;
    if (!a) {
        if (!required) {
            for (size_t i = 0; i < n; i++)
                out[i] = dflt;
            return 0;
        }
        return fail(c, "missing key \"%s%s%s\"", sect, *sect ? "." : "", key);
    }
    if (!yyjson_is_arr(a) || yyjson_arr_size(a) != n)
        return fail(c, "key \"%s%s%s\" must be an array of %zu numbers", sect, *sect ? "." : "",
                    key, n);
    for (size_t i = 0; i < n; i++) {
        yyjson_val *v = yyjson_arr_get(a, i);
        if (!yyjson_is_num(v) || !isfinite(yyjson_get_num(v)))
            return fail(c, "key \"%s%s%s\"[%zu] must be a finite number", sect, *sect ? "." : "",
                        key, i);
        if (check_range(c, sect, key, (long)i, yyjson_get_num(v)))
            return -1;
        out[i] = yyjson_get_num(v);
    }
    return 0;
}

static int check_keys(ctx_t *c, yyjson_val *obj, const char *sect, const char *const *allowed)
{
    size_t idx, max;
    yyjson_val *k, *val;
    yyjson_obj_foreach(obj, idx, max, k, val) {
        const char *key = yyjson_get_str(k);
        int ok = 0;
        for (const char *const *a = allowed; *a; a++)
            if (strcmp(*a, key) == 0)
                ok = 1;
        if (!ok)
            return fail(c, "unknown key \"%s.%s\"", sect, key);
    }
    return 0;
}

static yyjson_val *get_section(ctx_t *c, yyjson_val *root, const char *sect, int required, int *rc)
{
    yyjson_val *s = yyjson_obj_get(root, sect);
    *rc = 0;
    if (!s) {
        if (required)
            *rc = fail(c, "missing section \"%s\"", sect);
        return NULL;
    }
    if (!yyjson_is_obj(s)) {
        *rc = fail(c, "section \"%s\" must be an object", sect);
        return NULL;
    }
    return s;
}

static int get_uint(ctx_t *c, yyjson_val *obj, const char *sect, const char *key, unsigned *out,
                    int required, unsigned dflt, unsigned max)
{
    yyjson_val *v = yyjson_obj_get(obj, key);
    if (!v) {
        if (required)
            return fail(c, "missing key \"%s.%s\"", sect, key);
        *out = dflt;
        return 0;
    }
    long long iv;
    if (!psdrx_json_get_int(v, &iv) || iv < 0 || iv > (long long)max)
        return fail(c, "key \"%s.%s\" must be an integer in 0 .. %u", sect, key, max);
    *out = (unsigned)iv;
    return 0;
}

/* Optional per-band array run.KEY: absent (n = 0) or an array of 1 .. PSDRX_MAX_BANDS. */
static int get_band_array(ctx_t *c, yyjson_val *run, const char *key, const char *what,
                          yyjson_val **arr, size_t *n)
{
    *arr = yyjson_obj_get(run, key);
    *n = 0;
    if (!*arr)
        return 0;
    if (!yyjson_is_arr(*arr) || yyjson_arr_size(*arr) < 1 ||
        yyjson_arr_size(*arr) > PSDRX_MAX_BANDS)
        return fail(c, "key \"run.%s\" must be an array of 1 .. %d %s (one per band)", key,
                    PSDRX_MAX_BANDS, what);
    *n = yyjson_arr_size(*arr);
    return 0;
}

/* A matrix key (an array of rows of numbers): its rows and the first row's length (0 when
 * not arrays) */
static void matrix_dims(yyjson_val *m, size_t *rows, size_t *cols)
{
    *rows = yyjson_is_arr(m) ? yyjson_arr_size(m) : 0;
    yyjson_val *r0 = *rows ? yyjson_arr_get(m, 0) : NULL;
    *cols = yyjson_is_arr(r0) ? yyjson_arr_size(r0) : 0;
}

/* Row b of matrix key run.KEY into out[n]: -1 (failed) unless an array of n entries; an entry
 * that is not a number reads as NaN, for the caller's range check to name */
static int matrix_row(ctx_t *c, const char *key, yyjson_val *m, size_t b, size_t n,
                      double *out)
{
    yyjson_val *row = yyjson_arr_get(m, b);
    if (!yyjson_is_arr(row) || yyjson_arr_size(row) != n)
        return fail(c, "\"run.%s\"[%zu] must be an array of %zu numbers", key, b, n);
    for (size_t j = 0; j < n; j++) {
        yyjson_val *v = yyjson_arr_get(row, j);
        out[j] = yyjson_is_num(v) ? yyjson_get_num(v) : NAN;
    }
    return 0;
}

static int parse_run(ctx_t *c, yyjson_val *run, psdrx_run_config *r)
{
    static const char *const keys[] = {"agents", "window_ms", "hop_ms", "noise_band", "noise_k",
                                       "tone_delay", "tone_leak", "gold_n", "gold_thresh",
                                       "gold_acq_shift", "tone_coefs", "min_snr_db",
                                       "gold_leak", "gold_track", NULL};
    if (check_keys(c, run, "run", keys))
        return -1;
    r->present = 1;
    if (get_num(c, run, "run", "window_ms", &r->window_ms, 0, 10.0) ||
        get_num(c, run, "run", "hop_ms", &r->hop_ms, 0, 1.0))
        return -1;
    if (!(r->window_ms > 0.0) || !(r->hop_ms > 0.0) || r->window_ms > 60000.0)
        return fail(c, "keys \"run.window_ms\" and \"run.hop_ms\" must be in (0, 60000]");
    double k = r->window_ms / r->hop_ms;
    if (!(fabs(k - floor(k + 0.5)) <= 1e-9) || k < 1.0 || k > PSDRX_MAX_WINDOW_HOPS)
        return fail(c, "\"run.window_ms\" must be a whole multiple of \"run.hop_ms\" (1 .. %d "
                       "hops)",
                    PSDRX_MAX_WINDOW_HOPS);
    /* run.min_snr_db: tone no_signal threshold (added for the fault cases, sw_arm/src/run.c) */
    if (get_num(c, run, "run", "min_snr_db", &r->min_snr_db, 0, 10.0))
        return -1;
    if (!isfinite(r->min_snr_db) || r->min_snr_db < -30.0 || r->min_snr_db > 60.0)
        return fail(c, "key \"run.min_snr_db\" must be in -30 .. 60 dB");
    yyjson_val *nb = yyjson_obj_get(run, "noise_band");
    if (nb && !yyjson_is_bool(nb))
        return fail(c, "key \"run.noise_band\" must be true or false");
    r->noise_band = nb ? yyjson_is_true(nb) : 1;
    yyjson_val *gt = yyjson_obj_get(run, "gold_track");
    if (gt && !yyjson_is_bool(gt))
        return fail(c, "key \"run.gold_track\" must be true or false");
    r->gold_track = gt ? yyjson_is_true(gt) : 1;
    yyjson_val *nk, *td;
    size_t n;
    for (int b = 0; b < PSDRX_MAX_BANDS; b++)
        r->noise_k[b] = 1.0;
    if (get_band_array(c, run, "noise_k", "numbers", &nk, &n))
        return -1;
    for (size_t b = 0; b < n; b++) {
        yyjson_val *v = yyjson_arr_get(nk, b);
        if (!yyjson_is_num(v) || !(yyjson_get_num(v) >= 0.0) || !isfinite(yyjson_get_num(v)))
            return fail(c, "key \"run.noise_k\"[%zu] must be a finite number >= 0", b);
        if (check_range(c, "run", "noise_k", (long)b, yyjson_get_num(v)))
            return -1;
        r->noise_k[b] = yyjson_get_num(v);
    }
    /* run.tone_leak: B + 1 rows (the tone bands, then the noise-reference band) of B numbers,
     * band b's power gain at band j's tone relative to band j's own (python -m psdrx.design) */
    r->n_leak_bands = 0;
    yyjson_val *tl = yyjson_obj_get(run, "tone_leak");
    if (tl) {
        size_t rows, nl;
        matrix_dims(tl, &rows, &nl);
        if (nl < 1 || nl > PSDRX_MAX_BANDS || rows != nl + 1)
            return fail(c, "key \"run.tone_leak\" must be an array of B + 1 rows (the tone "
                           "bands, then the noise-reference band) of B numbers, 1 <= B <= %d",
                        PSDRX_MAX_BANDS);
        for (size_t b = 0; b < rows; b++) {
            if (matrix_row(c, "tone_leak", tl, b, nl, r->tone_leak[b]))
                return -1;
            for (size_t j = 0; j < nl; j++) {
                double x = r->tone_leak[b][j];
                if (b == j && x != 1.0)
                    return fail(c, "\"run.tone_leak\"[%zu][%zu] must be 1 (a band's gain at its "
                                   "own tone)",
                                b, j);
                if (b != j && !(x >= 0.0 && x <= PSDRX_MAX_TONE_LEAK))
                    return fail(c, "\"run.tone_leak\"[%zu][%zu] must be a number in 0 .. %g "
                                   "(a band's gain at another band's tone)",
                                b, j, PSDRX_MAX_TONE_LEAK);
            }
        }
        r->n_leak_bands = (unsigned)nl;
    }
    /* run.gold_leak: B rows (the tone bands) of S numbers (Gold slots 0 .. S - 1), the
     * leakage of each slot's code into each band (python -m psdrx.design) */
    r->n_gold_leak_bands = r->n_gold_leak_slots = 0;
    yyjson_val *gl = yyjson_obj_get(run, "gold_leak");
    if (gl) {
        size_t rows, ns;
        matrix_dims(gl, &rows, &ns);
        if (rows < 1 || rows > PSDRX_MAX_BANDS || ns < 1 || ns > PSDRX_MAX_GOLD_SLOTS)
            return fail(c, "key \"run.gold_leak\" must be an array of B rows (the tone bands, "
                           "1 <= B <= %d) of S numbers (Gold slots, 1 <= S <= %d)",
                        PSDRX_MAX_BANDS, PSDRX_MAX_GOLD_SLOTS);
        for (size_t b = 0; b < rows; b++) {
            if (matrix_row(c, "gold_leak", gl, b, ns, r->gold_leak[b]))
                return -1;
            for (size_t j = 0; j < ns; j++)
                if (!(r->gold_leak[b][j] >= 0.0 && r->gold_leak[b][j] <= PSDRX_MAX_GOLD_LEAK))
                    return fail(c, "\"run.gold_leak\"[%zu][%zu] must be a number in 0 .. %g", b,
                                j, PSDRX_MAX_GOLD_LEAK);
        }
        r->n_gold_leak_bands = (unsigned)rows;
        r->n_gold_leak_slots = (unsigned)ns;
    }
    /* run.tone_delay: ADC samples from the pins to each band's sum of squares (CIC + band-pass
     * group delay, python -m psdrx.design); a tone set is dated at its window end minus it */
    for (int b = 0; b < PSDRX_MAX_BANDS; b++)
        r->tone_delay[b] = 0;
    if (get_band_array(c, run, "tone_delay", "integers", &td, &n))
        return -1;
    for (size_t b = 0; b < n; b++) {
        yyjson_val *v = yyjson_arr_get(td, b);
        if (!yyjson_is_uint(v) || yyjson_get_uint(v) > PSDRX_MAX_TONE_DELAY)
            return fail(c, "key \"run.tone_delay\"[%zu] must be an integer in 0 .. %d (ADC "
                           "samples)",
                        b, PSDRX_MAX_TONE_DELAY);
        r->tone_delay[b] = (unsigned)yyjson_get_uint(v);
    }
    unsigned gn = 0;
    if (get_uint(c, run, "run", "gold_n", &gn, 0, 10, 10))
        return -1;
    if (gn != 9 && gn != 10)
        return fail(c, "key \"run.gold_n\" must be 9 or 10");
    r->gold_n = (int)gn;
    /* defaults: the Gold path's own (docs/gold_path.md): peak/second >= 2.0 and
     * peak/mean >= 16.0 in u12.4, acquisition shift 8 */
    r->gold_thresh_peak2 = 0x20;
    r->gold_thresh_mean = 0x100;
    if (get_uint(c, run, "run", "gold_acq_shift", &r->gold_acq_shift, 0, 8, 15))
        return -1;
    yyjson_val *th = yyjson_obj_get(run, "gold_thresh");
    if (th) {
        static const char *const tk[] = {"peak2", "mean", NULL};
        if (!yyjson_is_obj(th) || check_keys(c, th, "run.gold_thresh", tk) ||
            get_uint(c, th, "run.gold_thresh", "peak2", &r->gold_thresh_peak2, 1, 0, 0xffff) ||
            get_uint(c, th, "run.gold_thresh", "mean", &r->gold_thresh_mean, 1, 0, 0xffff))
            return th && !yyjson_is_obj(th) ? fail(c, "\"run.gold_thresh\" must be an object")
                                              : -1;
    }
    yyjson_val *tc = yyjson_obj_get(run, "tone_coefs");
    if (tc) {
        if (!yyjson_is_arr(tc) || yyjson_arr_size(tc) == 0 ||
            yyjson_arr_size(tc) > PSDRX_MAX_BANDS)
            return fail(c, "key \"run.tone_coefs\" must be an array of 1 .. %d bands",
                        PSDRX_MAX_BANDS);
        r->n_coef_bands = (unsigned)yyjson_arr_size(tc);
        for (size_t b = 0; b < yyjson_arr_size(tc); b++) {
            yyjson_val *band = yyjson_arr_get(tc, b);
            size_t nw = yyjson_is_arr(band) ? yyjson_arr_size(band) : 0;
            if (nw == 0 || nw > PSDRX_MAX_COEFS || (b > 0 && nw != r->n_coefs))
                return fail(c, "\"run.tone_coefs\"[%zu] must be an array of 1 .. %d words, the "
                               "same count for every band",
                            b, PSDRX_MAX_COEFS);
            r->n_coefs = (unsigned)nw;
            for (size_t i = 0; i < nw; i++) {
                yyjson_val *w = yyjson_arr_get(band, i);
                long long wv;
                if (!psdrx_json_get_int(w, &wv) || wv < -2147483648LL || wv > 4294967295LL)
                    return fail(c, "\"run.tone_coefs\"[%zu][%zu] must be a 32-bit integer", b,
                                i);
                r->coefs[b][i] = (unsigned)(uint32_t)wv;
            }
        }
    }
    yyjson_val *ag = yyjson_obj_get(run, "agents");
    if (!ag || !yyjson_is_arr(ag) || yyjson_arr_size(ag) == 0)
        return fail(c, "key \"run.agents\" must be a non-empty array");
    if (yyjson_arr_size(ag) > PSDRX_MAX_AGENTS)
        return fail(c, "key \"run.agents\": at most %d agents", PSDRX_MAX_AGENTS);
    r->n_agents = (unsigned)yyjson_arr_size(ag);
    for (size_t i = 0; i < yyjson_arr_size(ag); i++) {
        yyjson_val *a = yyjson_arr_get(ag, i);
        static const char *const akeys[] = {"id", "band", "gold_slot", "gold_code", NULL};
        char sect[48];
        snprintf(sect, sizeof sect, "run.agents[%zu]", i);
        if (!yyjson_is_obj(a))
            return fail(c, "\"%s\" must be an object", sect);
        if (check_keys(c, a, sect, akeys))
            return -1;
        long long idv;
        if (!psdrx_json_get_int(yyjson_obj_get(a, "id"), &idv) || idv < INT32_MIN ||
            idv > INT32_MAX)
            return fail(c, "key \"%s.id\" must be an integer", sect);
        r->agent[i].id = (int)idv;
        yyjson_val *band = yyjson_obj_get(a, "band"), *slot = yyjson_obj_get(a, "gold_slot");
        if ((band != NULL) == (slot != NULL))
            return fail(c, "\"%s\" needs exactly one of \"band\" (tone) or \"gold_slot\" "
                           "(Gold code)",
                        sect);
        if (band) {
            r->agent[i].kind = 0;
            if (get_uint(c, a, sect, "band", &r->agent[i].band, 1, 0, PSDRX_CFG_MAX_BAND))
                return -1;
            if (yyjson_obj_get(a, "gold_code"))
                return fail(c, "\"%s\": \"gold_code\" needs \"gold_slot\"", sect);
        } else {
            r->agent[i].kind = 1;
            unsigned ncodes = (1u << r->gold_n) + 1u; /* N + 2 codes: 0 .. 2^n */
            if (get_uint(c, a, sect, "gold_slot", &r->agent[i].slot, 1, 0, PSDRX_CFG_MAX_SLOT) ||
                get_uint(c, a, sect, "gold_code", &r->agent[i].code, 1, 0, ncodes - 1))
                return -1;
        }
        for (size_t j = 0; j < i; j++)
            if (r->agent[j].kind == r->agent[i].kind &&
                (r->agent[i].kind ? r->agent[j].slot == r->agent[i].slot
                                  : r->agent[j].band == r->agent[i].band))
                return fail(c, "\"%s\" uses the same %s as run.agents[%zu]", sect,
                            r->agent[i].kind ? "gold_slot" : "band", j);
    }
    return 0;
}

/* The normalised plane (D <= 0) against the field of view: every ray through the sensor has
 * a direction (tx, ty, 1) with |(tx, ty)| <= R, R the undistorted tangent of the sensor
 * corner farthest from the optical centre (or the distortion model's reach). The ray meets
 * the plane in front (Z > 0) only where A tx + B ty + C > 0; if even the best direction,
 * R |(A, B)| + C, is not positive, every line would be ray_misses_plane or
 * plane_behind_receiver: rejected here. */
static int check_plane(ctx_t *c, const psdrx_model *m)
{
    const double *p = m->plane.abcd;
    double dist = -p[3] + 0.0; /* + 0.0: no "-0" in the message */
    if (!(dist > 0.0) || dist > PLANE_MAX_DIST_MM)
        return fail(c, "\"plane\" %.6g mm from the lens centre (|D| / |(A, B, C)|): must be in "
                       "(0, %g] mm (a plane through the receiver gives no position)",
                    dist, PLANE_MAX_DIST_MM);
    double ex = 0.5 * m->psd.lx_mm + fabs(m->lens.cx_mm), ey = 0.5 * m->psd.ly_mm +
                                                               fabs(m->lens.cy_mm);
    double xu, yu, R;
    if (psdrx_undistort(&m->lens, m->lens.cx_mm + hypot(ex, ey), m->lens.cy_mm, &xu, &yu) ==
        PSDRX_OK)
        R = (xu - m->lens.cx_mm) / m->lens.f_mm;
    else
        R = psdrx_lens_max_radius(&m->lens);
    double best = R * hypot(p[0], p[1]) + p[2];
    if (isfinite(best) && !(best > 0.0))
        return fail(c, "\"plane\" [%.6g, %.6g, %.6g, %.6g] (normalised) lies behind the "
                       "receiver or edge-on for every ray of the field of view (max A tx + B ty "
                       "+ C = %.3g, needs > 0; Z points from the lens towards the scene): check "
                       "the signs",
                    p[0], p[1], p[2], p[3], best);
    return 0;
}

/* section "solve": the impact-point estimator */
static int parse_solve(ctx_t *c, yyjson_val *o, psdrx_model *m)
{
    static const char *const keys[] = {"estimator", NULL};
    if (check_keys(c, o, "solve", keys))
        return -1;
    yyjson_val *e = yyjson_obj_get(o, "estimator");
    if (!e)
        return 0;
    if (yyjson_is_str(e) && strcmp(yyjson_get_str(e), "eq12") == 0)
        m->estimator = PSDRX_EST_EQ12;
    else if (yyjson_is_str(e) && strcmp(yyjson_get_str(e), "ml") == 0)
        m->estimator = PSDRX_EST_ML;
    else
        return fail(c, "key \"solve.estimator\" must be \"eq12\" or \"ml\"");
    return 0;
}

/* section "output" (docs/site.md): strings copied into fixed buffers */
static int get_str(ctx_t *c, yyjson_val *obj, const char *key, char *out, size_t outlen)
{
    yyjson_val *v = yyjson_obj_get(obj, key);
    if (!v)
        return 0;
    if (!yyjson_is_str(v) || yyjson_get_len(v) >= outlen)
        return fail(c, "key \"output.%s\" must be a string of at most %zu bytes", key,
                    outlen - 1);
    memcpy(out, yyjson_get_str(v), yyjson_get_len(v) + 1);
    return 0;
}

static int parse_output(ctx_t *c, yyjson_val *o, psdrx_output_config *out)
{
    static const char *const keys[] = {"mqtt", "receiver_id", "mqtt_cafile", "amp_sigma", NULL};
    if (check_keys(c, o, "output", keys) || get_str(c, o, "mqtt", out->mqtt, sizeof out->mqtt) ||
        get_str(c, o, "receiver_id", out->receiver_id, sizeof out->receiver_id) ||
        get_str(c, o, "mqtt_cafile", out->mqtt_cafile, sizeof out->mqtt_cafile))
        return -1;
    yyjson_val *s = yyjson_obj_get(o, "amp_sigma");
    if (s && yyjson_is_num(s)) {
        for (int i = 0; i < PSDRX_NCH; i++)
            out->amp_sigma[i] = yyjson_get_num(s);
    } else if (get_vec(c, o, "output", "amp_sigma", out->amp_sigma, PSDRX_NCH, 0, 0.0)) {
        return fail(c, "key \"output.amp_sigma\" must be a number or an array of 4 numbers");
    }
    for (int i = 0; i < PSDRX_NCH; i++)
        if (!isfinite(out->amp_sigma[i]) || out->amp_sigma[i] < 0)
            return fail(c, "key \"output.amp_sigma\" must not be negative");
    return 0;
}

static int parse_root(ctx_t *c, yyjson_val *root, psdrx_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    if (!yyjson_is_obj(root))
        return fail(c, "top level must be a JSON object");
    int rc;
    yyjson_val *psd = get_section(c, root, "psd", 1, &rc);
    if (rc)
        return -1;
    yyjson_val *lens = get_section(c, root, "lens", 1, &rc);
    if (rc)
        return -1;
    yyjson_val *el = get_section(c, root, "electrical", 1, &rc);
    if (rc)
        return -1;
    yyjson_val *run = get_section(c, root, "run", 0, &rc);
    if (rc)
        return -1;
    static const char *const kpsd[] = {"lx_mm", "ly_mm", "nonlin", NULL};
    static const char *const klens[] = {"f_mm", "cx_mm", "cy_mm", "k1", "k2", "p1", "p2",
                                        "fy_mm", NULL};
    static const char *const kel[] = {"gain", "offset", "noise_floor", NULL};
    if (check_keys(c, psd, "psd", kpsd) || check_keys(c, lens, "lens", klens) ||
        check_keys(c, el, "electrical", kel))
        return -1;
    psdrx_model *m = &cfg->model;
    if (get_num(c, psd, "psd", "lx_mm", &m->psd.lx_mm, 1, 0) ||
        get_num(c, psd, "psd", "ly_mm", &m->psd.ly_mm, 1, 0) ||
        get_num(c, lens, "lens", "f_mm", &m->lens.f_mm, 1, 0) ||
        get_num(c, lens, "lens", "cx_mm", &m->lens.cx_mm, 1, 0) ||
        get_num(c, lens, "lens", "cy_mm", &m->lens.cy_mm, 1, 0) ||
        get_num(c, lens, "lens", "k1", &m->lens.k1, 1, 0) ||
        get_num(c, lens, "lens", "k2", &m->lens.k2, 1, 0) ||
        /* intrinsics calibration (psdrx calibrate-intrinsics): optional, radial model and
         * fy = f_mm and no PSD nonlinearity correction when absent */
        get_num(c, lens, "lens", "p1", &m->lens.p1, 0, 0.0) ||
        get_num(c, lens, "lens", "p2", &m->lens.p2, 0, 0.0) ||
        get_num(c, lens, "lens", "fy_mm", &m->lens.fy_mm, 0, 0.0) ||
        get_vec(c, psd, "psd", "nonlin", m->psd.nonlin, PSDRX_N_NONLIN, 0, 0.0) ||
        get_vec(c, root, "", "plane", m->plane.abcd, 4, 1, 0) ||
        get_vec(c, el, "electrical", "gain", m->elec.gain, 4, 1, 0) ||
        get_vec(c, el, "electrical", "offset", m->elec.offset, 4, 1, 0) ||
        get_vec(c, el, "electrical", "noise_floor", m->elec.noise_floor, 4, 0, 0.0))
        return -1;
    if (!(m->psd.lx_mm > 0.0) || !(m->psd.ly_mm > 0.0))
        return fail(c, "\"psd.lx_mm\" and \"psd.ly_mm\" must be positive");
    if (!(m->lens.f_mm > 0.0))
        return fail(c, "\"lens.f_mm\" must be positive");
    if (yyjson_obj_get(lens, "fy_mm") && !(m->lens.fy_mm > 0.0))
        return fail(c, "\"lens.fy_mm\" must be positive");
    m->psd.has_nonlin = yyjson_obj_get(psd, "nonlin") != NULL;
    for (int i = 0; i < 4; i++)
        if (m->elec.noise_floor[i] < 0.0)
            return fail(c, "\"electrical.noise_floor\"[%d] must not be negative", i);
    if (psdrx_model_check(m) != PSDRX_OK)
        return fail(c, "\"plane\" must have a non-zero normal (A, B, C)");
    if (check_plane(c, m))
        return -1;
    if (run && parse_run(c, run, &cfg->run))
        return -1;
    yyjson_val *output = get_section(c, root, "output", 0, &rc);
    if (rc || (output && parse_output(c, output, &cfg->output)))
        return -1;
    yyjson_val *solve = get_section(c, root, "solve", 0, &rc);
    if (rc || (solve && parse_solve(c, solve, m)))
        return -1;
    return 0;
}

static int parse_doc(ctx_t *c, yyjson_doc *doc, const psdrx_json_error *je, psdrx_config *cfg)
{
    if (!doc) {
        if (je->status == PSDRX_JSON_E_IO || je->status == PSDRX_JSON_E_SIZE)
            return fail(c, "cannot read: %s", je->msg);
        return fail(c, "invalid JSON at line %zu column %zu: %s", je->line, je->column, je->msg);
    }
    int rc = parse_root(c, yyjson_doc_get_root(doc), cfg);
    yyjson_doc_free(doc);
    return rc;
}

int psdrx_config_parse(const char *text, const char *name, psdrx_config *cfg, char *err,
                       size_t errlen)
{
    ctx_t c = {name, err, errlen};
    psdrx_json_error je;
    yyjson_doc *doc = psdrx_json_read(text, strlen(text), NULL, &je);
    return parse_doc(&c, doc, &je, cfg);
}

int psdrx_config_load(const char *path, psdrx_config *cfg, char *err, size_t errlen)
{
    ctx_t c = {path, err, errlen};
    psdrx_json_error je;
    yyjson_doc *doc = psdrx_json_read_file(path, &je);
    return parse_doc(&c, doc, &je, cfg);
}
