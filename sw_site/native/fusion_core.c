/* The site fusion's hot path in C (docs/site.md): a positions message from its bytes to the
 * track update, the same arithmetic as the Python reference psdrx_site.fusion (each expression
 * evaluated in the reference's order, IEEE double, no contraction into fused multiply-adds), so
 * that both give bit-identical tracks and counters. Parsing: yyjson (strict JSON). Loaded by
 * psdrx_site.cfusion through ctypes; every entry point takes the object's mutex. Optionally the
 * object subscribes to psdrx/+/positions itself (fc_mqtt_start: libmosquitto's network thread
 * fuses each message as it arrives, no Python on the way). Allocation happens when the object is made, at an agent's first
 * position (its track) and in yyjson's reusable pool, never per position. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "yyjson.h"
#include <mosquitto.h>

#if defined(__FP_FAST_FMA) && !defined(PSDRX_FUSION_ALLOW_FMA)
#error "build with -ffp-contract=off: the results must equal the Python reference bit for bit"
#endif

enum { C_MESSAGES, C_POSITIONS, C_FUSED, C_MALFORMED, C_UNKNOWN, C_DUPLICATE, C_OUT_OF_ORDER,
       C_LATE, C_LATE_POSITIONS, C_GATED, C_RESTARTS, C_SESSIONS, C_OUTSIDE, C_STATUS, C_N };

#define TRAIL 600
#define ID_MAX 64
#define LAT_N 200000

typedef struct {
    char id[ID_MAX + 1];
    size_t id_len;
    double r[3][3], t[3];
    int has_session;
    int64_t session, msg;
    double tlast;            /* -inf until the first message of a session */
    int has_offset;
    double offset, last_arrival; /* last_arrival NaN before the first message */
    int64_t msgs, positions;
    int nfp;                 /* footprint vertices (0: none, every position counts) */
    double *fp;              /* x0, y0, x1, y1, ... world mm */
} rx_t;

typedef struct {
    int64_t agent;
    double x[4], P[4][4], ts, born, last_trail;
    int64_t n, gated_run;
    int trail_len, trail_head;  /* ring of (ts, x, y) */
    double trail[TRAIL][3];
    double *rx_seen;            /* per receiver, NaN: not seen by this track */
} track_t;

typedef struct {
    int nrx;
    rx_t *rx;
    double gate, late_s, q, lost_s, def_var;
    int64_t c[C_N];
    track_t **slot;             /* open addressing on agent */
    size_t cap, ntracks;
    yyjson_alc *alc;
    double *lat_arr, *lat_val;  /* ring: arrival (service clock), latency [s] */
    size_t lat_n, lat_head;
    pthread_mutex_t mu;
    struct mosquitto *mosq;     /* fc_mqtt_start */
    int mqtt_rc;                /* CONNACK of the last connect: -1 none yet, 0 accepted */
    int64_t mqtt_connects, mqtt_msgs, mqtt_subacks;
} fc;

/* the view of one track for Python (ctypes.Structure of the same layout) */
typedef struct {
    int64_t agent, n, gated_run;
    double x[4], P[16], ts, born, last_trail;
} fc_track_view;

typedef struct {
    int64_t has_session, session, msg, msgs, positions;
    double t, offset, last_arrival;  /* offset NaN before the first message */
} fc_rx_view;

