/* psdrx JSON-lines records: yyjson reader (duplicate keys rejected here) and a formatter whose
 * numbers come from yyjson's shortest round-trip writer. */
#include "psdrx/records.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "psdrx/json.h"

static const char *const rec_names[] = {"ok", "bad_json", "missing_field", "bad_field",
                                        "non_finite"};

const char *psdrx_rec_status_name(psdrx_rec_status st)
{
    if ((unsigned)st >= sizeof rec_names / sizeof rec_names[0])
        return "unknown";
    return rec_names[st];
}

/* ---- reader ---- */

/* Bytes of the on-stack pool the reader allocates from: enough for lines of ~2 KiB (the
 * input copy plus the value array); longer lines fall back to malloc. */
#define PARSE_POOL_WORDS 1024

static psdrx_rec_status num_field(yyjson_val *v, double *out)
{
    if (!yyjson_is_num(v))
        return PSDRX_REC_BAD_FIELD;
    *out = yyjson_get_num(v);
    return isfinite(*out) ? PSDRX_REC_OK : PSDRX_REC_NONFINITE;
}

static psdrx_rec_status fields(yyjson_val *root, psdrx_record *rec, char *msg, size_t msglen)
{
    if (!yyjson_is_obj(root)) {
        snprintf(msg, msglen, "line is not a JSON object");
        return PSDRX_REC_BAD_JSON;
    }
    yyjson_val *t = yyjson_obj_getn(root, "t", 1);
    yyjson_val *ag = yyjson_obj_getn(root, "agent", 5);
    yyjson_val *v = yyjson_obj_getn(root, "v", 1);
    if (t && yyjson_is_num(t) && isfinite(yyjson_get_num(t))) {
        rec->t = yyjson_get_num(t);
        rec->has_t = 1;
    }
    if (ag && psdrx_json_get_int(ag, &rec->agent))
        rec->has_agent = 1;
    if (!t || !ag || !v) {
        snprintf(msg, msglen, "missing field \"%s\"", !t ? "t" : !ag ? "agent" : "v");
        return PSDRX_REC_MISSING;
    }
    psdrx_rec_status st;
    if ((st = num_field(t, &rec->t)) != PSDRX_REC_OK) {
        snprintf(msg, msglen, "field \"t\" must be a finite number");
        return st;
    }
    if (!rec->has_agent) {
        snprintf(msg, msglen, "field \"agent\" must be an integer (64-bit signed range)");
        return PSDRX_REC_BAD_FIELD;
    }
    if (!yyjson_is_arr(v) || yyjson_arr_size(v) != PSDRX_NCH) {
        snprintf(msg, msglen, "field \"v\" must be an array of 4 numbers [X1, X2, Y1, Y2]");
        return PSDRX_REC_BAD_FIELD;
    }
    size_t i, max;
    yyjson_val *e;
    yyjson_arr_foreach(v, i, max, e) {
        if ((st = num_field(e, &rec->v[i])) != PSDRX_REC_OK) {
            snprintf(msg, msglen, "field \"v\"[%zu] must be a finite number", i);
            return st;
        }
    }
    return PSDRX_REC_OK;
}

psdrx_rec_status psdrx_record_parse(const char *line, size_t len, psdrx_record *rec, char *msg,
                                    size_t msglen)
{
    memset(rec, 0, sizeof *rec);
    msg[0] = '\0';
    /* strict RFC 8259: no NaN/Infinity literals, comments, trailing commas or garbage after
       the object, valid UTF-8; yyjson copies the line (it need not be NUL-terminated) */
    uint64_t pool[PARSE_POOL_WORDS];
    yyjson_alc alc;
    yyjson_alc_pool_init(&alc, pool, sizeof pool);
    psdrx_json_error je;
    yyjson_doc *doc = psdrx_json_read(line, len, &alc, &je);
    if (!doc) {
        switch (je.status) {
        case PSDRX_JSON_E_RANGE:
            snprintf(msg, msglen, "number out of range (non-finite) at column %zu: %s",
                     je.column, je.msg);
            return PSDRX_REC_NONFINITE;
        case PSDRX_JSON_E_DUPLICATE:
            snprintf(msg, msglen, "invalid JSON: %s", je.msg);
            return PSDRX_REC_BAD_JSON;
        case PSDRX_JSON_E_NOMEM:
            snprintf(msg, msglen, "out of memory reading a %zu-byte line", len);
            return PSDRX_REC_BAD_JSON;
        default:
            snprintf(msg, msglen, "invalid JSON at column %zu: %s", je.column, je.msg);
            return PSDRX_REC_BAD_JSON;
        }
    }
    psdrx_rec_status st = fields(yyjson_doc_get_root(doc), rec, msg, msglen);
    yyjson_doc_free(doc);
    return st;
}

/* ---- formatter ---- */

/* A one-shot allocator over a small buffer: the writer's single allocation for one number. */
typedef struct {
    char buf[64];
    int busy;
} num_scratch;

static void *scr_malloc(void *ctx, size_t size)
{
    num_scratch *s = ctx;
    if (s->busy || size > sizeof s->buf)
        return NULL;
    s->busy = 1;
    return s->buf;
}

