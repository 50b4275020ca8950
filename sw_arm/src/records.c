/* psdrx JSON-lines records: a reader for the fixed layout psdrx run writes, a single-pass
 * reader for the record schema in any key order, the yyjson reader as their fallback
 * (duplicate keys rejected there), and the JSON / CSV line formatters. */
#include "psdrx/records.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "psdrx/json.h"
#include "psdrx/numconv.h"

static const char *const rec_names[] = {"ok", "bad_json", "missing_field", "bad_field",
                                        "non_finite"};

const char *psdrx_rec_status_name(psdrx_rec_status st)
{
    if ((unsigned)st >= sizeof rec_names / sizeof rec_names[0])
        return "unknown";
    return rec_names[st];
}

/* ---- upstream statuses ---- */

static const char *const run_statuses[] = {"ok", "adc_saturated", "no_signal", "not_detected",
                                           "pl_restart"};

const char *psdrx_rec_upstream_status(const char *name, size_t n)
{
    for (size_t i = 0; i < sizeof run_statuses / sizeof run_statuses[0]; i++)
        if (strlen(run_statuses[i]) == n && memcmp(run_statuses[i], name, n) == 0)
            return run_statuses[i];
    for (int s = 1; s < PSDRX_STATUS_COUNT; s++) {
        const char *sn = psdrx_status_name((psdrx_status)s);
        if (strlen(sn) == n && memcmp(sn, name, n) == 0)
            return sn;
    }
    return NULL;
}

int psdrx_rec_solves(const char *status)
{
    return !status || strcmp(status, "ok") == 0 || strcmp(status, "adc_saturated") == 0;
}

static int is_pl_restart(const char *status)
{
    return status && strcmp(status, "pl_restart") == 0;
}

/* ---- single-pass reader ---- */

enum { K_T = 1, K_AGENT = 2, K_V = 4, K_STATUS = 8, K_SET = 16, K_SEQ = 32, K_WALL = 64 };

static inline const char *skip_ws(const char *p, const char *end)
{
    /* the common cases first: nothing, or one space */
    if (p < end && *p == ' ')
        p++;
    if (p == end || (unsigned char)*p > ' ')
        return p;
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n'))
        p++;
    return p;
}

/* a plain string (printable ASCII, no escapes) at p ('"' already consumed): its bytes and the
 * byte after the closing quote, or NULL */
static inline const char *plain_string(const char *p, const char *end, const char **s,
                                       size_t *n)
{
    const char *q = p;
    while (q < end && *q != '"') {
        unsigned char ch = (unsigned char)*q;
        if (ch < 0x20 || ch >= 0x7f || ch == '\\')
            return NULL;
        q++;
    }
    if (q == end)
        return NULL;
    *s = p;
    *n = (size_t)(q - p);
    return q + 1;
}

/* a number the fast conversion decides (not "-0": yyjson reads it as the integer 0) */
static inline const char *fast_num(const char *p, const char *end, double *out)
{
    const char *next;
    if (end - p >= 2 && p[0] == '-' && p[1] == '0' &&
        (end - p == 2 || (p[2] != '.' && p[2] != 'e' && p[2] != 'E')))
        return NULL;
    return psdrx_scan_double(p, end, out, &next) == PSDRX_NUM_OK ? next : NULL;
}

/* an integer literal of at most 18 digits (within int64), not "-0" */
static inline const char *fast_int(const char *p, const char *end, long long *out)
{
    int neg = 0;
    if (p < end && *p == '-') {
        neg = 1;
        p++;
    }
    if (p == end || (unsigned)(*p - '0') >= 10u)
        return NULL;
    if (*p == '0') {
        p++;
        if (neg || (p < end && ((unsigned)(*p - '0') < 10u || *p == '.' || *p == 'e' ||
                                *p == 'E')))
            return NULL;
        *out = 0;
        return p;
    }
    long long v = 0;
    int nd = 0;
    while (p < end && (unsigned)(*p - '0') < 10u) {
        if (++nd > 18)
            return NULL;
        v = v * 10 + (*p - '0');
        p++;
    }
    if (p < end && (*p == '.' || *p == 'e' || *p == 'E'))
        return NULL;
    *out = neg ? -v : v;
    return p;
}