fc *fc_new(int nrx, const double *poses, const char *const *ids, double gate, double late_s,
           double accel, double lost_s, double default_sigma)
{
    fc *f = calloc(1, sizeof *f);
    if (!f)
        return NULL;
    f->nrx = nrx;
    f->rx = calloc((size_t)(nrx > 0 ? nrx : 1), sizeof *f->rx);
    f->cap = 1024;
    f->slot = calloc(f->cap, sizeof *f->slot);
    f->alc = yyjson_alc_dyn_new();
    f->lat_arr = malloc(LAT_N * sizeof(double));
    f->lat_val = malloc(LAT_N * sizeof(double));
    if (!f->rx || !f->slot || !f->alc || !f->lat_arr || !f->lat_val)
        goto fail;
    for (int i = 0; i < nrx; i++) {
        rx_t *r = &f->rx[i];
        size_t n = strlen(ids[i]);
        if (n > ID_MAX)
            goto fail;
        memcpy(r->id, ids[i], n + 1);
        r->id_len = n;
        for (int j = 0; j < 9; j++)
            r->r[j / 3][j % 3] = poses[12 * i + j];
        for (int j = 0; j < 3; j++)
            r->t[j] = poses[12 * i + 9 + j];
        r->tlast = -INFINITY;
        r->last_arrival = NAN;
    }
    f->gate = gate;
    f->late_s = late_s;
    f->q = accel * accel;
    f->lost_s = lost_s;
    f->def_var = default_sigma * default_sigma;
    pthread_mutex_init(&f->mu, NULL);
    f->mqtt_rc = -1;
    return f;
fail:
    free(f->rx);
    free(f->slot);
    if (f->alc)
        yyjson_alc_dyn_free(f->alc);
    free(f->lat_arr);
    free(f->lat_val);
    free(f);
    return NULL;
}

void fc_mqtt_stop(fc *f);

void fc_free(fc *f)
{
    if (!f)
        return;
    fc_mqtt_stop(f);
    pthread_mutex_destroy(&f->mu);
    for (size_t i = 0; i < f->cap; i++)
        if (f->slot[i]) {
            free(f->slot[i]->rx_seen);
            free(f->slot[i]);
        }
    free(f->slot);
    for (int i = 0; i < f->nrx; i++)
        free(f->rx[i].fp);
    free(f->rx);
    yyjson_alc_dyn_free(f->alc);
    free(f->lat_arr);
    free(f->lat_val);
    free(f);
}

/* Receiver rx's footprint: n >= 3 vertices xy[2n] (world mm); its positions outside it are
 * counted (outside_footprint) and not fused. 0, or -1 (bad arguments, out of memory). */
int fc_set_footprint(fc *f, int rx, int n, const double *xy)
{
    if (rx < 0 || rx >= f->nrx || n < 3)
        return -1;
    double *p = malloc(2 * (size_t)n * sizeof *p);
    if (!p)
        return -1;
    memcpy(p, xy, 2 * (size_t)n * sizeof *p);
    pthread_mutex_lock(&f->mu);
    free(f->rx[rx].fp);
    f->rx[rx].fp = p;
    f->rx[rx].nfp = n;
    pthread_mutex_unlock(&f->mu);
    return 0;
}

/* site.in_polygon of the reference: even-odd crossings, the same expressions */
static int in_polygon(const double *p, int n, double x, double y)
{
    int inside = 0;
    for (int i = 0; i < n; i++) {
        int j = (i + 1) % n;
        double x1 = p[2 * i], y1 = p[2 * i + 1], x2 = p[2 * j], y2 = p[2 * j + 1];
        if ((y1 > y) != (y2 > y) && x < (x2 - x1) * (y - y1) / (y2 - y1) + x1)
            inside = !inside;
    }
    return inside;
}

static size_t hash64(int64_t a)
{
    uint64_t h = (uint64_t)a * 0x9E3779B97F4A7C15ull;
    return (size_t)(h ^ (h >> 29));
}

static track_t **find_slot(fc *f, int64_t agent)
{
    size_t m = f->cap - 1, i = hash64(agent) & m;
    while (f->slot[i] && f->slot[i]->agent != agent)
        i = (i + 1) & m;
    return &f->slot[i];
}

/* a new agent's track (allocated once per agent; -1 when out of memory) */
static track_t *new_track(fc *f, int64_t agent)
{
    if (2 * (f->ntracks + 1) > f->cap) {
        size_t ncap = 2 * f->cap;
        track_t **ns = calloc(ncap, sizeof *ns);
        if (!ns)
            return NULL;
        track_t **old = f->slot;
        size_t ocap = f->cap;
        f->slot = ns;
        f->cap = ncap;
        for (size_t i = 0; i < ocap; i++)
            if (old[i])
                *find_slot(f, old[i]->agent) = old[i];
        free(old);
    }
    track_t *t = calloc(1, sizeof *t);
    if (!t)
        return NULL;
    t->rx_seen = malloc((size_t)(f->nrx > 0 ? f->nrx : 1) * sizeof(double));
    if (!t->rx_seen) {
        free(t);
        return NULL;
    }
    t->agent = agent;
    *find_slot(f, agent) = t;
    f->ntracks++;
    return t;
}

