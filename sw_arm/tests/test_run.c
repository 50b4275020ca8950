/* Test of the run loop against the in-process sock server: configuration writes, tone and
 * Gold snapshots -> positions (compared with the geometry that produced them), lost sets,
 * missed interrupts, and a replay of the recorded session giving identical output; the fault
 * statuses (docs/faults.md): no_signal against run.min_snr_db, adc_saturated from FLAGS by the
 * interval rule (tone and Gold), pl_restart after a PL reset (SCRATCH lost) and after SEQ
 * going backwards. */
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "test_util.h"

#include "psdrx/config.h"
#include "psdrx/motion.h"
#include "psdrx/run.h"
#include "psdrx_regs.h"
#include "sock_server.h"

#define NSETS 12

static const char *CFG =
    "{\"psd\": {\"lx_mm\": 9, \"ly_mm\": 9}, \"lens\": {\"f_mm\": 16, \"cx_mm\": 0, \"cy_mm\": "
    "0, \"k1\": 0, \"k2\": 0}, \"plane\": [0, 0, 1, -2000], \"electrical\": {\"gain\": [1, 1, 1, "
    "1], \"offset\": [0, 0, 0, 0]}, \"run\": {\"window_ms\": 10, \"hop_ms\": 2, \"agents\": "
    "[{\"id\": 11, \"band\": 0}, {\"id\": 12, \"band\": 2}, {\"id\": 21, \"gold_slot\": 1, "
    "\"gold_code\": 7}], \"gold_n\": 9, \"tone_coefs\": [[1, 2, 3], [4, 5, 6], [7, 8, 9], "
    "[10, 11, 12], [13, 14, 15]]}}";

typedef struct {
    double t, wall;
    unsigned long long set;
    int agent, last;
    char status[32];
    psdrx_position pos;
} line_t;

typedef struct {
    line_t l[256];
    unsigned n;
} sink_t;

static int sink(void *ctx, const psdrx_emit_line *e)
{
    if (!strcmp(e->status, "not_detected") || !strcmp(e->status, "pl_restart"))
        assert_null(e->v);
    else
        assert_non_null(e->v);
    sink_t *s = ctx;
    if (s->n < 256) {
        line_t *l = &s->l[s->n++];
        l->t = e->t;
        l->wall = e->wall;
        l->set = e->set;
        l->agent = e->agent;
        l->last = e->last;
        snprintf(l->status, sizeof l->status, "%s", e->status);
        if (!strcmp(e->status, "ok") || !strcmp(e->status, "adc_saturated"))
            l->pos = *e->pos;
    }
    return 0;
}

/* spot of agent a in set k [mm] */
static void spot(unsigned a, unsigned k, double *x, double *y)
{
    *x = -3.0 + 0.4 * k + a;
    *y = 2.5 - 0.3 * k - 0.5 * a;
}

typedef struct {
    sock_server *srv;
} pub_arg;

static void *publisher(void *arg)
{
    sock_server *s = ((pub_arg *)arg)->srv;
    for (unsigned k = 1; k <= NSETS; k++) {
        uint64_t ss[20] = {0};
        const uint64_t noise = 1000;
        for (unsigned a = 0; a < 2; a++) {
            double x, y, v[4];
            spot(a, k, &x, &y);
            test_split(x, y, 4.0e5, v);
            unsigned band = a ? 2 : 0;
            for (unsigned c = 0; c < 4; c++)
                ss[band * 4 + c] = (uint64_t)llround(v[c] * v[c]) + noise;
        }
        for (unsigned c = 0; c < 4; c++)
            ss[4 * 4 + c] = noise; /* noise band = band NBANDS = 4 */
        /* set 6 is never published (a lost set); before set 9 one interrupt is lost */
        if (k == 6)
            continue;
        if (k == 9) { /* an interrupt the client never sees: the count jumps by 2 */
            pthread_mutex_lock(&s->mu);
            s->irq_count++;
            pthread_mutex_unlock(&s->mu);
        }
        sock_server_publish_tone(s, k, ss, 20, 0);
        if (k % 4 == 0) {
            uint64_t mag[16] = {0};
            double x, y, v[4];
            spot(2, k, &x, &y);
            test_split(x, y, 7.0e8, v);
            for (unsigned c = 0; c < 4; c++)
                mag[4 + c] = (uint64_t)llround(v[c]);
            sock_server_publish_gold(s, k / 4, mag, 4, k == 8 ? 0u : 2u);
        }
    }
    return NULL;
}

static void check_lines(const sink_t *s)
{
    unsigned ntone = 0, ngold = 0;
    for (unsigned i = 0; i < s->n; i++) {
        const line_t *l = &s->l[i];
        if (l->agent == 21) {
            unsigned k = (unsigned)llround(l->t / (511 * 200 / 10e6)) * 4;
            if (k == 8) {
                assert_string_equal(l->status, "not_detected");
            } else {
                assert_string_equal(l->status, "ok");
                double x, y;
                spot(2, k, &x, &y);
                assert_true(fabs(l->pos.impact_x - x) < 1e-4 && fabs(l->pos.impact_y - y) < 1e-4);
            }
            ngold++;
            continue;
        }
        /* t is the end of the window: (SEQ + K - 1) hops of 2 ms, K = 10 ms / 2 ms */
        unsigned k = (unsigned)llround(l->t / 2e-3) - 4u;
        unsigned a = l->agent == 11 ? 0 : 1;
        assert_true(l->agent == 11 || l->agent == 12);
        assert_string_equal(l->status, "ok");
        double x, y;
        spot(a, k, &x, &y);
        /* integer rounding of the sums of squares: ~1e-6 relative */
        assert_true(fabs(l->pos.impact_x - x) < 1e-4 && fabs(l->pos.impact_y - y) < 1e-4);
        assert_true(fabs(l->pos.z - 2000.0) < 1e-9);
        assert_true(fabs(l->pos.x - 2000.0 * l->pos.impact_x / 16) < 1e-6);
        ntone++;
    }
    assert_int_equal(ntone, 2 * (NSETS - 1));
    assert_int_equal(ngold, 3);
}

/* A fake PL for one test: the in-process sock server in a fresh temporary folder, a device
 * opened on it (recording its register traffic to <dir>/trace.txt when `record`) and the
 * capabilities read from it. */
typedef struct {
    char dir[32], sock[64], spec[80], trace[64];
    sock_server *srv;
    psdrx_dev *d;
    psdrx_pl_caps caps;
} fake_pl;

