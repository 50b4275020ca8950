/* Test of the run loop against the in-process sock server: configuration writes, tone and
 * Gold snapshots -> positions (compared with the geometry that produced them), lost sets,
 * missed interrupts, and a replay of the recorded session giving identical output. */
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "psdrx/config.h"
#include "psdrx/run.h"
#include "psdrx_regs.h"
#include "sock_server.h"

#define NSETS 12

static const char *CFG =
    "{\"psd\": {\"lx_mm\": 9, \"ly_mm\": 9}, \"lens\": {\"f_mm\": 16, \"cx_mm\": 0, \"cy_mm\": "
    "0, \"k1\": 0, \"k2\": 0}, \"plane\": [0, 0, 1, -2000], \"electrical\": {\"gain\": [1, 1, 1, "
    "1], \"offset\": [0, 0, 0, 0]}, \"run\": {\"window_ms\": 10, \"hop_ms\": 2, \"agents\": "
    "[{\"id\": 11, \"band\": 0}, {\"id\": 12, \"band\": 2}, {\"id\": 21, \"gold_slot\": 1, "
    "\"gold_code\": 7}], \"gold_n\": 9, \"tone_coefs\": [[1, 2, 3], [4, 5, 6]]}}";

typedef struct {
    double t;
    int agent;
    char status[32];
    psdrx_position pos;
} line_t;

typedef struct {
    line_t l[256];
    unsigned n;
} sink_t;

static int sink(void *ctx, double t, int agent, const char *status, const psdrx_position *pos,
                const double *v)
{
    if (!strcmp(status, "not_detected"))
        assert_null(v);
    else
        assert_non_null(v);
    sink_t *s = ctx;
    if (s->n < 256) {
        line_t *l = &s->l[s->n++];
        l->t = t;
        l->agent = agent;
        snprintf(l->status, sizeof l->status, "%s", status);
        if (!strcmp(status, "ok"))
            l->pos = *pos;
    }
    return 0;
}

/* spot of agent a in set k [mm] */
static void spot(unsigned a, unsigned k, double *x, double *y)
{
    *x = -3.0 + 0.4 * k + a;
    *y = 2.5 - 0.3 * k - 0.5 * a;
}

static void split(double x, double y, double amp, double v[4])
{
    double u = 2 * x / 9, w = 2 * y / 9;
    v[0] = amp / 4 * (1 - u) * (1 - w);
    v[1] = amp / 4 * (1 + u) * (1 + w);
    v[2] = amp / 4 * (1 + u) * (1 - w);
    v[3] = amp / 4 * (1 - u) * (1 + w);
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
            split(x, y, 4.0e5, v);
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
            split(x, y, 7.0e8, v);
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

static void test_run_sock_and_replay(void **state)
{
    (void)state;
    char dir[] = "/tmp/psdrx-run-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char sp[128], spec[160], trace[128], rspec[160], err[640];
    snprintf(sp, sizeof sp, "%s/pl.sock", dir);
    snprintf(spec, sizeof spec, "sock:%s", sp);
    snprintf(trace, sizeof trace, "%s/trace.txt", dir);
    snprintf(rspec, sizeof rspec, "replay:%s", trace);
    psdrx_config cfg;
    assert_int_equal(psdrx_config_parse(CFG, "cfg", &cfg, err, sizeof err), 0);

    static sock_server srv;
    assert_int_equal(sock_server_start(&srv, sp), 0);
    sock_server_set_caps(&srv, 4, 1, 4, 3);
    psdrx_dev *d;
    psdrx_dev_opts o = {.record_path = trace};
    assert_int_equal(psdrx_dev_open(spec, &o, &d, err, sizeof err), 0);
    psdrx_pl_caps caps;
    assert_int_equal(psdrx_pl_read_caps(d, &caps, err, sizeof err), 0);
    assert_true(caps.nbands == 4 && caps.noise_band == 1 && caps.nslots == 4);
    assert_int_equal(psdrx_pl_configure(d, &cfg, &caps, err, sizeof err), 0);
    /* configuration landed in the registers */
    assert_int_equal(srv.regs[PSDRX_TONE_WINDOW_OFFSET / 4], 5);     /* hops per window */
    assert_int_equal(srv.regs[PSDRX_TONE_HOP_OFFSET / 4], 20000 / 25); /* decimated samples */
    assert_int_equal(srv.regs[PSDRX_TONE_COEF_ADDR_OFFSET / 4], 1 * 3 + 2);
    assert_int_equal(srv.regs[PSDRX_TONE_COEF_DATA_OFFSET / 4], 6);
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
    psdrx_dev_close(d);
    sock_server_stop(&srv);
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
    sock_server_start(&srv, sp);
    sock_server_set_caps(&srv, 2, 0, 1, 3);
    assert_int_equal(psdrx_dev_open(spec, NULL, &d, err, sizeof err), 0);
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
    psdrx_dev_close(d);
    sock_server_stop(&srv);
    char cmd[200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_run_sock_and_replay)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