static void trail_add(track_t *t, double ts, double x, double y)
{
    int k = (t->trail_head + t->trail_len) % TRAIL;
    if (t->trail_len == TRAIL) {
        k = t->trail_head;
        t->trail_head = (t->trail_head + 1) % TRAIL;
    } else
        t->trail_len++;
    t->trail[k][0] = ts;
    t->trail[k][1] = x;
    t->trail[k][2] = y;
}

/* Track.__init__ of the reference */
static void track_init(const fc *f, track_t *t, double ts, const double z[2], const double R[2][2])
{
    const double vs = 1500.0 * 1500.0;
    t->x[0] = z[0];
    t->x[1] = z[1];
    t->x[2] = 0.0;
    t->x[3] = 0.0;
    memset(t->P, 0, sizeof t->P);
    t->P[0][0] = R[0][0];
    t->P[0][1] = R[0][1];
    t->P[1][0] = R[1][0];
    t->P[1][1] = R[1][1];
    t->P[2][2] = vs;
    t->P[3][3] = vs;
    t->ts = ts;
    t->born = ts;
    t->n = 1;
    t->gated_run = 0;
    t->trail_len = t->trail_head = 0;
    trail_add(t, ts, z[0], z[1]);
    t->last_trail = ts;
    for (int i = 0; i < f->nrx; i++)
        t->rx_seen[i] = NAN;
}

static void track_predict(track_t *t, double dt, double q)
{
    if (dt <= 0)
        return;
    double *x = t->x, (*P)[4] = t->P, FP[4][4];
    x[0] += dt * x[2];
    x[1] += dt * x[3];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            FP[i][j] = i < 2 ? P[i][j] + dt * P[i + 2][j] : P[i][j];
    for (int i = 0; i < 4; i++) {
        FP[i][0] += dt * FP[i][2];
        FP[i][1] += dt * FP[i][3];
    }
    double q4 = q * pow(dt, 4.0) / 4.0, q3 = q * pow(dt, 3.0) / 2.0, q2 = q * dt * dt;
    FP[0][0] += q4;
    FP[1][1] += q4;
    FP[0][2] += q3;
    FP[2][0] += q3;
    FP[1][3] += q3;
    FP[3][1] += q3;
    FP[2][2] += q2;
    FP[3][3] += q2;
    memcpy(t->P, FP, sizeof FP);
    t->ts += dt;
}

/* 1: updated, 0: gated (state untouched) */
static int track_update(track_t *t, const double z[2], const double R[2][2], double d, double gate)
{
    double *x = t->x, (*P)[4] = t->P, PHt[4][2], K[4][2];
    for (int i = 0; i < 4; i++) {
        PHt[i][0] = P[i][0] + d * P[i][2];
        PHt[i][1] = P[i][1] + d * P[i][3];
    }
    double s00 = PHt[0][0] + d * PHt[2][0] + R[0][0];
    double s01 = PHt[0][1] + d * PHt[2][1] + R[0][1];
    double s11 = PHt[1][1] + d * PHt[3][1] + R[1][1];
    double det = s00 * s11 - s01 * s01;
    if (!(det > 0))
        return 0;
    double i00 = s11 / det, i01 = -s01 / det, i11 = s00 / det;
    double y0 = z[0] - (x[0] + d * x[2]);
    double y1 = z[1] - (x[1] + d * x[3]);
    double m2 = y0 * (i00 * y0 + i01 * y1) + y1 * (i01 * y0 + i11 * y1);
    if (m2 > gate)
        return 0;
    for (int i = 0; i < 4; i++) {
        K[i][0] = PHt[i][0] * i00 + PHt[i][1] * i01;
        K[i][1] = PHt[i][0] * i01 + PHt[i][1] * i11;
    }
    for (int i = 0; i < 4; i++)
        x[i] += K[i][0] * y0 + K[i][1] * y1;
    double NP[4][4];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            NP[i][j] = P[i][j] - (K[i][0] * PHt[j][0] + K[i][1] * PHt[j][1]);
    memcpy(t->P, NP, sizeof NP);
    return 1;
}