static void fake_pl_open(fake_pl *f, sock_server *srv, int record)
{
    char err[640];
    snprintf(f->dir, sizeof f->dir, "/tmp/psdrx-run-XXXXXX");
    assert_non_null(mkdtemp(f->dir));
    snprintf(f->sock, sizeof f->sock, "%s/pl.sock", f->dir);
    snprintf(f->spec, sizeof f->spec, "sock:%s", f->sock);
    snprintf(f->trace, sizeof f->trace, "%s/trace.txt", f->dir);
    f->srv = srv;
    assert_int_equal(sock_server_start(srv, f->sock), 0);
    sock_server_set_caps(srv, 4, 1, 4, 3);
    psdrx_dev_opts o = {.record_path = f->trace};
    if (psdrx_dev_open(f->spec, record ? &o : NULL, &f->d, err, sizeof err))
        fail_msg("open %s: %s", f->spec, err);
    if (psdrx_pl_read_caps(f->d, &f->caps, err, sizeof err))
        fail_msg("capabilities: %s", err);
}

/* closes the device and stops the server (the folder stays, for a replay of its trace) */
static void fake_pl_stop(fake_pl *f)
{
    psdrx_dev_close(f->d);
    f->d = NULL;
    sock_server_stop(f->srv);
}

static void fake_pl_remove(fake_pl *f)
{
    char cmd[64];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", f->dir);
    assert_int_equal(system(cmd), 0);
}

static void test_run_sock_and_replay(void **state)
{
    (void)state;
    char rspec[160], err[640];
    psdrx_config cfg;
    assert_int_equal(psdrx_config_parse(CFG, "cfg", &cfg, err, sizeof err), 0);

    static sock_server srv;
    fake_pl f;
    fake_pl_open(&f, &srv, 1);
    snprintf(rspec, sizeof rspec, "replay:%s", f.trace);
    psdrx_dev *d = f.d;
    psdrx_pl_caps caps = f.caps;
    assert_true(caps.nbands == 4 && caps.noise_band == 1 && caps.nslots == 4);
    assert_int_equal(psdrx_pl_configure(d, &cfg, &caps, err, sizeof err), 0);
    /* configuration landed in the registers */
    assert_int_equal(srv.regs[PSDRX_TONE_WINDOW_OFFSET / 4], 5);     /* hops per window */
    assert_int_equal(srv.regs[PSDRX_TONE_HOP_OFFSET / 4], 20000 / 25); /* decimated samples */
    assert_int_equal(srv.regs[PSDRX_TONE_COEF_ADDR_OFFSET / 4], 4 * 3 + 2);
    assert_int_equal(srv.regs[PSDRX_TONE_COEF_DATA_OFFSET / 4], 15);
    assert_int_equal(srv.regs[PSDRX_GOLD_CODE_OFFSET(1) / 4], 7);
    assert_int_equal(srv.regs[PSDRX_GOLD_CFG_OFFSET / 4],
                     9u | (2u << PSDRX_GOLD_CFG_SLOT_EN_SHIFT) | (8u << PSDRX_GOLD_CFG_ACQ_SHIFT_SHIFT));
    assert_int_equal(srv.regs[PSDRX_IRQ_EN_OFFSET / 4], 3);
    assert_int_equal(srv.regs[PSDRX_CTRL_OFFSET / 4],
                     PSDRX_CTRL_TONE_EN_MASK | PSDRX_CTRL_GOLD_EN_MASK | PSDRX_CTRL_ADC_EN_MASK);

    pthread_t th;
    pub_arg pa = {&srv};
    pthread_create(&th, NULL, publisher, &pa);
    static sink_t live;
    memset(&live, 0, sizeof live);
    psdrx_run_stats st;
    /* tone sets 1..12 without 6 = 11, Gold sets 1..3 = 3 */
    psdrx_run_opts ro = {.max_snapshots = NSETS - 1 + 3, .timeout_ms = 3000};
    int rc = psdrx_run_loop(d, &cfg, &caps, &ro, sink, &live, &st, err, sizeof err);
    if (rc)
        fail_msg("run loop: %s", err);
    pthread_join(th, NULL);
    fake_pl_stop(&f);
    check_lines(&live);
    assert_int_equal(st.lost_sets, 1);
    assert_true(st.missed_irqs >= 1);

    /* replay: the same lines, bit for bit */
    assert_int_equal(psdrx_dev_open(rspec, NULL, &d, err, sizeof err), 0);
    assert_int_equal(psdrx_pl_read_caps(d, &caps, err, sizeof err), 0);
    assert_int_equal(psdrx_pl_configure(d, &cfg, &caps, err, sizeof err), 0);
    static sink_t rep;
    memset(&rep, 0, sizeof rep);
    ro.max_snapshots = 0; /* until the trace ends */
    rc = psdrx_run_loop(d, &cfg, &caps, &ro, sink, &rep, &st, err, sizeof err);
    if (rc)
        fail_msg("replay: %s", err);
    psdrx_dev_close(d);
    assert_int_equal(rep.n, live.n);
    for (unsigned i = 0; i < live.n; i++) {
        assert_true(rep.l[i].t == live.l[i].t && rep.l[i].agent == live.l[i].agent);
        assert_string_equal(rep.l[i].status, live.l[i].status);
        assert_memory_equal(&rep.l[i].pos, &live.l[i].pos, sizeof(psdrx_position));
    }
    /* a config the PL cannot do */
    assert_int_equal(sock_server_start(&srv, f.sock), 0);
    sock_server_set_caps(&srv, 2, 0, 1, 3);
    assert_int_equal(psdrx_dev_open(f.spec, NULL, &d, err, sizeof err), 0);
    assert_int_equal(psdrx_pl_read_caps(d, &caps, err, sizeof err), 0);
    assert_int_equal(psdrx_pl_configure(d, &cfg, &caps, err, sizeof err), PSDRX_DEV_E_ARG);
    assert_non_null(strstr(err, "band 2"));
    /* the PL rejects the coefficients: a clear configuration error */
    srv.reject_commit = 1;
    sock_server_set_caps(&srv, 4, 1, 1, 3);
    cfg.run.n_agents = 2;
    assert_int_equal(psdrx_pl_read_caps(d, &caps, err, sizeof err), 0);
    assert_int_equal(psdrx_pl_configure(d, &cfg, &caps, err, sizeof err), PSDRX_DEV_E_ARG);
    assert_non_null(strstr(err, "CFG_ERR"));
    assert_non_null(strstr(err, "TONE_FLAGS 0x00000001"));
    srv.reject_commit = 0;
    sock_server_set_caps(&srv, 2, 0, 1, 3);
    assert_int_equal(psdrx_pl_read_caps(d, &caps, err, sizeof err), 0);
    /* no interrupt: timeout is an error naming the cause */
    ro.max_snapshots = 1;
    ro.timeout_ms = 50;
    cfg.run.agent[1].band = 1;
    cfg.run.n_agents = 2;
    assert_int_equal(psdrx_run_loop(d, &cfg, &caps, &ro, sink, &rep, &st, err, sizeof err),
                     PSDRX_DEV_E_TIMEOUT);
    assert_non_null(strstr(err, "within 50 ms"));
    f.d = d;
    fake_pl_stop(&f);
    fake_pl_remove(&f);
}