/* 1: the line is a valid record of the schema and rec is filled; 0: anything else (the full
 * reader decides, with its message) */
static int fast_parse(const char *p, const char *end, psdrx_record *rec)
{
    unsigned seen = 0;
    p = skip_ws(p, end);
    if (p == end || *p++ != '{')
        return 0;
    p = skip_ws(p, end);
    for (;;) {
        const char *key, *s;
        size_t kn, sn;
        long long iv;
        if (p == end || *p++ != '"' || !(p = plain_string(p, end, &key, &kn)))
            return 0;
        p = skip_ws(p, end);
        if (p == end || *p++ != ':')
            return 0;
        p = skip_ws(p, end);
        unsigned k;
        if (kn == 1 && key[0] == 't') {
            k = K_T;
            p = fast_num(p, end, &rec->t);
        } else if (kn == 1 && key[0] == 'v') {
            k = K_V;
            if (p == end || *p++ != '[')
                return 0;
            for (int i = 0; i < PSDRX_NCH; i++) {
                p = skip_ws(p, end);
                if (!(p = fast_num(p, end, &rec->v[i])))
                    return 0;
                p = skip_ws(p, end);
                if (p == end || *p++ != (i == PSDRX_NCH - 1 ? ']' : ','))
                    return 0;
            }
        } else if (kn == 5 && memcmp(key, "agent", 5) == 0) {
            k = K_AGENT;
            p = fast_int(p, end, &rec->agent);
        } else if (kn == 6 && memcmp(key, "status", 6) == 0) {
            k = K_STATUS;
            if (p == end || *p++ != '"' || !(p = plain_string(p, end, &s, &sn)) ||
                !(rec->status = psdrx_rec_upstream_status(s, sn)))
                return 0;
        } else if (kn == 3 && (memcmp(key, "set", 3) == 0 || memcmp(key, "seq", 3) == 0)) {
            k = key[2] == 't' ? K_SET : K_SEQ;
            if (!(p = fast_int(p, end, &iv)) || iv < 0)
                return 0;
            *(k == K_SET ? &rec->set : &rec->seq) = (unsigned long long)iv;
        } else if (kn == 4 && memcmp(key, "wall", 4) == 0) {
            k = K_WALL;
            p = fast_num(p, end, &rec->wall);
        } else {
            return 0; /* other keys: the full reader (any value, duplicates at any depth) */
        }
        if (!p || (seen & k))
            return 0;
        seen |= k;
        p = skip_ws(p, end);
        if (p == end)
            return 0;
        if (*p == ',') {
            p = skip_ws(p + 1, end);
            continue;
        }
        if (*p++ != '}')
            return 0;
        break;
    }
    if (skip_ws(p, end) != end || !(seen & K_T))
        return 0;
    int pl = is_pl_restart(rec->status);
    if ((!(seen & K_AGENT) && !pl) || (!(seen & K_V) && psdrx_rec_solves(rec->status)))
        return 0;
    rec->has_t = 1;
    rec->has_agent = (seen & K_AGENT) && !pl;
    rec->no_agent = pl;
    rec->has_v = (seen & K_V) != 0;
    rec->has_set = (seen & K_SET) != 0;
    rec->has_seq = (seen & K_SEQ) != 0;
    rec->has_wall = (seen & K_WALL) != 0;
    return 1;
}

/* the literal key text lit (n bytes) at p: the byte after it, or NULL */
static inline const char *lit(const char *p, const char *end, const char *s, size_t n)
{
    return (size_t)(end - p) >= n && memcmp(p, s, n) == 0 ? p + n : NULL;
}
#define LIT_AT(p, end, s) ((p) ? lit((p), (end), (s), sizeof(s) - 1) : NULL)