/* Fusion._update of the reference; -1 when a new track cannot be allocated */
/* ts: the time the position stands for, ts_msg: its message's (service clock) */
static int fuse(fc *f, int64_t agent, double ts, double ts_msg, const double z[2],
                const double R[2][2], int rx)
{
    track_t **sl = find_slot(f, agent), *tr = *sl;
    if (!tr || ts - tr->ts > f->lost_s) {
        if (tr)
            f->c[C_RESTARTS]++;
        else if (!(tr = new_track(f, agent)))
            return -1;
        track_init(f, tr, ts, z, R);
        tr->rx_seen[rx] = ts;
        f->c[C_FUSED]++;
        return 1;
    }
    if (ts_msg - tr->ts < -f->late_s) {
        f->c[C_LATE_POSITIONS]++;
        return 0;
    }
    double dt = ts - tr->ts, d;
    if (dt > 0) {
        track_predict(tr, dt, f->q);
        d = 0.0;
    } else
        d = dt;
    if (!track_update(tr, z, R, d, f->gate)) {
        f->c[C_GATED]++;
        tr->gated_run++;
        if (tr->gated_run >= 20) {
            f->c[C_RESTARTS]++;
            track_init(f, tr, ts, z, R);
            tr->rx_seen[rx] = ts;
            return 1;
        }
        return 0;
    }
    tr->gated_run = 0;
    tr->n++;
    tr->rx_seen[rx] = ts;
    f->c[C_FUSED]++;
    if (tr->ts - tr->last_trail >= 0.05) {
        trail_add(tr, tr->ts, tr->x[0], tr->x[1]);
        tr->last_trail = tr->ts;
    }
    return 1;
}

/* one pass over an object's members: the value of each wanted key (a repeated key: the last
 * one, as Python's json), NULL when absent */
static void members(yyjson_val *obj, const char *const *keys, int nkeys, yyjson_val **out)
{
    for (int i = 0; i < nkeys; i++)
        out[i] = NULL;
    yyjson_obj_iter it = yyjson_obj_iter_with(obj);
    yyjson_val *k;
    while ((k = yyjson_obj_iter_next(&it))) {
        const char *s = yyjson_get_str(k);
        size_t n = yyjson_get_len(k);
        for (int i = 0; i < nkeys; i++)
            if (keys[i][0] == s[0] && strlen(keys[i]) == n && memcmp(keys[i], s, n) == 0) {
                out[i] = yyjson_obj_iter_get_val(k);
                break;
            }
    }
}

static const char *const MSG_KEYS[] = {"receiver", "session", "msg", "t", "positions", "wall"};
enum { M_REC, M_SES, M_MSG, M_T, M_POS, M_WALL, M_N };
static const char *const POS_KEYS[] = {"status", "agent", "x", "y", "z", "cov", "span"};
enum { P_ST, P_AGENT, P_X, P_Y, P_Z, P_COV, P_SPAN, P_N };
#define MAX_SPAN_S 10.0 /* fusion.MAX_SPAN_S */

static int get_i64(yyjson_val *v, int64_t *out)
{
    if (yyjson_is_sint(v)) {
        *out = yyjson_get_sint(v);
        return 1;
    }
    if (yyjson_is_uint(v) && yyjson_get_uint(v) <= (uint64_t)INT64_MAX) {
        *out = (int64_t)yyjson_get_uint(v);
        return 1;
    }
    return 0;
}

