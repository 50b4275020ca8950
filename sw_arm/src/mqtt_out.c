/* psdrx MQTT output: result sets and receiver status through libmosquitto (docs/site.md). */
#include "psdrx/mqtt_out.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

uint64_t psdrx_fnv1a64_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    uint64_t h = 1469598103934665603ull;
    int ch;
    while ((ch = getc(f)) != EOF) {
        h ^= (uint64_t)(unsigned char)ch;
        h *= 1099511628211ull;
    }
    fclose(f);
    return h;
}

#ifndef PSDRX_HAVE_MQTT

int psdrx_mqtt_available(void) { return 0; }

int psdrx_mqtt_open(const psdrx_mqtt_opts *opts, const psdrx_model *model,
                    const psdrx_run_config *run, psdrx_mqtt **out, char *err, size_t errlen)
{
    (void)opts;
    (void)model;
    (void)run;
    *out = NULL;
    snprintf(err, errlen, "this psdrx was built without MQTT (libmosquitto has no static "
                          "archive in Debian: make sw-arm-mqtt builds a dynamic ARM binary with it, docs/site.md)");
    return -1;
}

int psdrx_mqtt_add(psdrx_mqtt *m, double t, int agent, int has_agent, const char *line,
                   size_t len, const double *raw_v)
{
    (void)m, (void)t, (void)agent, (void)has_agent, (void)line, (void)len, (void)raw_v;
    return -1;
}

void psdrx_mqtt_status(psdrx_mqtt *m, unsigned long long sets_read,
                       unsigned long long positions, unsigned long long lost_sets,
                       unsigned long long restarts)
{
    (void)m, (void)sets_read, (void)positions, (void)lost_sets, (void)restarts;
}

void psdrx_mqtt_counters_get(const psdrx_mqtt *m, psdrx_mqtt_counters *c)
{
    (void)m;
    memset(c, 0, sizeof *c);
}

void psdrx_mqtt_close(psdrx_mqtt *m, psdrx_mqtt_counters *final)
{
    (void)m;
    if (final)
        memset(final, 0, sizeof *final);
}

#else

#include <mosquitto.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <time.h>
#include <unistd.h>

/* one set: up to PSDRX_MAX_AGENTS lines of <= 512 bytes plus the covariance and span (< 160) */
#define SET_BUF (PSDRX_MAX_AGENTS * 720 + 256)
#define STATUS_BUF 1024

typedef struct {
    double t;                 /* of the set's first line (tone bands may differ by their delay) */
    unsigned n, want;
    uint32_t have;            /* run.agent[] indices in the set */
    size_t len;            /* bytes of the positions array text */
    char text[SET_BUF];
} pending_set;

struct psdrx_mqtt {
    struct mosquitto *mosq;
    psdrx_model model;
    psdrx_run_config run;
    double sigma[PSDRX_NCH];
    int with_cov;
    double span[2];                         /* "span" of a tone / Gold entry [s], 0: none */
    char id[PSDRX_MQTT_MAX_ID + 1];
    char topic_pos[PSDRX_MQTT_MAX_ID + 32], topic_status[PSDRX_MQTT_MAX_ID + 32];
    unsigned session;
    unsigned long long msg;                 /* message counter of this session */
    pending_set set[2];                     /* [0] tone set, [1] Gold set */
    char out[SET_BUF + 256];
    /* status: built by the caller's thread, published by both threads */
    pthread_mutex_t mu;
    char status[STATUS_BUF];
    int status_len;
    uint64_t digest;
    uint32_t magic, version;
    struct timespec last_status;
    /* the network thread: connects (retrying with back-off until the first connection; after
     * that libmosquitto's loop reconnects by itself) and runs the loop */
    pthread_t thread;
    char host[256];
    int port, keepalive;
    atomic_int stop;
    /* shared with the network thread */
    atomic_int connected;
    atomic_ullong handed, written, dropped, connects, disconnects;
    atomic_ullong sets;                     /* position messages handed over */
    /* the library's last error line (TLS: OpenSSL's reason), for the one message per failed
     * connection streak; written by the log callback, read by the network thread */
    pthread_mutex_t logmu;
    char last_err[256];
    int reported;                           /* network thread only */
};