/* ------------------------------------------------------------------ fault statuses */

static const char *CFG_TONE =
    "{\"psd\": {\"lx_mm\": 9, \"ly_mm\": 9}, \"lens\": {\"f_mm\": 16, \"cx_mm\": 0, \"cy_mm\": "
    "0, \"k1\": 0, \"k2\": 0}, \"plane\": [0, 0, 1, -2000], \"electrical\": {\"gain\": [1, 1, 1, "
    "1], \"offset\": [0, 0, 0, 0]}, \"run\": {\"window_ms\": 10, \"hop_ms\": 2, \"agents\": "
    "[{\"id\": 11, \"band\": 0}, {\"id\": 12, \"band\": 2}], \"tone_coefs\": [[1, 2, 3], [4, "
    "5, 6], [7, 8, 9], [10, 11, 12], [13, 14, 15]]}}";
static const char *CFG_GOLD =
    "{\"psd\": {\"lx_mm\": 9, \"ly_mm\": 9}, \"lens\": {\"f_mm\": 16, \"cx_mm\": 0, \"cy_mm\": "
    "0, \"k1\": 0, \"k2\": 0}, \"plane\": [0, 0, 1, -2000], \"electrical\": {\"gain\": [1, 1, 1, "
    "1], \"offset\": [0, 0, 0, 0]}, \"run\": {\"agents\": [{\"id\": 21, \"gold_slot\": 1, "
    "\"gold_code\": 7}], \"gold_n\": 9}}";

#define NOISE 1000.0

typedef struct {
    sock_server *srv;
    unsigned nsets;
    int mode; /* 0 tone faults, 1 Gold saturation, 2 PL reset, 3 SEQ backwards */
    uint32_t defaults[0x4000];
} fault_arg;

/* snr_db < 0: noise only in the band; else the agent's band power snr_db over its floor */
static void tone_set(sock_server *s, unsigned seq, unsigned k, double snr_db_a0)
{
    uint64_t ss[20] = {0};
    for (unsigned a = 0; a < 2; a++) {
        double x, y, v[4];
        spot(a, k, &x, &y);
        double amp = 4.0e5;
        if (a == 0 && snr_db_a0 > -900.0) {
            /* sum_c v_c^2 = 10^(snr/10) * 4 NOISE: amp^2 / 16 * sum of squared fractions */
            double fr[4], q = 0;
            test_split(x, y, 1.0, fr);
            for (unsigned c = 0; c < 4; c++)
                q += fr[c] * fr[c];
            amp = snr_db_a0 < 0 ? 0.0 : sqrt(pow(10.0, snr_db_a0 / 10.0) * 4 * NOISE / q);
        }
        test_split(x, y, amp, v);
        unsigned band = a ? 2 : 0;
        for (unsigned c = 0; c < 4; c++)
            ss[band * 4 + c] = (uint64_t)llround(v[c] * v[c] + NOISE);
    }
    for (unsigned c = 0; c < 4; c++)
        ss[4 * 4 + c] = (uint64_t)NOISE;
    sock_server_publish_tone(s, seq, ss, 20, 0);
}

static void gold_set(sock_server *s, unsigned g)
{
    uint64_t mag[16] = {0};
    double x, y, v[4];
    spot(2, g, &x, &y);
    test_split(x, y, 7.0e8, v);
    for (unsigned c = 0; c < 4; c++)
        mag[4 + c] = (uint64_t)llround(v[c]);
    sock_server_publish_gold(s, g, mag, 4, 2u);
}

static void set_adc_sat(sock_server *s)
{
    sock_server_wait_idle(s);
    pthread_mutex_lock(&s->mu);
    s->regs[PSDRX_FLAGS_OFFSET / 4] |= PSDRX_FLAGS_ADC_SAT_MASK;
    pthread_mutex_unlock(&s->mu);
}

static void *fault_publisher(void *arg)
{
    fault_arg *fa = arg;
    sock_server *s = fa->srv;
    if (fa->mode == 1) {
        for (unsigned g = 1; g <= fa->nsets; g++) {
            if (g == 4)
                set_adc_sat(s); /* saturated samples between the reads of periods 3 and 4 */
            gold_set(s, g);
        }
        return NULL;
    }
    if (fa->mode == 0) {
        for (unsigned k = 1; k <= fa->nsets; k++) {
            if (k == 6)
                set_adc_sat(s); /* saturated samples between the reads of sets 5 and 6 */
            double snr = -1000.0;          /* full signal */
            if (k == 3 || k == 4)
                snr = -1.0;                /* noise only */
            else if (k == 5)
                snr = 8.0;                 /* below min_snr_db = 10 */
            else if (k == 14)
                snr = 12.0;                /* above */
            tone_set(s, k, k, snr);
        }
        return NULL;
    }
    for (unsigned k = 1; k <= 6; k++)
        tone_set(s, k, k, -1000.0);
    sock_server_wait_idle(s);
    if (fa->mode == 3) { /* SEQ back to 1 with the configuration in place */
        tone_set(s, 1, 1, -1000.0);
        return NULL;
    }
    /* PL reset once the client waits for the next interrupt (it may still be reading set 6:
     * wait for its next WAIT_IRQ request), then every register back to its default, nothing
     * published, no interrupt */
    pthread_mutex_lock(&s->mu);
    unsigned w0 = s->n_waits;
    pthread_mutex_unlock(&s->mu);
    for (int i = 0; i < 3000; i++) {
        pthread_mutex_lock(&s->mu);
        unsigned w1 = s->n_waits;
        pthread_mutex_unlock(&s->mu);
        if (w1 != w0)
            break;
        usleep(1000);
    }
    pthread_mutex_lock(&s->mu);
    memcpy(s->regs, fa->defaults, sizeof s->regs);
    memset(s->pub, 0, sizeof s->pub);
    s->irq_level = 0;
    pthread_mutex_unlock(&s->mu);
    /* wait until the client reprogrammed the PL (the signature is its last write) */
    for (int i = 0; i < 5000; i++) {
        pthread_mutex_lock(&s->mu);
        int done = s->regs[PSDRX_SCRATCH_OFFSET / 4] == PSDRX_RUN_SIGNATURE;
        pthread_mutex_unlock(&s->mu);
        if (done)
            break;
        usleep(1000);
    }
    for (unsigned k = 1; k <= 6; k++)
        tone_set(s, k, 6 + k, -1000.0);
    return NULL;
}