/* a JSON number as the reference's float(): 1 when it is one and finite */
static int get_finite(yyjson_val *v, double *out)
{
    if (!yyjson_is_num(v))
        return 0;
    *out = yyjson_get_num(v);
    return isfinite(*out);
}

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Fusion.handle_positions of the reference: one message of receiver rx (index in site order,
 * -1: not in site.json) arrived at now (service clock, s); the number of positions fused,
 * -1 when out of memory. */
static int handle(fc *f, int rx, const char *buf, size_t len, double now)
{
    f->c[C_MESSAGES]++;
    if (rx < 0 || rx >= f->nrx) {
        f->c[C_UNKNOWN]++;
        return 0;
    }
    rx_t *rs = &f->rx[rx];
    yyjson_doc *doc = yyjson_read_opts((char *)buf, len, 0, f->alc, NULL);
    yyjson_val *root = doc ? yyjson_doc_get_root(doc) : NULL, *mv[M_N] = {NULL}, *pos;
    int64_t session, msgn;
    double t;
    if (yyjson_is_obj(root))
        members(root, MSG_KEYS, M_N, mv);
    pos = mv[M_POS];
    if (!yyjson_is_obj(root) || !mv[M_REC] || !mv[M_SES] || !mv[M_MSG] || !mv[M_T] || !pos ||
        !yyjson_equals_strn(mv[M_REC], rs->id, rs->id_len) || !get_i64(mv[M_SES], &session) ||
        !get_i64(mv[M_MSG], &msgn) || !get_finite(mv[M_T], &t) || !yyjson_is_arr(pos)) {
        f->c[C_MALFORMED]++;
        yyjson_doc_free(doc);
        return 0;
    }
    if (!rs->has_session || session != rs->session) {
        rs->has_session = 1;
        rs->session = session;
        rs->msg = msgn - 1;
        rs->tlast = -INFINITY;
        rs->has_offset = 0;
        f->c[C_SESSIONS]++;
    }
    if (msgn == rs->msg) {
        f->c[C_DUPLICATE]++;
        yyjson_doc_free(doc);
        return 0;
    }
    if (msgn < rs->msg || t <= rs->tlast) {
        f->c[C_OUT_OF_ORDER]++;
        yyjson_doc_free(doc);
        return 0;
    }
    double off = now - t;
    if (!rs->has_offset) {
        rs->offset = off;
        rs->has_offset = 1;
    } else {
        double a = rs->offset + 1e-3 * (now - rs->last_arrival);
        rs->offset = off < a ? off : a;
    }
    rs->last_arrival = now;
    if (off - rs->offset > f->late_s) {
        f->c[C_LATE]++;
        rs->msg = msgn;
        rs->tlast = t;
        yyjson_doc_free(doc);
        return 0;
    }
    rs->msg = msgn;
    rs->tlast = t;
    rs->msgs++;
    double ts = t + rs->offset;
    int fused = 0;
    size_t idx, max;
    yyjson_val *p;
    yyjson_arr_foreach(pos, idx, max, p) {
        if (!yyjson_is_obj(p)) {
            f->c[C_MALFORMED]++;
            continue;
        }
        yyjson_val *pv[P_N];
        members(p, POS_KEYS, P_N, pv);
        if (!yyjson_equals_str(pv[P_ST], "ok") && !yyjson_equals_str(pv[P_ST], "adc_saturated"))
            continue;
        yyjson_val *av = pv[P_AGENT], *cv = pv[P_COV];
        int64_t agent;
        double xyz[3], cov[6];
        int has_cov = cv && !yyjson_is_null(cv);
        int ok = av && get_i64(av, &agent) && get_finite(pv[P_X], &xyz[0]) &&
                 get_finite(pv[P_Y], &xyz[1]) && get_finite(pv[P_Z], &xyz[2]);
        if (ok && has_cov) {
            ok = yyjson_is_arr(cv) && yyjson_arr_size(cv) == 6;
            for (size_t k = 0; ok && k < 6; k++)
                ok = get_finite(yyjson_arr_get(cv, k), &cov[k]);
        }
        double span = 0.0;
        if (ok && pv[P_SPAN] && !yyjson_is_null(pv[P_SPAN]))
            ok = get_finite(pv[P_SPAN], &span) && span >= 0.0 && span <= MAX_SPAN_S;
        if (!ok) {
            f->c[C_MALFORMED]++;
            continue;
        }
        f->c[C_POSITIONS]++;
        rs->positions++;
        const double (*r)[3] = rs->r;
        double z[2] = {r[0][0] * xyz[0] + r[0][1] * xyz[1] + r[0][2] * xyz[2] + rs->t[0],
                       r[1][0] * xyz[0] + r[1][1] * xyz[1] + r[1][2] * xyz[2] + rs->t[1]};
        if (rs->nfp && !in_polygon(rs->fp, rs->nfp, z[0], z[1])) {
            f->c[C_OUTSIDE]++;
            continue;
        }
        double R[2][2] = {{f->def_var, 0.0}, {0.0, f->def_var}};
        if (has_cov) {
            double cxx = cov[0], cxy = cov[1], cxz = cov[2], cyy = cov[3], cyz = cov[4], czz = cov[5];
            double a0 = r[0][0], a1 = r[0][1], a2 = r[0][2], b0 = r[1][0], b1 = r[1][1], b2 = r[1][2];
            double u0 = cxx * a0 + cxy * a1 + cxz * a2;
            double u1 = cxy * a0 + cyy * a1 + cyz * a2;
            double u2 = cxz * a0 + cyz * a1 + czz * a2;
            double w0 = cxx * b0 + cxy * b1 + cxz * b2;
            double w1 = cxy * b0 + cyy * b1 + cyz * b2;
            double w2 = cxz * b0 + cyz * b1 + czz * b2;
            double xx = a0 * u0 + a1 * u1 + a2 * u2, xy = b0 * u0 + b1 * u1 + b2 * u2,
                   yy = b0 * w0 + b1 * w1 + b2 * w2;
            if (xx > 0 && yy > 0 && xx * yy - xy * xy > 0) {
                R[0][0] = xx;
                R[0][1] = R[1][0] = xy;
                R[1][1] = yy;
            }
        }
        int k = fuse(f, agent, ts - 0.5 * span, ts, z, R, rx);
        if (k < 0) {
            yyjson_doc_free(doc);
            return -1;
        }
        fused += k;
    }
    yyjson_val *wv = mv[M_WALL];
    if (yyjson_is_num(wv)) {
        size_t k = (f->lat_head + f->lat_n) % LAT_N;
        if (f->lat_n == LAT_N)
            f->lat_head = (f->lat_head + 1) % LAT_N;
        else
            f->lat_n++;
        f->lat_arr[k] = now;
        f->lat_val[k] = wall_now() - yyjson_get_num(wv);
    }
    yyjson_doc_free(doc);
    return fused;
}

