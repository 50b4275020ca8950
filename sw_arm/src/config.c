/* psdrx configuration loader (jansson). */
#include "psdrx/config.h"

#include <jansson.h>
#include <math.h>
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

static int parse_run(ctx_t *c, json_t *run, psdrx_run_config *r)
{
    static const char *const keys[] = {"agents", "window_ms", "hop_ms", "gold_n", NULL};
    if (check_keys(c, run, "run", keys))
        return -1;
    r->present = 1;
    if (get_num(c, run, "run", "window_ms", &r->window_ms, 0, 10.0) ||
        get_num(c, run, "run", "hop_ms", &r->hop_ms, 0, 10.0))
        return -1;
    double gn;
    if (get_num(c, run, "run", "gold_n", &gn, 0, 9.0))
        return -1;
    if (gn != 9.0 && gn != 10.0)
        return fail(c, "key \"run.gold_n\" must be 9 or 10");
    r->gold_n = (int)gn;
    if (!(r->window_ms > 0.0) || !(r->hop_ms > 0.0))
        return fail(c, "keys \"run.window_ms\" and \"run.hop_ms\" must be positive");
    json_t *ag = json_object_get(run, "agents");
    if (!ag || !json_is_array(ag) || json_array_size(ag) == 0)
        return fail(c, "key \"run.agents\" must be a non-empty array");
    if (json_array_size(ag) > PSDRX_MAX_AGENTS)
        return fail(c, "key \"run.agents\": at most %d agents", PSDRX_MAX_AGENTS);
    r->n_agents = (unsigned)json_array_size(ag);
    for (size_t i = 0; i < json_array_size(ag); i++) {
        json_t *a = json_array_get(ag, i);
        static const char *const akeys[] = {"id", "tone_hz", "gold_code", NULL};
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
        json_t *tone = json_object_get(a, "tone_hz"), *gold = json_object_get(a, "gold_code");
        if ((tone != NULL) == (gold != NULL))
            return fail(c, "\"%s\" needs exactly one of \"tone_hz\" or \"gold_code\"", sect);
        if (tone) {
            r->agent[i].kind = 0;
            if (get_num(c, a, sect, "tone_hz", &r->agent[i].freq_hz, 1, 0.0))
                return -1;
            if (!(r->agent[i].freq_hz > 0.0))
                return fail(c, "key \"%s.tone_hz\" must be positive", sect);
        } else {
            r->agent[i].kind = 1;
            if (!json_is_integer(gold) || json_integer_value(gold) < 0)
                return fail(c, "key \"%s.gold_code\" must be a non-negative integer", sect);
            r->agent[i].code = (int)json_integer_value(gold);
            if (r->agent[i].code >= (1 << r->gold_n) + 1)
                return fail(c, "key \"%s.gold_code\" beyond the n=%d family (N+2 codes)", sect,
                            r->gold_n);
        }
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