int psdrx_mqtt_available(void) { return 1; }

static int pct_decode(const char *s, size_t n, char *out, size_t outlen)
{
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        char ch = s[i];
        if (ch == '%') {
            unsigned v;
            if (i + 2 >= n || !isxdigit((unsigned char)s[i + 1]) ||
                !isxdigit((unsigned char)s[i + 2]) || sscanf(s + i + 1, "%2x", &v) != 1)
                return -1;
            ch = (char)v;
            i += 2;
        }
        if (k + 1 >= outlen)
            return -1;
        out[k++] = ch;
    }
    out[k] = '\0';
    return 0;
}

typedef struct {
    int tls;
    char user[128], pass[128], host[256];
    int port;
} url_parts;

static int parse_url(const char *url, url_parts *u, char *err, size_t errlen)
{
    memset(u, 0, sizeof *u);
    const char *p;
    if (strncmp(url, "mqtt://", 7) == 0) {
        p = url + 7;
    } else if (strncmp(url, "mqtts://", 8) == 0) {
        p = url + 8;
        u->tls = 1;
    } else {
        snprintf(err, errlen, "MQTT URL \"%s\": must start with mqtt:// or mqtts://", url);
        return -1;
    }
    const char *end = p + strcspn(p, "/?#");
    if (*end && strcmp(end, "/") != 0) {
        snprintf(err, errlen, "MQTT URL \"%s\": nothing may follow host:port but \"/\"", url);
        return -1;
    }
    const char *at = NULL;
    for (const char *q = p; q < end; q++)
        if (*q == '@')
            at = q;
    if (at) {
        const char *colon = memchr(p, ':', (size_t)(at - p));
        size_t ulen = colon ? (size_t)(colon - p) : (size_t)(at - p);
        if (pct_decode(p, ulen, u->user, sizeof u->user) ||
            (colon && pct_decode(colon + 1, (size_t)(at - colon - 1), u->pass, sizeof u->pass))) {
            snprintf(err, errlen, "MQTT URL \"%s\": bad or too long user:password", url);
            return -1;
        }
        p = at + 1;
    }
    const char *hend, *portp = NULL;
    if (*p == '[') {
        hend = memchr(p, ']', (size_t)(end - p));
        if (!hend) {
            snprintf(err, errlen, "MQTT URL \"%s\": unterminated [IPv6 address]", url);
            return -1;
        }
        memcpy(u->host, p + 1, (size_t)(hend - p - 1));
        u->host[hend - p - 1] = '\0';
        hend++;
        if (hend < end && *hend == ':')
            portp = hend + 1;
        else if (hend != end)
            goto bad_host;
    } else {
        hend = memchr(p, ':', (size_t)(end - p));
        if (!hend)
            hend = end;
        else
            portp = hend + 1;
        if ((size_t)(hend - p) >= sizeof u->host)
            goto bad_host;
        memcpy(u->host, p, (size_t)(hend - p));
        u->host[hend - p] = '\0';
    }
    if (!u->host[0])
        goto bad_host;
    u->port = u->tls ? 8883 : 1883;
    if (portp) {
        char *e;
        long v = strtol(portp, &e, 10);
        if (e != end || portp == end || v < 1 || v > 65535) {
            snprintf(err, errlen, "MQTT URL \"%s\": port must be 1 .. 65535", url);
            return -1;
        }
        u->port = (int)v;
    }
    return 0;
bad_host:
    snprintf(err, errlen, "MQTT URL \"%s\": missing or bad host", url);
    return -1;
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void publish_status_locked(psdrx_mqtt *m)
{
    /* counted with the sets: the library reports every publish it completes (QoS 0 and 1) */
    if (m->status_len > 0 &&
        mosquitto_publish(m->mosq, NULL, m->topic_status, m->status_len, m->status, 1, true) ==
            MOSQ_ERR_SUCCESS)
        atomic_fetch_add(&m->handed, 1);
}

static void build_status(psdrx_mqtt *m, const char *state, unsigned long long sets_read,
                         unsigned long long positions, unsigned long long lost,
                         unsigned long long restarts)
{
    struct timespec wall;
    clock_gettime(CLOCK_REALTIME, &wall);
    int k = snprintf(m->status, sizeof m->status,
                     "{\"receiver\": \"%s\", \"state\": \"%s\", \"session\": %u, "
                     "\"wall\": %.3f, \"config_digest\": \"%016llx\", "
                     "\"pl\": {\"magic\": \"0x%08x\", \"version\": \"0x%08x\"}, "
                     "\"counters\": {\"sets_read\": %llu, \"positions\": %llu, "
                     "\"lost_sets\": %llu, \"pl_restarts\": %llu, \"mqtt_sets_published\": %llu, "
                     "\"mqtt_sets_dropped\": %llu, \"mqtt_connects\": %llu}}",
                     m->id, state, m->session,
                     (double)wall.tv_sec + 1e-9 * (double)wall.tv_nsec,
                     (unsigned long long)m->digest, m->magic, m->version, sets_read, positions,
                     lost, restarts, (unsigned long long)atomic_load(&m->sets),
                     (unsigned long long)atomic_load(&m->dropped),
                     (unsigned long long)atomic_load(&m->connects));
    m->status_len = k > 0 && (size_t)k < sizeof m->status ? k : 0;
}

static void on_connect(struct mosquitto *mosq, void *obj, int rc)
{
    (void)mosq;
    psdrx_mqtt *m = obj;
    if (rc != 0) {
        fprintf(stderr, "psdrx run: MQTT broker refused the connection: %s\n",
                mosquitto_connack_string(rc));
        return;
    }
    /* QoS 0 sets queued before a lost connection were discarded by the library: they move
     * from published to dropped (so that published + dropped stays the sets handed in) */
    unsigned long long h = atomic_load(&m->handed), w = atomic_load(&m->written);
    if (h > w) {
        unsigned long long lost = h - w, s = atomic_load(&m->sets);
        atomic_fetch_add(&m->dropped, lost);
        atomic_fetch_sub(&m->sets, lost < s ? lost : s);
        atomic_store(&m->written, h);
    }
    atomic_fetch_add(&m->connects, 1);
    atomic_store(&m->connected, 1);
    m->reported = 0;
    pthread_mutex_lock(&m->mu);
    publish_status_locked(m);
    pthread_mutex_unlock(&m->mu);
}

static void on_disconnect(struct mosquitto *mosq, void *obj, int rc)
{
    (void)mosq;
    (void)rc;
    psdrx_mqtt *m = obj;
    if (atomic_exchange(&m->connected, 0))
        atomic_fetch_add(&m->disconnects, 1);
}

static void on_log(struct mosquitto *mosq, void *obj, int level, const char *str)
{
    (void)mosq;
    psdrx_mqtt *m = obj;
    if (!(level & MOSQ_LOG_ERR) || !str)
        return;
    pthread_mutex_lock(&m->logmu);
    snprintf(m->last_err, sizeof m->last_err, "%s", str);
    pthread_mutex_unlock(&m->logmu);
}

/* once per streak of failed connections (reset by a successful connect): what failed, with
 * the library's reason (a TLS certificate that does not verify against the CA file, ...) */
static void report_failure(psdrx_mqtt *m, int rc)
{
    if (m->reported)
        return;
    m->reported = 1;
    char why[256];
    pthread_mutex_lock(&m->logmu);
    snprintf(why, sizeof why, "%s", m->last_err);
    m->last_err[0] = '\0';
    pthread_mutex_unlock(&m->logmu);
    fprintf(stderr, "psdrx run: MQTT %s:%d: no connection: %s%s%s%s; sets are dropped, "
            "retrying with back-off\n", m->host, m->port, mosquitto_strerror(rc),
            why[0] ? " (" : "", why, why[0] ? ")" : "");
}

static void on_publish(struct mosquitto *mosq, void *obj, int mid)
{
    (void)mosq;
    (void)mid;
    psdrx_mqtt *m = obj;
    atomic_fetch_add(&m->written, 1);
}

static void sleep_unless_stopped(psdrx_mqtt *m, int seconds)
{
    for (int i = 0; i < 10 * seconds && !atomic_load(&m->stop); i++) {
        struct timespec ts = {0, 100000000L};
        nanosleep(&ts, NULL);
    }
}

/* The network thread: connect, run the loop in 100 ms slices, and after any failure or lost
 * connection wait 1, 2, 4 .. 30 s (reset by a successful connect) and connect again; stops
 * within a slice when asked. */
static void *net_thread(void *arg)
{
    psdrx_mqtt *m = arg;
    int backoff = 1, first = 1, have_socket = 0;
    while (!atomic_load(&m->stop)) {
        if (!have_socket) {
            /* non-blocking connect: completed (or failed) inside mosquitto_loop */
            int rc = first ? mosquitto_connect_async(m->mosq, m->host, m->port, m->keepalive)
                           : mosquitto_reconnect_async(m->mosq);
            if (rc != MOSQ_ERR_SUCCESS) {
                if (first && rc != MOSQ_ERR_ERRNO)
                    report_failure(m, rc);
                first = 0;
                sleep_unless_stopped(m, backoff);
                backoff = backoff < 16 ? 2 * backoff : 30;
                continue;
            }
            first = 0;
            have_socket = 1;
        }
        int rc = mosquitto_loop(m->mosq, 100, 1);
        if (atomic_load(&m->connected))
            backoff = 1;
        if (rc != MOSQ_ERR_SUCCESS) {
            have_socket = 0;
            if (!atomic_load(&m->connected))    /* an attempt that never got connected */
                report_failure(m, rc);
            on_disconnect(m->mosq, m, rc);
            sleep_unless_stopped(m, backoff);
            backoff = backoff < 16 ? 2 * backoff : 30;
        }
    }
    return NULL;
}

static int valid_id(const char *s)
{
    size_t n = strlen(s);
    if (n < 1 || n > PSDRX_MQTT_MAX_ID)
        return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '_' || c == '-' || c == '.'))
            return 0;
    }
    return 1;
}