static void *scr_realloc(void *ctx, void *ptr, size_t old, size_t size)
{
    num_scratch *s = ctx;
    (void)old;
    return ptr == s->buf && size <= sizeof s->buf ? ptr : NULL;
}

static void scr_free(void *ctx, void *ptr)
{
    num_scratch *s = ctx;
    if (ptr == s->buf)
        s->busy = 0;
}

typedef struct {
    char *p, *end;
    int full;
    num_scratch scr;
    yyjson_alc alc;
} out_buf;

/* The writer's allocation for one number: the free room of the output line itself when it is
 * large enough (the number is then written in place, no copy), else the scratch buffer. */
static void *out_malloc(void *ctx, size_t size)
{
    out_buf *o = ctx;
    if ((size_t)(o->end - o->p) >= size)
        return o->p;
    return scr_malloc(&o->scr, size);
}

static void *out_realloc(void *ctx, void *ptr, size_t old, size_t size)
{
    out_buf *o = ctx;
    if (ptr == o->p)
        return (size_t)(o->end - o->p) >= size ? ptr : NULL;
    return scr_realloc(&o->scr, ptr, old, size);
}

static void out_free(void *ctx, void *ptr)
{
    out_buf *o = ctx;
    if (ptr != o->p)
        scr_free(&o->scr, ptr);
}

static void put(out_buf *o, const char *s, size_t n)
{
    if (o->full || (size_t)(o->end - o->p) < n) {
        o->full = 1;
        return;
    }
    memcpy(o->p, s, n);
    o->p += n;
}

#define PUT_LIT(o, s) put((o), (s), sizeof(s) - 1)

/* one value through yyjson's number writer: shortest representation that reads back to the
 * same double (integral values as "2500.0"); NaN/inf (never on an ok line) as null */
static void put_val(out_buf *o, yyjson_mut_val *val)
{
    size_t n = 0;
    char *s = yyjson_mut_val_write_opts(val, YYJSON_WRITE_INF_AND_NAN_AS_NULL, &o->alc, &n,
                                        NULL);
    if (!s) {
        o->full = 1;
        return;
    }
    if (s == o->p) { /* written in place (its NUL is overwritten by what follows) */
        o->p += n;
        return;
    }
    put(o, s, n);
    o->alc.free(o->alc.ctx, s);
}

static void put_real(out_buf *o, double d)
{
    yyjson_mut_val val;
    yyjson_mut_set_real(&val, d);
    put_val(o, &val);
}

static void put_sint(out_buf *o, long long i)
{
    yyjson_mut_val val;
    yyjson_mut_set_sint(&val, (int64_t)i);
    put_val(o, &val);
}

size_t psdrx_format_result(char *buf, size_t buflen, const psdrx_record *rec,
                           const char *status, const psdrx_position *pos)
{
    return psdrx_format_result_ex(buf, buflen, rec, status, pos, 0);
}

size_t psdrx_format_result_ex(char *buf, size_t buflen, const psdrx_record *rec,
                              const char *status, const psdrx_position *pos, int with_meas)
{
    if (!buf || buflen == 0)
        return 0;
    out_buf o = {.p = buf, .end = buf + buflen - 1}; /* room for the NUL */
    o.alc = (yyjson_alc){out_malloc, out_realloc, out_free, &o};
    PUT_LIT(&o, "{\"t\": ");
    if (rec && rec->has_t)
        put_real(&o, rec->t);
    else
        PUT_LIT(&o, "null");
    PUT_LIT(&o, ", \"agent\": ");
    if (rec && rec->has_agent)
        put_sint(&o, rec->agent);
    else
        PUT_LIT(&o, "null");
    if (strcmp(status, "ok") == 0 && pos) {
        PUT_LIT(&o, ", \"x\": ");
        put_real(&o, pos->x);
        PUT_LIT(&o, ", \"y\": ");
        put_real(&o, pos->y);
        PUT_LIT(&o, ", \"z\": ");
        put_real(&o, pos->z);
        PUT_LIT(&o, ", \"theta_x\": ");
        put_real(&o, pos->theta_x);
        PUT_LIT(&o, ", \"theta_y\": ");
        put_real(&o, pos->theta_y);
        PUT_LIT(&o, ", \"impact\": [");
        put_real(&o, pos->impact_x);
        PUT_LIT(&o, ", ");
        put_real(&o, pos->impact_y);
        if (with_meas) {
            PUT_LIT(&o, "], \"meas\": [");
            put_real(&o, pos->meas_x);
            PUT_LIT(&o, ", ");
            put_real(&o, pos->meas_y);
        }
        PUT_LIT(&o, "], \"status\": \"ok\"}\n");
    } else {
        /* status names are fixed identifiers: no escaping needed, but never trust it blindly */
        size_t n = strlen(status);
        for (size_t i = 0; i < n; i++)
            if (status[i] == '"' || status[i] == '\\' || (unsigned char)status[i] < 0x20)
                return 0;
        PUT_LIT(&o, ", \"status\": \"");
        put(&o, status, n);
        PUT_LIT(&o, "\"}\n");
    }
    if (o.full)
        return 0;
    *o.p = '\0';
    return (size_t)(o.p - buf);
}
