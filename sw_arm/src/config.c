/* psdrx configuration loader (jansson). */
#include "psdrx/config.h"

#include <jansson.h>
#include <math.h>
#include <stdint.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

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

static int get_num(ctx_t *c, json_t *obj, const char *sect, const char *key, double *out,
                   int required, double dflt)
{
    json_t *v = json_object_get(obj, key);
    if (!v) {
        if (!required) {
            *out = dflt;
            return 0;
        }
        return fail(c, "missing key \"%s.%s\"", sect, key);
    }
    if (!json_is_number(v))
        return fail(c, "key \"%s.%s\" must be a number", sect, key);
    double d = json_number_value(v);
    if (!isfinite(d))
        return fail(c, "key \"%s.%s\" is not finite", sect, key);
    *out = d;
    return 0;
}

static int get_vec(ctx_t *c, json_t *obj, const char *sect, const char *key, double *out,
                   size_t n, int required, double dflt)
{
    json_t *a = obj ? json_object_get(obj, key) : NULL;
    if (!a) {
        if (!required) {
            for (size_t i = 0; i < n; i++)
                out[i] = dflt;
            return 0;
        }
        return fail(c, "missing key \"%s%s%s\"", sect, *sect ? "." : "", key);
    }
    if (!json_is_array(a) || json_array_size(a) != n)
        return fail(c, "key \"%s%s%s\" must be an array of %zu numbers", sect, *sect ? "." : "",
                    key, n);
    for (size_t i = 0; i < n; i++) {
        json_t *v = json_array_get(a, i);
        if (!json_is_number(v) || !isfinite(json_number_value(v)))
            return fail(c, "key \"%s%s%s\"[%zu] must be a finite number", sect, *sect ? "." : "",
                        key, i);
        out[i] = json_number_value(v);
    }
    return 0;
}

static int check_keys(ctx_t *c, json_t *obj, const char *sect, const char *const *allowed)
{
    const char *key;
    json_t *val;
    json_object_foreach(obj, key, val)
    {
        int ok = 0;
        for (const char *const *a = allowed; *a; a++)
            if (strcmp(*a, key) == 0)
                ok = 1;
        if (!ok)
            return fail(c, "unknown key \"%s.%s\"", sect, key);
    }
    return 0;
}

static json_t *get_section(ctx_t *c, json_t *root, const char *sect, int required, int *rc)
{
    json_t *s = json_object_get(root, sect);
    *rc = 0;
    if (!s) {
        if (required)
            *rc = fail(c, "missing section \"%s\"", sect);
        return NULL;
    }
    if (!json_is_object(s)) {
        *rc = fail(c, "section \"%s\" must be an object", sect);
        return NULL;
    }
    return s;
}

static int get_uint(ctx_t *c, json_t *obj, const char *sect, const char *key, unsigned *out,
                    int required, unsigned dflt, unsigned max)
{
    json_t *v = json_object_get(obj, key);
    if (!v) {
        if (required)
            return fail(c, "missing key \"%s.%s\"", sect, key);
        *out = dflt;
        return 0;
    }
    if (!json_is_integer(v) || json_integer_value(v) < 0 || json_integer_value(v) > (json_int_t)max)
        return fail(c, "key \"%s.%s\" must be an integer in 0 .. %u", sect, key, max);
    *out = (unsigned)json_integer_value(v);
    return 0;
}