/* 1: the line is byte for byte in the layout psdrx run and the tools write
 *   {["seq": N, "set": N, ]"t": T, ["wall": W, ]"agent": A, "v": [V, V, V, V]}
 * (one space after ':' and ','), rec filled as fast_parse fills it; 0: anything else.
 * Every key appears at most once by construction. */
static int layout_parse(const char *p, const char *end, psdrx_record *rec)
{
    long long iv;
    if (!(p = lit(p, end, "{\"", 2)))
        return 0;
    if (end - p >= 7 && memcmp(p, "seq\": ", 6) == 0) {
        if (!(p = fast_int(p + 6, end, &iv)) || iv < 0)
            return 0;
        rec->seq = (unsigned long long)iv;
        if (!(p = LIT_AT(p, end, ", \"set\": ")) || !(p = fast_int(p, end, &iv)) || iv < 0)
            return 0;
        rec->set = (unsigned long long)iv;
        rec->has_seq = rec->has_set = 1;
        if (!(p = LIT_AT(p, end, ", \"")))
            return 0;
    }
    if (!(p = LIT_AT(p, end, "t\": ")) || !(p = fast_num(p, end, &rec->t)))
        return 0;
    if (end - p >= 10 && memcmp(p, ", \"wall\": ", 10) == 0) {
        if (!(p = fast_num(p + 10, end, &rec->wall)))
            return 0;
        rec->has_wall = 1;
    }
    if (!(p = LIT_AT(p, end, ", \"agent\": ")) || !(p = fast_int(p, end, &rec->agent)) ||
        !(p = LIT_AT(p, end, ", \"v\": [")))
        return 0;
    for (int i = 0; i < PSDRX_NCH; i++) {
        if (!(p = fast_num(p, end, &rec->v[i])))
            return 0;
        if (i < PSDRX_NCH - 1 && !(p = LIT_AT(p, end, ", ")))
            return 0;
    }
    if (!(p = LIT_AT(p, end, "]")))
        return 0;
    if (end - p >= 8 && memcmp(p, ", \"dt\": ", 8) == 0) {
        if (!(p = fast_num(p + 8, end, &rec->dt)) || !(fabs(rec->dt) <= PSDRX_REC_MAX_DT))
            return 0;
        rec->has_dt = 1;
    }
    if (!(p = LIT_AT(p, end, "}")) || skip_ws(p, end) != end)
        return 0;
    rec->has_t = rec->has_agent = rec->has_v = 1;
    return 1;
}

/* ---- full reader (yyjson) ---- */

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