int fc_handle(fc *f, int rx, const char *buf, size_t len, double now)
{
    pthread_mutex_lock(&f->mu);
    int k = handle(f, rx, buf, len, now);
    pthread_mutex_unlock(&f->mu);
    return k;
}

/* n messages: receiver indices rx[i], bytes buf[off[i] .. off[i+1]), arrivals now[i]; the
 * positions fused by each into fused[i] (may be NULL). Returns the total, -1 out of memory. */
int64_t fc_handle_batch(fc *f, int n, const int32_t *rx, const char *buf, const int64_t *off,
                        const double *now, int32_t *fused)
{
    int64_t tot = 0;
    pthread_mutex_lock(&f->mu);
    for (int i = 0; i < n; i++) {
        int k = handle(f, rx[i], buf + off[i], (size_t)(off[i + 1] - off[i]), now[i]);
        if (k < 0) {
            tot = -1;
            break;
        }
        if (fused)
            fused[i] = k;
        tot += k;
    }
    pthread_mutex_unlock(&f->mu);
    return tot;
}

void fc_counters(fc *f, int64_t *out)
{
    pthread_mutex_lock(&f->mu);
    memcpy(out, f->c, sizeof f->c);
    pthread_mutex_unlock(&f->mu);
}

int fc_ncounters(void) { return C_N; }