static int parse_run(ctx_t *c, json_t *run, psdrx_run_config *r)
{
    static const char *const keys[] = {"agents", "window_ms", "hop_ms", "noise_band", "noise_k",
                                       "gold_n", "gold_thresh", "gold_acq_shift", "tone_coefs",
                                       "min_snr_db", NULL};
    if (check_keys(c, run, "run", keys))
        return -1;
    r->present = 1;
    if (get_num(c, run, "run", "window_ms", &r->window_ms, 0, 10.0) ||
        get_num(c, run, "run", "hop_ms", &r->hop_ms, 0, 1.0))
        return -1;
    if (!(r->window_ms > 0.0) || !(r->hop_ms > 0.0) || r->window_ms > 60000.0)
        return fail(c, "keys \"run.window_ms\" and \"run.hop_ms\" must be in (0, 60000]");
    double k = r->window_ms / r->hop_ms;
    if (fabs(k - floor(k + 0.5)) > 1e-9 || k < 1.0)
        return fail(c, "\"run.window_ms\" must be a whole multiple of \"run.hop_ms\"");
    /* run.min_snr_db: tone no_signal threshold (added for the fault cases, sw_arm/src/run.c) */
    if (get_num(c, run, "run", "min_snr_db", &r->min_snr_db, 0, 10.0))
        return -1;
    if (!isfinite(r->min_snr_db) || r->min_snr_db < -30.0 || r->min_snr_db > 60.0)
        return fail(c, "key \"run.min_snr_db\" must be in -30 .. 60 dB");
    json_t *nb = json_object_get(run, "noise_band");
    if (nb && !json_is_boolean(nb))
        return fail(c, "key \"run.noise_band\" must be true or false");
    r->noise_band = nb ? json_is_true(nb) : 1;
    for (int b = 0; b < PSDRX_MAX_BANDS; b++)
        r->noise_k[b] = 1.0;
    json_t *nk = json_object_get(run, "noise_k");
    if (nk) {
        if (!json_is_array(nk) || json_array_size(nk) < 1 || json_array_size(nk) > PSDRX_MAX_BANDS)
            return fail(c, "key \"run.noise_k\" must be an array of 1 .. %d numbers (one per "
                           "band)",
                        PSDRX_MAX_BANDS);
        for (size_t b = 0; b < json_array_size(nk); b++) {
            json_t *v = json_array_get(nk, b);
            if (!json_is_number(v) || !(json_number_value(v) >= 0.0) ||
                !isfinite(json_number_value(v)))
                return fail(c, "key \"run.noise_k\"[%zu] must be a finite number >= 0", b);
            r->noise_k[b] = json_number_value(v);
        }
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
    json_t *th = json_object_get(run, "gold_thresh");
    if (th) {
        static const char *const tk[] = {"peak2", "mean", NULL};
        if (!json_is_object(th) || check_keys(c, th, "run.gold_thresh", tk) ||
            get_uint(c, th, "run.gold_thresh", "peak2", &r->gold_thresh_peak2, 1, 0, 0xffff) ||
            get_uint(c, th, "run.gold_thresh", "mean", &r->gold_thresh_mean, 1, 0, 0xffff))
            return th && !json_is_object(th) ? fail(c, "\"run.gold_thresh\" must be an object")
                                              : -1;
    }
    json_t *tc = json_object_get(run, "tone_coefs");
    if (tc) {
        if (!json_is_array(tc) || json_array_size(tc) == 0 ||
            json_array_size(tc) > PSDRX_MAX_BANDS)
            return fail(c, "key \"run.tone_coefs\" must be an array of 1 .. %d bands",
                        PSDRX_MAX_BANDS);
        r->n_coef_bands = (unsigned)json_array_size(tc);
        for (size_t b = 0; b < json_array_size(tc); b++) {
            json_t *band = json_array_get(tc, b);
            size_t n = json_is_array(band) ? json_array_size(band) : 0;
            if (n == 0 || n > PSDRX_MAX_COEFS || (b > 0 && n != r->n_coefs))
                return fail(c, "\"run.tone_coefs\"[%zu] must be an array of 1 .. %d words, the "
                               "same count for every band",
                            b, PSDRX_MAX_COEFS);
            r->n_coefs = (unsigned)n;
            for (size_t i = 0; i < n; i++) {
                json_t *w = json_array_get(band, i);
                if (!json_is_integer(w) || json_integer_value(w) < -2147483648LL ||
                    json_integer_value(w) > 4294967295LL)
                    return fail(c, "\"run.tone_coefs\"[%zu][%zu] must be a 32-bit integer", b,
                                i);
                r->coefs[b][i] = (unsigned)(uint32_t)json_integer_value(w);
            }
        }
    }
    json_t *ag = json_object_get(run, "agents");
    if (!ag || !json_is_array(ag) || json_array_size(ag) == 0)
        return fail(c, "key \"run.agents\" must be a non-empty array");
    if (json_array_size(ag) > PSDRX_MAX_AGENTS)
        return fail(c, "key \"run.agents\": at most %d agents", PSDRX_MAX_AGENTS);
    r->n_agents = (unsigned)json_array_size(ag);
    for (size_t i = 0; i < json_array_size(ag); i++) {
        json_t *a = json_array_get(ag, i);
        static const char *const akeys[] = {"id", "band", "gold_slot", "gold_code", NULL};
        char sect[48];
        snprintf(sect, sizeof sect, "run.agents[%zu]", i);
        if (!json_is_object(a))
            return fail(c, "\"%s\" must be an object", sect);
        if (check_keys(c, a, sect, akeys))
            return -1;
        json_t *id = json_object_get(a, "id");
        if (!json_is_integer(id))
            return fail(c, "key \"%s.id\" must be an integer", sect);
        r->agent[i].id = (int)json_integer_value(id);
        json_t *band = json_object_get(a, "band"), *slot = json_object_get(a, "gold_slot");
        if ((band != NULL) == (slot != NULL))
            return fail(c, "\"%s\" needs exactly one of \"band\" (tone) or \"gold_slot\" "
                           "(Gold code)",
                        sect);
        if (band) {
            r->agent[i].kind = 0;
            if (get_uint(c, a, sect, "band", &r->agent[i].band, 1, 0, PSDRX_MAX_BANDS - 1))
                return -1;
            if (json_object_get(a, "gold_code"))
                return fail(c, "\"%s\": \"gold_code\" needs \"gold_slot\"", sect);
        } else {
            r->agent[i].kind = 1;
            unsigned ncodes = (1u << r->gold_n) + 1u; /* N + 2 codes: 0 .. 2^n */
            if (get_uint(c, a, sect, "gold_slot", &r->agent[i].slot, 1, 0, 7) ||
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

static int parse_root(ctx_t *c, json_t *root, psdrx_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    if (!json_is_object(root))
        return fail(c, "top level must be a JSON object");
    int rc;
    json_t *psd = get_section(c, root, "psd", 1, &rc);
    if (rc)
        return -1;
    json_t *lens = get_section(c, root, "lens", 1, &rc);
    if (rc)
        return -1;
    json_t *el = get_section(c, root, "electrical", 1, &rc);
    if (rc)
        return -1;
    json_t *run = get_section(c, root, "run", 0, &rc);
    if (rc)
        return -1;
    static const char *const kpsd[] = {"lx_mm", "ly_mm", NULL};
    static const char *const klens[] = {"f_mm", "cx_mm", "cy_mm", "k1", "k2", NULL};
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
        get_vec(c, root, "", "plane", m->plane.abcd, 4, 1, 0) ||
        get_vec(c, el, "electrical", "gain", m->elec.gain, 4, 1, 0) ||
        get_vec(c, el, "electrical", "offset", m->elec.offset, 4, 1, 0) ||
        get_vec(c, el, "electrical", "noise_floor", m->elec.noise_floor, 4, 0, 0.0))
        return -1;
    if (!(m->psd.lx_mm > 0.0) || !(m->psd.ly_mm > 0.0))
        return fail(c, "\"psd.lx_mm\" and \"psd.ly_mm\" must be positive");
    if (!(m->lens.f_mm > 0.0))
        return fail(c, "\"lens.f_mm\" must be positive");
    for (int i = 0; i < 4; i++)
        if (m->elec.noise_floor[i] < 0.0)
            return fail(c, "\"electrical.noise_floor\"[%d] must not be negative", i);
    if (psdrx_model_check(m) != PSDRX_OK)
        return fail(c, "\"plane\" must have a non-zero normal (A, B, C)");
    if (run && parse_run(c, run, &cfg->run))
        return -1;
    return 0;
}

int psdrx_config_parse(const char *text, const char *name, psdrx_config *cfg, char *err,
                       size_t errlen)
{
    ctx_t c = {name, err, errlen};
    json_error_t je;
    json_t *root = json_loads(text, JSON_REJECT_DUPLICATES, &je);
    if (!root)
        return fail(&c, "invalid JSON at line %d column %d: %s", je.line, je.column, je.text);
    int rc = parse_root(&c, root, cfg);
    json_decref(root);
    return rc;
}

int psdrx_config_load(const char *path, psdrx_config *cfg, char *err, size_t errlen)
{
    ctx_t c = {path, err, errlen};
    json_error_t je;
    json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &je);
    if (!root) {
        if (je.line < 0 || je.position == 0)
            return fail(&c, "cannot read: %s", je.text);
        return fail(&c, "invalid JSON at line %d column %d: %s", je.line, je.column, je.text);
    }
    int rc = parse_root(&c, root, cfg);
    json_decref(root);
    return rc;
}