static int count_field(yyjson_val *v, unsigned long long *out)
{
    long long i;
    if (!psdrx_json_get_int(v, &i) || i < 0)
        return 0;
    *out = (unsigned long long)i;
    return 1;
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
    yyjson_val *stv = yyjson_obj_getn(root, "status", 6);
    yyjson_val *set = yyjson_obj_getn(root, "set", 3);
    yyjson_val *seq = yyjson_obj_getn(root, "seq", 3);
    yyjson_val *wall = yyjson_obj_getn(root, "wall", 4);
    if (t && yyjson_is_num(t) && isfinite(yyjson_get_num(t))) {
        rec->t = yyjson_get_num(t);
        rec->has_t = 1;
    }
    if (ag && psdrx_json_get_int(ag, &rec->agent))
        rec->has_agent = 1;
    if (stv) {
        rec->status = yyjson_is_str(stv) ? psdrx_rec_upstream_status(yyjson_get_str(stv),
                                                                     yyjson_get_len(stv))
                                         : NULL;
        if (!rec->status) {
            snprintf(msg, msglen, "field \"status\" must be a status of psdrx run (ok, "
                                  "adc_saturated, no_signal, not_detected, pl_restart or a "
                                  "solver status)");
            return PSDRX_REC_BAD_FIELD;
        }
    }
    int pl = is_pl_restart(rec->status), need_v = psdrx_rec_solves(rec->status);
    rec->no_agent = pl;
    if (pl)
        rec->has_agent = 0;
    if (!t || (!ag && !pl) || (!v && need_v)) {
        snprintf(msg, msglen, "missing field \"%s\"", !t ? "t" : (!ag && !pl) ? "agent" : "v");
        return PSDRX_REC_MISSING;
    }
    psdrx_rec_status st;
    if ((st = num_field(t, &rec->t)) != PSDRX_REC_OK) {
        snprintf(msg, msglen, "field \"t\" must be a finite number");
        return st;
    }
    if (ag && !pl && !rec->has_agent) {
        snprintf(msg, msglen, "field \"agent\" must be an integer (64-bit signed range)");
        return PSDRX_REC_BAD_FIELD;
    }
    if (v) {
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
        rec->has_v = 1;
    }
    if ((set && !(rec->has_set = count_field(set, &rec->set))) ||
        (seq && !(rec->has_seq = count_field(seq, &rec->seq)))) {
        snprintf(msg, msglen, "field \"%s\" must be a non-negative integer",
                 set && !rec->has_set ? "set" : "seq");
        return PSDRX_REC_BAD_FIELD;
    }
    if (wall) {
        if ((st = num_field(wall, &rec->wall)) != PSDRX_REC_OK) {
            snprintf(msg, msglen, "field \"wall\" must be a finite number");
            return st;
        }
        rec->has_wall = 1;
    }
    yyjson_val *dt = yyjson_obj_getn(root, "dt", 2);
    if (dt) {
        if ((st = num_field(dt, &rec->dt)) != PSDRX_REC_OK || !(fabs(rec->dt) <= PSDRX_REC_MAX_DT)) {
            snprintf(msg, msglen, "field \"dt\" must be a finite number of seconds, |dt| <= %g",
                     PSDRX_REC_MAX_DT);
            return st != PSDRX_REC_OK ? st : PSDRX_REC_BAD_FIELD;
        }
        rec->has_dt = 1;
    }
    return PSDRX_REC_OK;
}