size_t fc_ntracks(fc *f)
{
    pthread_mutex_lock(&f->mu);
    size_t n = f->ntracks;
    pthread_mutex_unlock(&f->mu);
    return n;
}

/* up to max tracks (any order) */
size_t fc_tracks(fc *f, fc_track_view *out, size_t max)
{
    size_t k = 0;
    pthread_mutex_lock(&f->mu);
    for (size_t i = 0; i < f->cap && k < max; i++) {
        const track_t *t = f->slot[i];
        if (!t)
            continue;
        fc_track_view *v = &out[k++];
        v->agent = t->agent;
        v->n = t->n;
        v->gated_run = t->gated_run;
        memcpy(v->x, t->x, sizeof v->x);
        memcpy(v->P, t->P, sizeof v->P);
        v->ts = t->ts;
        v->born = t->born;
        v->last_trail = t->last_trail;
    }
    pthread_mutex_unlock(&f->mu);
    return k;
}

/* the trail of agent's track, oldest first, as (ts, x, y) triples; its length (-1: no track) */
int fc_trail(fc *f, int64_t agent, double *out, int max)
{
    pthread_mutex_lock(&f->mu);
    track_t *t = *find_slot(f, agent);
    int n = -1;
    if (t) {
        n = t->trail_len < max ? t->trail_len : max;
        int skip = t->trail_len - n;
        for (int i = 0; i < n; i++)
            memcpy(out + 3 * i, t->trail[(t->trail_head + skip + i) % TRAIL], 3 * sizeof(double));
    }
    pthread_mutex_unlock(&f->mu);
    return n;
}

/* per receiver, the service time agent's track last took one of its positions (NaN: never) */
int fc_rx_seen(fc *f, int64_t agent, double *out)
{
    pthread_mutex_lock(&f->mu);
    track_t *t = *find_slot(f, agent);
    if (t)
        memcpy(out, t->rx_seen, (size_t)f->nrx * sizeof(double));
    pthread_mutex_unlock(&f->mu);
    return t ? f->nrx : -1;
}

void fc_rx(fc *f, int i, fc_rx_view *v)
{
    pthread_mutex_lock(&f->mu);
    const rx_t *r = &f->rx[i];
    v->has_session = r->has_session;
    v->session = r->session;
    v->msg = r->msg;
    v->msgs = r->msgs;
    v->positions = r->positions;
    v->t = r->tlast;
    v->offset = r->has_offset ? r->offset : NAN;
    v->last_arrival = r->last_arrival;
    pthread_mutex_unlock(&f->mu);
}

/* the last up to max (arrival, latency) pairs, oldest first; how many */
size_t fc_latency(fc *f, double *arrival, double *latency, size_t max)
{
    pthread_mutex_lock(&f->mu);
    size_t n = f->lat_n < max ? f->lat_n : max, skip = f->lat_n - n;
    for (size_t i = 0; i < n; i++) {
        size_t k = (f->lat_head + skip + i) % LAT_N;
        if (arrival)
            arrival[i] = f->lat_arr[k];
        latency[i] = f->lat_val[k];
    }
    pthread_mutex_unlock(&f->mu);
    return n;
}

/* ---- the subscriber: libmosquitto's thread fuses psdrx/<id>/positions as they arrive ---- */

static double mono_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);    /* Python's time.monotonic() */
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void on_message(struct mosquitto *m, void *obj, const struct mosquitto_message *msg)
{
    (void)m;
    fc *f = obj;
    double now = mono_now();
    const char *tp = msg->topic;
    if (strncmp(tp, "psdrx/", 6) != 0)
        return;
    const char *id = tp + 6, *sl = strchr(id, '/');
    if (!sl || strcmp(sl, "/positions") != 0 || (sl - id == 4 && memcmp(id, "site", 4) == 0))
        return;
    size_t n = (size_t)(sl - id);
    int rx = -1;
    for (int i = 0; i < f->nrx; i++)
        if (f->rx[i].id_len == n && memcmp(f->rx[i].id, id, n) == 0) {
            rx = i;
            break;
        }
    pthread_mutex_lock(&f->mu);
    f->mqtt_msgs++;
    handle(f, rx, msg->payload ? msg->payload : "", (size_t)msg->payloadlen, now);
    pthread_mutex_unlock(&f->mu);
}