int psdrx_mqtt_open(const psdrx_mqtt_opts *o, const psdrx_model *model,
                    const psdrx_run_config *run, psdrx_mqtt **out, char *err, size_t errlen)
{
    *out = NULL;
    url_parts u;
    if (!o->url || parse_url(o->url, &u, err, errlen))
        return -1;
    if (!o->receiver_id || !valid_id(o->receiver_id)) {
        snprintf(err, errlen, "MQTT receiver id \"%s\": needs 1 .. %d of [A-Za-z0-9_.-] "
                 "(--receiver-id or output.receiver_id)", o->receiver_id ? o->receiver_id : "",
                 PSDRX_MQTT_MAX_ID);
        return -1;
    }
    if (o->cafile && !u.tls) {
        snprintf(err, errlen, "MQTT: a CA file needs an mqtts:// URL");
        return -1;
    }
    if (o->cafile && access(o->cafile, R_OK) != 0) {
        snprintf(err, errlen, "MQTT CA file \"%s\" is not readable", o->cafile);
        return -1;
    }
    psdrx_mqtt *m = calloc(1, sizeof *m);
    if (!m) {
        snprintf(err, errlen, "MQTT: out of memory");
        return -1;
    }
    m->model = *model;
    m->run = *run;
    for (int k = 0; k < 2; k++)
        m->span[k] = isfinite(o->span_s[k]) && o->span_s[k] > 0 ? o->span_s[k] : 0.0;
    for (int c = 0; c < PSDRX_NCH; c++) {
        m->sigma[c] = o->amp_sigma[c];
        if (m->sigma[c] > 0)
            m->with_cov = 1;
    }
    snprintf(m->id, sizeof m->id, "%s", o->receiver_id);
    snprintf(m->topic_pos, sizeof m->topic_pos, "psdrx/%s/positions", m->id);
    snprintf(m->topic_status, sizeof m->topic_status, "psdrx/%s/status", m->id);
    struct timespec now;
    clock_gettime(CLOCK_REALTIME, &now);
    m->session = (unsigned)(now.tv_sec ^ (now.tv_nsec << 7) ^ ((long)getpid() << 16)) & 0x7fffffffu;
    m->digest = o->config_digest;
    m->magic = o->pl_magic;
    m->version = o->pl_version;
    for (unsigned i = 0; i < run->n_agents; i++)
        m->set[run->agent[i].kind ? 1 : 0].want++;
    pthread_mutex_init(&m->mu, NULL);
    pthread_mutex_init(&m->logmu, NULL);
    build_status(m, "online", 0, 0, 0, 0);

    mosquitto_lib_init();
    char cid[PSDRX_MQTT_MAX_ID + 32];
    snprintf(cid, sizeof cid, "psdrx-%s", m->id);
    m->mosq = mosquitto_new(cid, true, m);
    if (!m->mosq) {
        snprintf(err, errlen, "MQTT: cannot create the client");
        goto fail;
    }
    char will[256];
    int wl = snprintf(will, sizeof will,
                      "{\"receiver\": \"%s\", \"state\": \"offline\", \"session\": %u}", m->id,
                      m->session);
    const char *user = o->username ? o->username : (u.user[0] ? u.user : NULL);
    const char *pass = o->password ? o->password : (u.pass[0] ? u.pass : NULL);
    int rc;
    if ((rc = mosquitto_will_set(m->mosq, m->topic_status, wl, will, 1, true)) ||
        (user && (rc = mosquitto_username_pw_set(m->mosq, user, pass)))) {
        snprintf(err, errlen, "MQTT: %s", mosquitto_strerror(rc));
        goto fail;
    }
    if (u.tls) {
        rc = o->cafile ? mosquitto_tls_set(m->mosq, o->cafile, NULL, NULL, NULL, NULL)
                       : mosquitto_int_option(m->mosq, MOSQ_OPT_TLS_USE_OS_CERTS, 1);
        if (rc) {
            snprintf(err, errlen, "MQTT TLS: %s", mosquitto_strerror(rc));
            goto fail;
        }
    }
    mosquitto_connect_callback_set(m->mosq, on_connect);
    mosquitto_disconnect_callback_set(m->mosq, on_disconnect);
    mosquitto_publish_callback_set(m->mosq, on_publish);
    mosquitto_log_callback_set(m->mosq, on_log);
    mosquitto_int_option(m->mosq, MOSQ_OPT_TCP_NODELAY, 1);
    /* publish from this thread only queues; the network thread writes */
    mosquitto_threaded_set(m->mosq, true);
    snprintf(m->host, sizeof m->host, "%s", u.host);
    m->port = u.port;
    m->keepalive = o->keepalive_s > 0 ? o->keepalive_s : 10;
    /* the thread blocks every signal (it inherits this mask): SIGINT/SIGTERM must reach the
     * main thread, whose device wait they interrupt */
    sigset_t all, old;
    sigfillset(&all);
    pthread_sigmask(SIG_BLOCK, &all, &old);
    int prc = pthread_create(&m->thread, NULL, net_thread, m);
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    if (prc != 0) {
        snprintf(err, errlen, "MQTT: cannot start the network thread");
        goto fail;
    }
    /* before the first result set (not in the measurement loop): give the broker up to 1 s so
     * that a run does not start by dropping sets; a broker that is down costs this second */
    for (int i = 0; i < 100 && !atomic_load(&m->connected); i++) {
        struct timespec ts = {0, 10000000L};
        nanosleep(&ts, NULL);
    }
    m->last_status.tv_sec = 0;
    *out = m;
    return 0;
fail:
    if (m->mosq)
        mosquitto_destroy(m->mosq);
    pthread_mutex_destroy(&m->mu);
    pthread_mutex_destroy(&m->logmu);
    free(m);
    mosquitto_lib_cleanup();
    return -1;
}