static psdrx_rec_status full_parse(const char *line, size_t len, psdrx_record *rec, char *msg,
                                   size_t msglen)
{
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

psdrx_rec_status psdrx_record_parse(const char *line, size_t len, psdrx_record *rec, char *msg,
                                    size_t msglen)
{
    memset(rec, 0, sizeof *rec);
    msg[0] = '\0';
    if (layout_parse(line, line + len, rec))
        return PSDRX_REC_OK;
    memset(rec, 0, sizeof *rec);
    if (fast_parse(line, line + len, rec))
        return PSDRX_REC_OK;
    memset(rec, 0, sizeof *rec);
    return full_parse(line, len, rec, msg, msglen);
}

psdrx_rec_status psdrx_record_parse_full(const char *line, size_t len, psdrx_record *rec,
                                         char *msg, size_t msglen)
{
    memset(rec, 0, sizeof *rec);
    msg[0] = '\0';
    return full_parse(line, len, rec, msg, msglen);
}

static int same_double(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

int psdrx_record_equal(const psdrx_record *a, const psdrx_record *b)
{
    for (int i = 0; i < PSDRX_NCH; i++)
        if (!same_double(a->v[i], b->v[i]))
            return 0;
    return same_double(a->t, b->t) && a->agent == b->agent && a->has_t == b->has_t &&
           a->has_agent == b->has_agent && a->has_v == b->has_v && a->no_agent == b->no_agent &&
           a->seq == b->seq && a->set == b->set && same_double(a->wall, b->wall) &&
           a->has_seq == b->has_seq && a->has_set == b->has_set && a->has_wall == b->has_wall &&
           a->status == b->status;
}

/* ---- formatters ---- */

/* Lines are written without bounds checks into room of PSDRX_REC_LINE_MAX bytes (the longest
 * line is about 530 bytes, each number leaves PSDRX_NUM_ROOM); a smaller caller buffer gets a
 * copy when the line fits. */
#define LIT(p, s) (memcpy((p), (s), sizeof(s) - 1), (p) += sizeof(s) - 1)
/* the literal s, then the number d */
#define LIT_NUM(p, s, d) (LIT(p, s), (p) = put_num((p), (d)))

static inline char *put_num(char *p, double d)
{
    size_t n = psdrx_write_double(p, d);
    if (n == 0) { /* NaN/inf: never on an ok line from psdrx_solve */
        memcpy(p, "null", 4);
        n = 4;
    }
    return p + n;
}

static int status_plain(const char *status, size_t *n)
{
    *n = strlen(status);
    if (*n > 64)
        return 0;
    for (size_t i = 0; i < *n; i++)
        if (status[i] == '"' || status[i] == '\\' || (unsigned char)status[i] < 0x20 ||
            status[i] == ',')
            return 0;
    return 1;
}

static int is_ok(const char *s)
{
    return s[0] == 'o' && s[1] == 'k' && s[2] == '\0';
}

static int has_position(const char *status, const psdrx_position *pos)
{
    return pos && (is_ok(status) || strcmp(status, "adc_saturated") == 0);
}

/* {"seq": .., "set": .., "t": .., "wall": .., "agent": .. (without the closing brace) */
static char *put_head(char *p, const psdrx_record *rec)
{
    *p++ = '{';
    if (rec && rec->has_seq) {
        LIT(p, "\"seq\": ");
        p += psdrx_write_uint(p, rec->seq);
        LIT(p, ", ");
    }
    if (rec && rec->has_set) {
        LIT(p, "\"set\": ");
        p += psdrx_write_uint(p, rec->set);
        LIT(p, ", ");
    }
    LIT(p, "\"t\": ");
    if (rec && rec->has_t)
        p = put_num(p, rec->t);
    else
        LIT(p, "null");
    if (rec && rec->has_wall) {
        LIT_NUM(p, ", \"wall\": ", rec->wall);
    }
    if (!rec || !rec->no_agent) {
        LIT(p, ", \"agent\": ");
        if (rec && rec->has_agent)
            p += psdrx_write_int(p, rec->agent);
        else
            LIT(p, "null");
    }
    return p;
}

static char *put_status_tail(char *p, const char *status, size_t n)
{
    LIT(p, ", \"status\": \"");
    memcpy(p, status, n);
    p += n;
    LIT(p, "\"}\n");
    return p;
}

/* the line in room (>= PSDRX_REC_LINE_MAX), then into buf if it fits */
static size_t finish(char *buf, size_t buflen, char *room, char *p)
{
    size_t n = (size_t)(p - room);
    if (n + 1 > buflen)
        return 0;
    if (room != buf)
        memcpy(buf, room, n);
    buf[n] = '\0';
    return n;
}

size_t psdrx_format_result(char *buf, size_t buflen, const psdrx_record *rec,
                           const char *status, const psdrx_position *pos)
{
    return psdrx_format_result_ex(buf, buflen, rec, status, pos, 0);
}

size_t psdrx_format_result_ex(char *buf, size_t buflen, const psdrx_record *rec,
                              const char *status, const psdrx_position *pos, int with_meas)
{
    size_t sn;
    if (!buf || buflen == 0 || !status_plain(status, &sn))
        return 0;
    char tmp[PSDRX_REC_LINE_MAX];
    char *room = buflen >= PSDRX_REC_LINE_MAX ? buf : tmp, *p = put_head(room, rec);
    if (has_position(status, pos)) {
        LIT_NUM(p, ", \"x\": ", pos->x);
        LIT_NUM(p, ", \"y\": ", pos->y);
        LIT_NUM(p, ", \"z\": ", pos->z);
        LIT_NUM(p, ", \"theta_x\": ", pos->theta_x);
        LIT_NUM(p, ", \"theta_y\": ", pos->theta_y);
        LIT_NUM(p, ", \"impact\": [", pos->impact_x);
        LIT_NUM(p, ", ", pos->impact_y);
        if (with_meas) {
            LIT_NUM(p, "], \"meas\": [", pos->meas_x);
            LIT_NUM(p, ", ", pos->meas_y);
        }
        *p++ = ']';
    }
    if (is_ok(status))
        LIT(p, ", \"status\": \"ok\"}\n");
    else
        p = put_status_tail(p, status, sn);
    return finish(buf, buflen, room, p);
}

size_t psdrx_format_raw(char *buf, size_t buflen, const psdrx_record *rec, const char *status,
                        const double *v)
{
    size_t sn;
    if (!buf || buflen == 0 || !status_plain(status, &sn))
        return 0;
    char tmp[PSDRX_REC_LINE_MAX];
    char *room = buflen >= PSDRX_REC_LINE_MAX ? buf : tmp, *p = put_head(room, rec);
    if (v) {
        LIT(p, ", \"v\": [");
        for (int i = 0; i < PSDRX_NCH; i++) {
            if (i)
                LIT(p, ", ");
            p = put_num(p, v[i]);
        }
        *p++ = ']';
    }
    if (rec->has_dt) {
        LIT(p, ", \"dt\": ");
        p = put_num(p, rec->dt);
    }
    if (is_ok(status))
        LIT(p, "}\n");
    else
        p = put_status_tail(p, status, sn);
    return finish(buf, buflen, room, p);
}

size_t psdrx_format_csv_header(char *buf, size_t buflen, int raw)
{
    const char *h = raw ? "seq,set,t,wall,agent,status,v_x1,v_x2,v_y1,v_y2\n"
                        : "seq,set,t,wall,agent,status,x,y,z,theta_x,theta_y,impact_x,impact_y\n";
    size_t n = strlen(h);
    if (!buf || n + 1 > buflen)
        return 0;
    memcpy(buf, h, n + 1);
    return n;
}

static char *csv_num(char *p, double d, int have)
{
    if (have) {
        size_t n = psdrx_write_double(p, d);
        p += n;
    }
    *p++ = ',';
    return p;
}

size_t psdrx_format_csv(char *buf, size_t buflen, const psdrx_record *rec, const char *status,
                        const psdrx_position *pos, const double *v, int raw)
{
    size_t sn;
    if (!buf || buflen == 0 || !rec || !status_plain(status, &sn))
        return 0;
    char tmp[PSDRX_REC_LINE_MAX];
    char *room = buflen >= PSDRX_REC_LINE_MAX ? buf : tmp, *p = room;
    if (rec->has_seq)
        p += psdrx_write_uint(p, rec->seq);
    *p++ = ',';
    if (rec->has_set)
        p += psdrx_write_uint(p, rec->set);
    *p++ = ',';
    p = csv_num(p, rec->t, rec->has_t);
    p = csv_num(p, rec->wall, rec->has_wall);
    if (rec->has_agent)
        p += psdrx_write_int(p, rec->agent);
    *p++ = ',';
    memcpy(p, status, sn);
    p += sn;
    if (raw) {
        for (int i = 0; i < PSDRX_NCH; i++) {
            *p++ = ',';
            if (v)
                p += psdrx_write_double(p, v[i]);
        }
    } else {
        int hp = has_position(status, pos);
        const double f[7] = {hp ? pos->x : 0, hp ? pos->y : 0, hp ? pos->z : 0,
                             hp ? pos->theta_x : 0, hp ? pos->theta_y : 0,
                             hp ? pos->impact_x : 0, hp ? pos->impact_y : 0};
        for (int i = 0; i < 7; i++) {
            *p++ = ',';
            if (hp)
                p += psdrx_write_double(p, f[i]);
        }
    }
    *p++ = '\n';
    return finish(buf, buflen, room, p);
}