/* Tone bands without their band-pass words (a reset PL has none) are a configuration error
 * before anything is written: the run would otherwise give no_signal on every line. */
static void test_run_missing_coefs(void **state)
{
    (void)state;
    static const char *base =
        "{\"psd\": {\"lx_mm\": 9, \"ly_mm\": 9}, \"lens\": {\"f_mm\": 16, \"cx_mm\": 0, "
        "\"cy_mm\": 0, \"k1\": 0, \"k2\": 0}, \"plane\": [0, 0, 1, -2000], \"electrical\": "
        "{\"gain\": [1, 1, 1, 1], \"offset\": [0, 0, 0, 0]}, \"run\": {%s\"agents\": [{\"id\": "
        "11, \"band\": 0}, {\"id\": 12, \"band\": 2}]}}";
    static const struct {
        const char *keys;
        int rc;
        const char *msg;
    } cases[] = {
        {"", PSDRX_RUN_E_CONFIG, "0 bands of band-pass coefficients, the tone agents and the "
                                 "noise reference need 5"},
        /* the agents' bands, but not the noise-reference band */
        {"\"tone_coefs\": [[1, 2, 3], [1, 2, 3], [1, 2, 3]], ", PSDRX_RUN_E_CONFIG,
         "3 bands of band-pass coefficients, the tone agents and the noise reference need 5"},
        {"\"noise_band\": false, \"tone_coefs\": [[1, 2, 3], [1, 2, 3]], ", PSDRX_RUN_E_CONFIG,
         "2 bands of band-pass coefficients, the tone agents need 3"},
        {"\"noise_band\": false, \"tone_coefs\": [[1, 2, 3], [1, 2, 3], [1, 2, 3]], ",
         PSDRX_DEV_OK, NULL},
    };
    char text[1024], err[640];
    static sock_server srv;
    fake_pl f;
    fake_pl_open(&f, &srv, 0);
    psdrx_dev *d = f.d;
    psdrx_pl_caps caps = f.caps;
    for (unsigned i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        snprintf(text, sizeof text, base, cases[i].keys);
        psdrx_config cfg;
        assert_int_equal(psdrx_config_parse(text, "cfg", &cfg, err, sizeof err), 0);
        srv.regs[PSDRX_CTRL_OFFSET / 4] = PSDRX_CTRL_GOLD_EN_MASK; /* sentinel */
        int rc = psdrx_pl_configure(d, &cfg, &caps, err, sizeof err);
        if (rc != cases[i].rc)
            fail_msg("case %u: rc %d (%s)", i, rc, err);
        if (cases[i].msg) {
            if (!strstr(err, cases[i].msg) || !strstr(err, "psdrx.design"))
                fail_msg("case %u: message %s", i, err);
            /* refused before the PL was touched */
            assert_int_equal(srv.regs[PSDRX_CTRL_OFFSET / 4], PSDRX_CTRL_GOLD_EN_MASK);
        } else {
            assert_int_equal(srv.regs[PSDRX_CTRL_OFFSET / 4],
                             PSDRX_CTRL_TONE_EN_MASK | PSDRX_CTRL_ADC_EN_MASK);
        }
    }
    /* a Gold-only run needs no tone coefficients */
    psdrx_config cfg;
    assert_int_equal(psdrx_config_parse(CFG_GOLD, "cfg", &cfg, err, sizeof err), 0);
    assert_int_equal(psdrx_pl_configure(d, &cfg, &caps, err, sizeof err), 0);
    fake_pl_stop(&f);
    fake_pl_remove(&f);
}

static int run_fault(const char *cfg_text, int mode, unsigned nsets, unsigned long long max_sets,
                     sink_t *out, psdrx_run_stats *st, sock_server *srv, char *err)
{
    psdrx_config cfg;
    assert_int_equal(psdrx_config_parse(cfg_text, "cfg", &cfg, err, 640), 0);
    fake_pl f;
    fake_pl_open(&f, srv, 0);
    static fault_arg fa;
    fa.srv = srv;
    fa.nsets = nsets;
    fa.mode = mode;
    memcpy(fa.defaults, srv->regs, sizeof fa.defaults);
    psdrx_dev *d = f.d;
    psdrx_pl_caps caps = f.caps;
    assert_int_equal(psdrx_pl_configure(d, &cfg, &caps, err, 640), 0);
    assert_int_equal(srv->regs[PSDRX_SCRATCH_OFFSET / 4], PSDRX_RUN_SIGNATURE);
    pthread_t th;
    pthread_create(&th, NULL, fault_publisher, &fa);
    memset(out, 0, sizeof *out);
    /* mode 2 (PL reset): a long timeout, the restart must be noticed between wait slices */
    psdrx_run_opts ro = {.max_snapshots = max_sets, .timeout_ms = mode == 2 ? 60000 : 300,
                         .configure = 1};
    int rc = psdrx_run_loop(d, &cfg, &caps, &ro, sink, out, st, err, 640);
    pthread_join(th, NULL);
    fake_pl_stop(&f);
    fake_pl_remove(&f);
    return rc;
}

/* run_fault that must succeed: its lines and statistics; the server stays readable */
static sock_server fault_srv;

static const sink_t *run_fault_ok(const char *cfg_text, int mode, unsigned nsets,
                                  unsigned long long max_sets, psdrx_run_stats *st)
{
    static sink_t out;
    char err[640];
    if (run_fault(cfg_text, mode, nsets, max_sets, &out, st, &fault_srv, err))
        fail_msg("run loop: %s", err);
    return &out;
}

static void check_pos(const line_t *l, unsigned a, unsigned k)
{
    double x, y;
    spot(a, k, &x, &y);
    assert_true(fabs(l->pos.impact_x - x) < 1e-3 && fabs(l->pos.impact_y - y) < 1e-3);
}