/* first-order covariance of the receiver-frame position from independent amplitude noise:
 * C = sum_c sigma_c^2 J_c J_c^T, J_c = d(x,y,z)/dv_c by central differences of psdrx_solve */
static int position_cov(const psdrx_mqtt *m, const double *v, double cov[6])
{
    double s = fabs(v[0]) + fabs(v[1]) + fabs(v[2]) + fabs(v[3]);
    if (!(s > 0))
        return -1;
    memset(cov, 0, 6 * sizeof cov[0]);
    for (int c = 0; c < PSDRX_NCH; c++) {
        double h = 1e-6 * s, vp[PSDRX_NCH], vm[PSDRX_NCH];
        memcpy(vp, v, sizeof vp);
        memcpy(vm, v, sizeof vm);
        vp[c] += h;
        vm[c] -= h;
        psdrx_position pp, pm;
        if (psdrx_solve(&m->model, vp, &pp) != PSDRX_OK || psdrx_solve(&m->model, vm, &pm) != PSDRX_OK)
            return -1;
        double j[3] = {(pp.x - pm.x) / (2 * h), (pp.y - pm.y) / (2 * h), (pp.z - pm.z) / (2 * h)};
        double s2 = m->sigma[c] * m->sigma[c];
        cov[0] += s2 * j[0] * j[0];
        cov[1] += s2 * j[0] * j[1];
        cov[2] += s2 * j[0] * j[2];
        cov[3] += s2 * j[1] * j[1];
        cov[4] += s2 * j[1] * j[2];
        cov[5] += s2 * j[2] * j[2];
    }
    return 0;
}