static void on_connect(struct mosquitto *m, void *obj, int rc)
{
    fc *f = obj;
    pthread_mutex_lock(&f->mu);
    f->mqtt_rc = rc;
    if (rc == 0)
        f->mqtt_connects++;
    pthread_mutex_unlock(&f->mu);
    if (rc == 0)
        mosquitto_subscribe(m, NULL, "psdrx/+/positions", 0);
}

static void on_subscribe(struct mosquitto *m, void *obj, int mid, int n, const int *qos)
{
    (void)m, (void)mid, (void)n, (void)qos;
    fc *f = obj;
    pthread_mutex_lock(&f->mu);
    f->mqtt_subacks++;
    pthread_mutex_unlock(&f->mu);
}

/* Subscribe to psdrx/+/positions on host:port (TLS when cafile is given) and fuse every
 * message in libmosquitto's own thread, reconnecting by itself (1 .. 30 s). 0, or a message
 * in err. */
int fc_mqtt_start(fc *f, const char *host, int port, const char *user, const char *pass,
                  const char *cafile, const char *client_id, char *err, size_t errlen)
{
    mosquitto_lib_init();
    f->mosq = mosquitto_new(client_id, true, f);
    int rc;
    if (!f->mosq) {
        snprintf(err, errlen, "cannot create the MQTT client");
        return -1;
    }
    if ((user && (rc = mosquitto_username_pw_set(f->mosq, user, pass))) ||
        (cafile && (rc = mosquitto_tls_set(f->mosq, cafile, NULL, NULL, NULL, NULL)))) {
        snprintf(err, errlen, "MQTT: %s", mosquitto_strerror(rc));
        goto fail;
    }
    /* the tracks go out as the sets come in: no Nagle delay on the service's own messages */
    mosquitto_int_option(f->mosq, MOSQ_OPT_TCP_NODELAY, 1);
    mosquitto_message_callback_set(f->mosq, on_message);
    mosquitto_connect_callback_set(f->mosq, on_connect);
    mosquitto_subscribe_callback_set(f->mosq, on_subscribe);
    mosquitto_reconnect_delay_set(f->mosq, 1, 30, true);
    if ((rc = mosquitto_connect_async(f->mosq, host, port, 10)) != MOSQ_ERR_SUCCESS &&
        rc != MOSQ_ERR_ERRNO) {
        snprintf(err, errlen, "MQTT %s:%d: %s", host, port, mosquitto_strerror(rc));
        goto fail;
    }
    if ((rc = mosquitto_loop_start(f->mosq)) != MOSQ_ERR_SUCCESS) {
        snprintf(err, errlen, "MQTT: %s", mosquitto_strerror(rc));
        goto fail;
    }
    return 0;
fail:
    mosquitto_destroy(f->mosq);
    f->mosq = NULL;
    return -1;
}

void fc_mqtt_stop(fc *f)
{
    if (!f->mosq)
        return;
    mosquitto_disconnect(f->mosq);
    mosquitto_loop_stop(f->mosq, true);
    mosquitto_destroy(f->mosq);
    f->mosq = NULL;
    mosquitto_lib_cleanup();
}

/* [CONNACK code of the last connect (-1: none yet), connects, messages received, subscriptions
 * acknowledged] */
void fc_mqtt_state(fc *f, int64_t *out)
{
    pthread_mutex_lock(&f->mu);
    out[0] = f->mqtt_rc;
    out[1] = f->mqtt_connects;
    out[2] = f->mqtt_msgs;
    out[3] = f->mqtt_subacks;
    pthread_mutex_unlock(&f->mu);
}