static void test_run_tone_faults(void **state)
{
    (void)state;
    psdrx_run_stats st;
    const unsigned N = 16;
    const sink_t *out = run_fault_ok(CFG_TONE, 0, N, N, &st);
    assert_int_equal(out->n, 2 * N);
    for (unsigned i = 0; i < out->n; i++) {
        const line_t *l = &out->l[i];
        unsigned k = (unsigned)llround(l->t / 2e-3) - 4u; /* t = (SEQ + 4) * 2 ms */
        /* FLAGS read at set 6 saw ADC_SAT; the read before it (at set 5) came after set 4
         * (t = 16 ms) and the read itself before set 7 (t = 22 ms, + 0.1 ms margin): every
         * window (t - 10 ms, t] meeting (16, 22.1] ms from set 6 on: sets 6 .. 12 */
        int sat = k >= 6 && k <= 12;
        const char *want = sat ? "adc_saturated" : "ok";
        if (l->agent == 11 && (k == 3 || k == 4 || k == 5))
            want = "no_signal";
        if (strcmp(l->status, want) != 0)
            fail_msg("set %u agent %d: status %s, expected %s", k, l->agent, l->status, want);
        if (strcmp(want, "no_signal") != 0)
            check_pos(l, l->agent == 11 ? 0 : 1, k);
    }
    assert_int_equal(st.no_signal, 3);
    assert_int_equal(st.saturated, 14);
    assert_true(st.flags_seen & PSDRX_FLAGS_ADC_SAT_MASK);
    assert_int_equal(st.restarts, 0);
}

/* CFG_TONE with run keys (JSON text ending in ", ") put in front of "window_ms" */
static void tone_cfg_with(char *buf, size_t size, const char *keys)
{
    const char *p = strstr(CFG_TONE, "\"window_ms\"");
    snprintf(buf, size, "%.*s%s%s", (int)(p - CFG_TONE), CFG_TONE, keys, p);
}

static void test_run_min_snr_db(void **state)
{
    (void)state;
    /* the threshold is the config's: at 5 dB set 5 (8 dB over the floor) is measured */
    char cfg[2048], err[640];
    tone_cfg_with(cfg, sizeof cfg, "\"min_snr_db\": 5, ");
    psdrx_run_stats st;
    const sink_t *out = run_fault_ok(cfg, 0, 16, 16, &st);
    for (unsigned i = 0; i < out->n; i++) {
        const line_t *l = &out->l[i];
        unsigned k = (unsigned)llround(l->t / 2e-3) - 4u;
        if (l->agent == 11 && k == 5)
            assert_string_equal(l->status, "ok");
    }
    assert_int_equal(st.no_signal, 2);
    /* out of range: a clear configuration error */
    psdrx_config c;
    tone_cfg_with(cfg, sizeof cfg, "\"min_snr_db\": 100, ");
    assert_int_not_equal(psdrx_config_parse(cfg, "cfg", &c, err, sizeof err), 0);
    assert_non_null(strstr(err, "run.min_snr_db"));
}

static void test_run_tone_delay(void **state)
{
    (void)state;
    /* run.tone_delay per band: band 0 (agent 11) 0.3 ms, band 2 (agent 12) 2.5 ms; the lines
     * of a set share one t, its window end minus the mean delay (1.4 ms), exactly, and one set
     * number; a clipped sample during an agent's delay after its window input still marks
     * the set (agent 12: one set more than 11) */
    char cfg[2048], err[640];
    tone_cfg_with(cfg, sizeof cfg, "\"tone_delay\": [3000, 0, 25000], ");
    psdrx_run_stats st;
    const unsigned N = 16;
    const sink_t *out = run_fault_ok(cfg, 0, N, N, &st);
    assert_int_equal(out->n, 2 * N);
    unsigned sat11 = 0, sat12 = 0;
    struct timespec now;
    clock_gettime(CLOCK_REALTIME, &now);
    for (unsigned i = 0; i < out->n; i++) {
        const line_t *l = &out->l[i];
        double d = l->agent == 11 ? 3000.0 : 25000.0;
        unsigned k = (unsigned)llround((l->t + 14000.0 / 1e7) / 2e-3) - 4u;
        double end_n = (double)(k + 4u) * 20000.0;
        assert_true(l->t == (end_n - 14000.0) / 1e7);
        /* set numbers 1, 2, ...; both lines of a set: same set, t and wall; the second last */
        assert_int_equal(l->set, i / 2 + 1);
        assert_int_equal(l->last, i % 2);
        if (i % 2)
            assert_true(l->t == out->l[i - 1].t && l->wall == out->l[i - 1].wall);
        assert_true(fabs(l->wall - ((double)now.tv_sec + 1e-9 * now.tv_nsec)) < 60.0);
        if (!strcmp(l->status, "adc_saturated")) {
            /* FLAGS saw the clip in (16, 22.1] ms (test_run_tone_faults): windows
             * (t_agent - 10 ms, t_end] meeting it */
            double t_end = end_n / 1e7, ta = (end_n - d) / 1e7;
            assert_true(ta - 0.010 < 0.0221 && t_end > 0.016);
            if (l->agent == 11)
                sat11++;
            else
                sat12++;
        }
    }
    assert_int_equal(sat11, 7);          /* sets 6 .. 12 */
    assert_int_equal(sat12, 8);          /* sets 6 .. 13 */
    /* malformed: a clear configuration error */
    psdrx_config c;
    const char *bad[] = {"\"tone_delay\": [3000, -1], ", "\"tone_delay\": [1.5], ",
                         "\"tone_delay\": [2000000], "};
    for (unsigned i = 0; i < 3; i++) {
        tone_cfg_with(cfg, sizeof cfg, bad[i]);
        assert_int_not_equal(psdrx_config_parse(cfg, "cfg", &c, err, sizeof err), 0);
        assert_non_null(strstr(err, "run.tone_delay"));
    }
}

static void test_run_gold_saturation(void **state)
{
    (void)state;
    psdrx_run_stats st;
    const sink_t *out = run_fault_ok(CFG_GOLD, 1, 8, 8, &st);
    assert_int_equal(out->n, 8);
    const double P = 511 * 200 / 10e6;
    for (unsigned i = 0; i < out->n; i++) {
        const line_t *l = &out->l[i];
        unsigned g = (unsigned)llround(l->t / P);
        /* the read at period 4 saw ADC_SAT, the read before came after period 2 (20.44 ms),
         * the read itself before period 5 (51.1 ms + 0.1 ms): periods 4, 5 and 6 */
        const char *want = g >= 4 && g <= 6 ? "adc_saturated" : "ok";
        if (strcmp(l->status, want) != 0)
            fail_msg("period %u: status %s, expected %s", g, l->status, want);
        check_pos(l, 2, g);
    }
    assert_int_equal(st.saturated, 3);
}