static void flush_set(psdrx_mqtt *m, pending_set *p)
{
    if (p->n == 0)
        return;
    struct timespec wall;
    clock_gettime(CLOCK_REALTIME, &wall);
    int k = snprintf(m->out, sizeof m->out,
                     "{\"receiver\": \"%s\", \"session\": %u, \"msg\": %llu, \"t\": %.17g, "
                     "\"wall\": %.6f, \"positions\": [%.*s]}",
                     m->id, m->session, ++m->msg, p->t,
                     (double)wall.tv_sec + 1e-9 * (double)wall.tv_nsec, (int)p->len, p->text);
    p->n = 0;
    p->len = 0;
    p->have = 0;
    if (k <= 0 || (size_t)k >= sizeof m->out) {
        atomic_fetch_add(&m->dropped, 1);
        return;
    }
    unsigned long long h = atomic_load(&m->handed), w = atomic_load(&m->written);
    if (!atomic_load(&m->connected) || (h > w && h - w >= PSDRX_MQTT_MAX_QUEUED)) {
        atomic_fetch_add(&m->dropped, 1);
        return;
    }
    if (mosquitto_publish(m->mosq, NULL, m->topic_pos, k, m->out, 0, false) == MOSQ_ERR_SUCCESS) {
        atomic_fetch_add(&m->handed, 1);
        atomic_fetch_add(&m->sets, 1);
    } else
        atomic_fetch_add(&m->dropped, 1);
}

int psdrx_mqtt_add(psdrx_mqtt *m, double t, int agent, int has_agent, const char *line,
                   size_t len, const double *raw_v)
{
    while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == ' '))
        len--;
    int kind = 0;
    uint32_t bit = 0;
    if (has_agent) {
        for (unsigned i = 0; i < m->run.n_agents; i++)
            if (m->run.agent[i].id == agent) {
                kind = m->run.agent[i].kind ? 1 : 0;
                bit = 1u << i;
            }
    }
    pending_set lone = {0}, *p = has_agent ? &m->set[kind] : &lone;
    /* an agent already in the pending set starts the next set: the pending one (a line
     * missing) goes out as it is */
    if (p->n > 0 && (p->have & bit))
        flush_set(m, p);
    double cov[6];
    int obj = len > 1 && line[len - 1] == '}';
    int with_cov = m->with_cov && raw_v && obj && strstr(line, "\"x\"") &&
                   position_cov(m, raw_v, cov) == 0;
    char extra[160] = "";
    int e = 0;
    if (with_cov)
        e = snprintf(extra, sizeof extra, ", \"cov\": [%.6g, %.6g, %.6g, %.6g, %.6g, %.6g]", cov[0],
                     cov[1], cov[2], cov[3], cov[4], cov[5]);
    if (obj && has_agent && m->span[kind] > 0 && e >= 0 && (size_t)e < sizeof extra)
        snprintf(extra + e, sizeof extra - (size_t)e, ", \"span\": %.9g", m->span[kind]);
    size_t room = sizeof p->text - p->len;
    int k;
    if (extra[0])
        k = snprintf(p->text + p->len, room, "%s%.*s%s}", p->n ? ", " : "", (int)len - 1, line,
                     extra);
    else
        k = snprintf(p->text + p->len, room, "%s%.*s", p->n ? ", " : "", (int)len, line);
    if (k < 0 || (size_t)k >= room) {
        p->text[p->len] = '\0';
        atomic_fetch_add(&m->dropped, 1);
        return -1;
    }
    p->len += (size_t)k;
    if (p->n == 0)
        p->t = t;
    p->n++;
    p->have |= bit;
    if (!has_agent || p->n >= p->want)
        flush_set(m, p);
    return 0;
}