static void test_run_pl_restart(void **state)
{
    (void)state;
    psdrx_run_stats st;
    const sink_t *out = run_fault_ok(CFG_TONE, 2, 6, 12, &st);
    assert_int_equal(st.restarts, 1);
    /* with a 60 s timeout the reset PL (no interrupts) was noticed within a wait slice:
     * four 2 ms hops, never a wait of the whole timeout */
    assert_true(fault_srv.max_wait_ms <= 8);
    assert_int_equal(out->n, 2 * 12 + 1);
    /* 6 sets, the restart line at the end of the last window read (t = (6 + 4) * 2 ms), then
     * the sets of the new enable on the new epoch */
    const line_t *r = &out->l[12];
    assert_string_equal(r->status, "pl_restart");
    assert_int_equal(r->agent, PSDRX_RUN_NO_AGENT);
    assert_true(fabs(r->t - 0.020) < 1e-12);
    for (unsigned i = 0; i < out->n; i++) {
        if (i == 12)
            continue;
        const line_t *l = &out->l[i];
        unsigned seq = i < 12 ? i / 2 + 1 : (i - 13) / 2 + 1;
        double t = (i < 12 ? 0.0 : 0.020) + (seq + 4) * 2e-3;
        assert_true(fabs(l->t - t) < 1e-12);
        assert_string_equal(l->status, "ok");
        check_pos(l, l->agent == 11 ? 0 : 1, i < 12 ? seq : seq + 6);
    }
    assert_int_equal(st.lost_sets, 0);
    /* the configuration is back in the registers */
    assert_int_equal(fault_srv.regs[PSDRX_TONE_WINDOW_OFFSET / 4], 5);
    assert_int_equal(fault_srv.regs[PSDRX_IRQ_EN_OFFSET / 4], PSDRX_IRQ_EN_TONE_MASK);
    assert_int_equal(fault_srv.regs[PSDRX_CTRL_OFFSET / 4],
                     PSDRX_CTRL_TONE_EN_MASK | PSDRX_CTRL_ADC_EN_MASK);
}

static void test_run_seq_backwards(void **state)
{
    (void)state;
    static sock_server srv;
    static sink_t out;
    psdrx_run_stats st;
    char err[640];
    /* SEQ 1 after 6: a restart; after the reprogramming nothing comes: a timeout error, as
     * without a fault (the configuration is in place) */
    int rc = run_fault(CFG_TONE, 3, 6, 0, &out, &st, &srv, err);
    assert_int_equal(rc, PSDRX_DEV_E_TIMEOUT);
    assert_non_null(strstr(err, "within 300 ms"));
    assert_int_equal(st.restarts, 1);
    assert_int_equal(out.n, 2 * 6 + 1);
    assert_string_equal(out.l[12].status, "pl_restart");
}

/* livelock bounds against hostile servers: interrupts that bring nothing new (IRQ_STATUS and
 * SEQ unchanged) and a SCRATCH that always reads 0 (a restart storm) end the run with
 * PSDRX_DEV_E_STUCK and a message, instead of spinning or restarting forever */
static void test_run_livelocks(void **state)
{
    (void)state;
    static sock_server srv;
    static sink_t out;
    for (int mode = 0; mode < 2; mode++) {
        char err[640];
        psdrx_config cfg;
        assert_int_equal(psdrx_config_parse(CFG_TONE, "cfg", &cfg, err, sizeof err), 0);
        fake_pl f;
        fake_pl_open(&f, &srv, 0);
        assert_int_equal(psdrx_pl_configure(f.d, &cfg, &f.caps, err, sizeof err), 0);
        pthread_mutex_lock(&srv.mu);
        srv.hostile = mode ? SOCK_HOSTILE_SCRATCH0 : SOCK_HOSTILE_EMPTY_IRQ;
        pthread_mutex_unlock(&srv.mu);
        memset(&out, 0, sizeof out);
        psdrx_run_opts ro = {.max_snapshots = 1, .timeout_ms = 300, .configure = 1};
        psdrx_run_stats st;
        int rc = psdrx_run_loop(f.d, &cfg, &f.caps, &ro, sink, &out, &st, err, sizeof err);
        fake_pl_stop(&f);
        fake_pl_remove(&f);
        assert_int_equal(rc, PSDRX_DEV_E_STUCK);
        assert_int_equal(st.snapshots, 0);
        if (mode == 0) {
            assert_non_null(strstr(err, "1000 interrupts in a row without a new result set"));
            assert_int_equal(st.spurious, PSDRX_RUN_MAX_EMPTY_IRQS);
            assert_int_equal(out.n, 0);
        } else {
            assert_non_null(strstr(err, "lost its configuration 9 times in a row"));
            assert_int_equal(st.restarts, PSDRX_RUN_MAX_RESTARTS);
            assert_int_equal(out.n, PSDRX_RUN_MAX_RESTARTS);
            for (unsigned i = 0; i < out.n; i++)
                assert_string_equal(out.l[i].status, "pl_restart");
        }
    }
}

/* psdrx_tone_unmix: without run.tone_leak it is the plain floor subtraction, bit for bit;
 * with it U inverts the leakage model; wrong band counts and a matrix far from the identity
 * are configuration errors */
static void test_tone_unmix(void **state)
{
    (void)state;
    psdrx_run_config r;
    memset(&r, 0, sizeof r);
    const double k[4] = {1.22, 1.158, 1.083, 0.909};
    for (unsigned b = 0; b < 4; b++)
        r.noise_k[b] = k[b];
    double u[PSDRX_MAX_BANDS + 1][PSDRX_MAX_BANDS + 1];
    unsigned n = 0;
    char err[256];
    assert_int_equal(psdrx_tone_unmix(&r, 4, 1, u, &n, err, sizeof err), 0);
    assert_int_equal(n, 5);
    for (unsigned i = 0; i < 5; i++)
        for (unsigned j = 0; j < 5; j++) {
            double want = i == j ? 1.0 : (j == 4 && i < 4 ? -k[i] : 0.0);
            if (u[i][j] != want)
                fail_msg("no leak: u[%u][%u] = %.17g, want %.17g", i, j, u[i][j], want);
        }
    assert_int_equal(psdrx_tone_unmix(&r, 4, 0, u, &n, err, sizeof err), 0);
    assert_int_equal(n, 4);
    /* with leakage: U . M = I to rounding */
    const double leak[5][4] = {{1, 9.7e-5, 5.7e-6, 3e-7},
                               {9.8e-5, 1, 9.8e-5, 1.1e-6},
                               {5.8e-6, 9.9e-5, 1, 6e-6},
                               {3.1e-7, 1.1e-6, 6e-6, 1},
                               {1.1e-6, 5.9e-6, 9.9e-5, 9.9e-5}};
    r.n_leak_bands = 4;
    for (unsigned i = 0; i < 5; i++)
        for (unsigned j = 0; j < 4; j++)
            r.tone_leak[i][j] = leak[i][j];
    assert_int_equal(psdrx_tone_unmix(&r, 4, 1, u, &n, err, sizeof err), 0);
    double m[5][5];
    for (unsigned i = 0; i < 5; i++) {
        for (unsigned j = 0; j < 4; j++)
            m[i][j] = leak[i][j];
        m[i][4] = i < 4 ? k[i] : 1.0;
    }
    for (unsigned i = 0; i < 5; i++)
        for (unsigned j = 0; j < 5; j++) {
            double acc = 0.0;
            for (unsigned q = 0; q < 5; q++)
                acc += u[i][q] * m[q][j];
            if (fabs(acc - (i == j ? 1.0 : 0.0)) > 1e-15)
                fail_msg("U M [%u][%u] = %.17g", i, j, acc);
        }
    assert_int_equal(psdrx_tone_unmix(&r, 3, 1, u, &n, err, sizeof err), PSDRX_RUN_E_CONFIG);
    assert_non_null(strstr(err, "run.tone_leak is for 4 tone bands, the PL has 3"));
    /* a floor factor that makes the reference band's pivot 1 - sum_b leak[4][b] k_b vanish */
    r.noise_k[2] = 100.0;
    r.tone_leak[4][2] = 0.01;
    assert_int_equal(psdrx_tone_unmix(&r, 4, 1, u, &n, err, sizeof err), PSDRX_RUN_E_CONFIG);
    assert_non_null(strstr(err, "cannot be unmixed"));
    assert_int_equal(psdrx_tone_unmix(&r, 4, 0, u, &n, err, sizeof err), 0); /* no noise band */
}