void psdrx_mqtt_status(psdrx_mqtt *m, unsigned long long sets_read,
                       unsigned long long positions, unsigned long long lost_sets,
                       unsigned long long restarts)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    if (m->last_status.tv_sec && now.tv_sec - m->last_status.tv_sec < 1)
        return;
    if (m->last_status.tv_sec && now.tv_sec - m->last_status.tv_sec == 1 &&
        now.tv_nsec < m->last_status.tv_nsec)
        return;
    m->last_status = now;
    pthread_mutex_lock(&m->mu);
    build_status(m, "online", sets_read, positions, lost_sets, restarts);
    if (atomic_load(&m->connected))
        publish_status_locked(m);
    pthread_mutex_unlock(&m->mu);
}

void psdrx_mqtt_counters_get(const psdrx_mqtt *m, psdrx_mqtt_counters *c)
{
    psdrx_mqtt *mm = (psdrx_mqtt *)m;
    c->sets_published = atomic_load(&mm->sets);
    c->sets_dropped = atomic_load(&mm->dropped);
    c->msgs_written = atomic_load(&mm->written);
    c->connects = atomic_load(&mm->connects);
    c->disconnects = atomic_load(&mm->disconnects);
}

void psdrx_mqtt_close(psdrx_mqtt *m, psdrx_mqtt_counters *final)
{
    if (final)
        memset(final, 0, sizeof *final);
    if (!m)
        return;
    for (int i = 0; i < 2; i++)
        flush_set(m, &m->set[i]);
    if (atomic_load(&m->connected)) {
        /* the offline status (retained, QoS 1), then give the thread up to 1 s to write out */
        char st[256];
        int k = snprintf(st, sizeof st,
                         "{\"receiver\": \"%s\", \"state\": \"offline\", \"session\": %u}", m->id,
                         m->session);
        if (mosquitto_publish(m->mosq, NULL, m->topic_status, k, st, 1, true) == MOSQ_ERR_SUCCESS)
            atomic_fetch_add(&m->handed, 1);
        double t0 = mono_s();
        while (mono_s() - t0 < 1.0 && atomic_load(&m->written) < atomic_load(&m->handed) &&
               atomic_load(&m->connected)) {
            struct timespec ts = {0, 2000000L};
            nanosleep(&ts, NULL);
        }
    }
    if (final)
        psdrx_mqtt_counters_get(m, final);
    atomic_store(&m->stop, 1);
    mosquitto_disconnect(m->mosq);
    pthread_join(m->thread, NULL);
    mosquitto_destroy(m->mosq);
    mosquitto_lib_cleanup();
    pthread_mutex_destroy(&m->mu);
    pthread_mutex_destroy(&m->logmu);
    free(m);
}

#endif