/* psdrx_gold_dt: the centroid of the chip weights from the channel sums of the period and of
 * its first half; psdrx_motion_correct: the position moved back by dt along the previous
 * period's velocity */
/* Tone bands beside Gold agents: only bands on the carrier's harmonics pass (words of
 * python -m psdrx.design: 40 and 70 kHz of the product's bank, 100 and 150 kHz) */
static void test_gold_tone_overlap(void **state)
{
    (void)state;
    static const unsigned w40[8] = {52869, 37508, 1351, 456, 52005, 38660, 899, 259412};
    static const unsigned w70[8] = {30069, 57419, 1225, 757, 28783, 58066, 1507, 259697};
    static const unsigned w100[8] = {720, 64808, 1024, 1024, 261424, 64808, 2025, 260119};
    static const unsigned w150[8] = {216827, 46324, 564, 1351, 215797, 45317, 2591, 261047};
    psdrx_pl_caps caps = {.nch = 4, .nbands = 1, .nslots = 4, .adc_bits = 12,
                          .coefs_per_band = 8, .decim = 25, .noise_band = 1, .gold_sph = 100,
                          .coef_bits = 18};
    psdrx_run_config r;
    memset(&r, 0, sizeof r);
    r.n_agents = 2;
    r.agent[0].kind = 0;
    r.agent[0].band = 0;
    r.agent[1].kind = 1;
    r.noise_band = 1;
    r.n_coef_bands = 2;
    r.n_coefs = 8;
    memcpy(r.coefs[0], w100, sizeof w100);
    memcpy(r.coefs[1], w150, sizeof w150);
    char msg[1024];
    assert_true(fabs(psdrx_band_centre_hz(&r, 0, &caps) - 100e3) < 50.0);
    assert_true(fabs(psdrx_band_centre_hz(&r, 1, &caps) - 150e3) < 50.0);
    assert_true(isnan(psdrx_band_centre_hz(&r, 2, &caps)));
    assert_int_equal(psdrx_gold_tone_overlap(&r, &caps, msg, sizeof msg), 0);
    assert_string_equal(msg, "");
    memcpy(r.coefs[0], w40, sizeof w40);
    assert_true(fabs(psdrx_band_centre_hz(&r, 0, &caps) - 40e3) < 50.0);
    assert_int_equal(psdrx_gold_tone_overlap(&r, &caps, msg, sizeof msg), 1);
    assert_non_null(strstr(msg, "tone band 0 (40.0 kHz): inside the 50.0 kHz Gold carrier"));
    assert_non_null(strstr(msg, "harmonics below 200.0 kHz: 100.0 kHz 150.0 kHz"));
    memcpy(r.coefs[1], w70, sizeof w70);
    assert_int_equal(psdrx_gold_tone_overlap(&r, &caps, msg, sizeof msg), 2);
    assert_non_null(strstr(msg, "noise reference band 1 (70.0 kHz)"));
    r.noise_band = 0; /* the reference unused: only the tone band */
    assert_int_equal(psdrx_gold_tone_overlap(&r, &caps, msg, sizeof msg), 1);
    r.agent[1].kind = 0; /* tone agents only: nothing to check */
    assert_int_equal(psdrx_gold_tone_overlap(&r, &caps, msg, sizeof msg), 0);
    r.agent[1].kind = 1;
    char tiny[8]; /* a short buffer is truncated, not overrun */
    assert_int_equal(psdrx_gold_tone_overlap(&r, &caps, tiny, sizeof tiny), 1);
    assert_int_equal(strlen(tiny), 7);
    r.n_coef_bands = 0; /* no words (the PL's kept): nothing to judge */
    assert_int_equal(psdrx_gold_tone_overlap(&r, &caps, msg, sizeof msg), 0);
}

static void test_gold_motion(void **state)
{
    (void)state;
    const double th = 10e-6; /* half chip [s] */
    const unsigned N = 1023, M = 512;
    /* equal weights per chip: the windows' own centroid, (phi - 1) half chips */
    int32_t kw = 20000;
    assert_true(fabs(psdrx_gold_dt((int32_t)N * kw, 0, (int32_t)M * kw, 0, 7, N, th)) < 1e-15);
    assert_true(fabs(psdrx_gold_dt((int32_t)N * kw, 0, (int32_t)M * kw, 0, 6, N, th) + th) < 1e-15);
    /* the same with the carrier phase anywhere (only magnitudes count) */
    assert_true(fabs(psdrx_gold_dt(0, -(int32_t)N * kw, 0, -(int32_t)M * kw, 6, N, th) + th) <
                1e-15);
    /* weights growing over the period: a + b t per chip (t in half chips from the centre) */
    double a = 1000.0, b = 0.5, c1 = M - 1.0 + 1.0 - N, c2 = M - 1.0 + 1.0;
    double w1 = M * (a + b * c1), w2 = (N - M) * (a + b * c2);
    double num = 0.0, den = 0.0;
    for (unsigned q = 0; q < N; q++) {
        double t = 2.0 * q + 1.0 - N;
        num += t * (a + b * t);
        den += a + b * t;
    }
    double dt = psdrx_gold_dt((int32_t)llround(w1 + w2), 0, (int32_t)llround(w1), 0, 7, N, th);
    assert_true(fabs(dt - num / den * th) < 1e-3 * th);
    assert_true(dt > 100 * th); /* weights growing with t: a late centroid */
    /* clamped to half a period; no weight gives 0 */
    assert_true(psdrx_gold_dt(1, 0, 0, 0, 7, N, th) <= N * th);
    assert_true(psdrx_gold_dt(0, 0, 0, 0, 7, N, th) == 0.0);

    psdrx_motion m;
    psdrx_motion_init(&m);
    const double T = 0.02046;
    /* an agent moving 4 mm per period along x (2 along y): corrected from the fourth period */
    psdrx_position p;
    for (int i = 0; i < 4; i++) {
        p = (psdrx_position){.x = 100.0 + 4.0 * i, .y = 2.0 * i, .z = 4000.0,
                             .theta_x = 0.025 + 0.001 * i};
        int want = i == 3;
        assert_int_equal(psdrx_motion_correct(&m, 7, (i + 1) * T, T, 0.0, 1, &p), want);
    }
    /* the centroid 1/10 period late: 0.4 mm back along the velocity */
    p = (psdrx_position){.x = 116.0, .y = 8.0, .z = 4000.0, .theta_x = 0.029};
    assert_int_equal(psdrx_motion_correct(&m, 7, 5 * T, T, 0.1 * T, 1, &p), 1);
    double k = 0.1 * T / (T + 0.1 * T);
    assert_true(fabs(p.x - (116.0 - k * 4.0)) < 1e-12 && fabs(p.y - (8.0 - k * 2.0)) < 1e-12);
    assert_true(fabs(p.theta_x - (0.029 - k * 0.001)) < 1e-15 && p.z == 4000.0);
    /* static, then a jump through a period between two points (a grid): the periods around
     * it see a velocity the interval before them does not share, so none is corrected */
    psdrx_motion_init(&m);
    const double xs[7] = {0.0, 0.0, 0.0, 5.0, 10.0, 10.0, 10.0};
    for (int i = 0; i < 7; i++) {
        p = (psdrx_position){.x = xs[i] + 1e-3 * (i % 2), .z = 4000.0};
        assert_int_equal(psdrx_motion_correct(&m, 3, (i + 1) * T, T, 0.2 * T, 1, &p), 0);
        assert_true(p.x == xs[i] + 1e-3 * (i % 2));
    }
    /* another agent has no track; a line that is not ok forgets agent 3's */
    p = (psdrx_position){.x = 1.0};
    assert_int_equal(psdrx_motion_correct(&m, 8, 8 * T, T, 0.1 * T, 1, &p), 0);
    assert_int_equal(psdrx_motion_correct(&m, 3, 8 * T, T, 0.0, 0, &p), 0);
    for (int i = 0; i < 3; i++) {
        p = (psdrx_position){.x = 200.0 + 4.0 * i};
        assert_int_equal(psdrx_motion_correct(&m, 3, (9 + i) * T, T, 0.0, 1, &p), 0);
    }
    /* a gap beyond PSDRX_MOTION_MAX_GAP periods: no velocity */
    p = (psdrx_position){.x = 212.0};
    assert_int_equal(psdrx_motion_correct(&m, 3, 15 * T, T, 0.0, 1, &p), 0);
}

/* The Gold grid loop's inputs: TRACK_EVEN / TRACK_ODD by PEAK_LAG into early / late (none at
 * PEAK_LAG 0 and 2N - 1 or out of range), the discriminator's sign and bounds, and targets in
 * [0, SPH) or -1 (no detect, no SPH) */
static void test_grid_loop(void **state)
{
    (void)state;
    uint32_t e = 0, l = 0;
    const unsigned N = 1023;
    assert_int_equal(psdrx_grid_neighbours(10, 20, 4, N, &e, &l), 1); /* l1 = 2: lags 1, 2 */
    assert_int_equal(e, 20);
    assert_int_equal(l, 10);
    assert_int_equal(psdrx_grid_neighbours(10, 20, 5, N, &e, &l), 1); /* l1 = 2: lags 2, 3 */
    assert_int_equal(e, 10);
    assert_int_equal(l, 20);
    assert_int_equal(psdrx_grid_neighbours(10, 20, 0, N, &e, &l), 0);
    assert_int_equal(psdrx_grid_neighbours(10, 20, 2 * N - 1, N, &e, &l), 0);
    assert_int_equal(psdrx_grid_neighbours(10, 20, 2 * N, N, &e, &l), 0);
    assert_int_equal(psdrx_grid_neighbours(10, 20, 4, 2, &e, &l), 0);
    assert_true(psdrx_grid_offset(0, 0) == 0.0);
    assert_true(psdrx_grid_offset(100, 400) > 0.33 && psdrx_grid_offset(100, 400) < 0.34);
    assert_true(psdrx_grid_offset(400, 100) < 0.0);
    assert_true(psdrx_grid_offset(UINT32_MAX, 0) == -1.0);
    psdrx_grid g;
    psdrx_grid_init(&g, 0);
    assert_int_equal(psdrx_grid_update(&g, 1, 0, 4, N, 1, 1, 1), -1);
    psdrx_grid_init(&g, 100);
    assert_int_equal(psdrx_grid_update(&g, 1, 0, 4, N, 1, 1, 0), -1);
    /* late = 4 early: the edges 1/3 half chip after the grid: target 33, then with the drift */
    int t = psdrx_grid_update(&g, 1, 0, 4, N, 400, 100, 1);
    assert_int_equal(t, 33);
    for (unsigned k = 2; k < 200; k++) {
        t = psdrx_grid_update(&g, k, 0xffffffffffffull, 0xffffffffu, N, UINT32_MAX, 7, 1);
        assert_true(t == -1);
        t = psdrx_grid_update(&g, k, 12345678ull * k, 2 * N - 2, N, k * 977u, k * 131u, 1);
        assert_true(t >= 0 && t < 100);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_run_sock_and_replay),
                                       cmocka_unit_test(test_run_tone_faults),
                                       cmocka_unit_test(test_run_min_snr_db),
                                       cmocka_unit_test(test_run_tone_delay),
                                       cmocka_unit_test(test_run_gold_saturation),
                                       cmocka_unit_test(test_run_pl_restart),
                                       cmocka_unit_test(test_run_seq_backwards),
                                       cmocka_unit_test(test_run_livelocks),
                                       cmocka_unit_test(test_run_missing_coefs),
                                       cmocka_unit_test(test_tone_unmix),
                                       cmocka_unit_test(test_gold_tone_overlap),
                                       cmocka_unit_test(test_gold_motion),
                                       cmocka_unit_test(test_grid_loop)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
