/* Gold periods of a moving agent (see include/psdrx/motion.h). */
#include "psdrx/motion.h"

#include <math.h>
#include <string.h>

double psdrx_gold_dt(int32_t sum_i, int32_t sum_q, int32_t half_i, int32_t half_q, unsigned lag,
                     unsigned n_chips, double t_half)
{
    /* the two halves' weights per chip (magnitudes of their channel sums) */
    unsigned m = (n_chips + 1u) / 2u;
    if (n_chips < 3u)
        return 0.0;
    double h_i = (double)half_i, h_q = (double)half_q;
    double r_i = (double)((int64_t)sum_i - (int64_t)half_i);
    double r_q = (double)((int64_t)sum_q - (int64_t)half_q);
    double w1 = sqrt(h_i * h_i + h_q * h_q) / (double)m;
    double w2 = sqrt(r_i * r_i + r_q * r_q) / (double)(n_chips - m);
    /* the windows centre on half chips t_m = 2m + phi - N from the period's centre; the
     * halves' mean t are c1, c2; a linear weight a + b t through the halves' means */
    double n = (double)n_chips, phi = (double)(lag & 1u);
    double c1 = (double)m - 1.0 + phi - n, c2 = (double)m - 1.0 + phi;
    double b = (w2 - w1) / (c2 - c1);
    double a = w1 - b * c1;
    double cc = phi - n;
    double s1 = n * (phi - 1.0);
    double s2 = 4.0 * (n - 1.0) * n * (2.0 * n - 1.0) / 6.0 + 4.0 * cc * n * (n - 1.0) / 2.0 +
                n * cc * cc;
    double den = a * n + b * s1;
    if (!(den > 0.0))
        return 0.0;
    double dt = (a * s1 + b * s2) / den * t_half;
    double lim = n * t_half; /* half a period */
    if (dt > lim)
        dt = lim;
    if (dt < -lim)
        dt = -lim;
    return dt;
}

void psdrx_motion_init(psdrx_motion *m)
{
    memset(m, 0, sizeof *m);
}

static psdrx_motion_track *track_of(psdrx_motion *m, long long agent)
{
    for (unsigned i = 0; i < m->n; i++)
        if (m->a[i].agent == agent)
            return &m->a[i];
    psdrx_motion_track *t;
    if (m->n < PSDRX_MOTION_AGENTS) {
        t = &m->a[m->n++];
    } else {
        t = &m->a[m->next]; /* the table is full: reuse the entries in turn */
        m->next = (m->next + 1) % PSDRX_MOTION_AGENTS;
    }
    memset(t, 0, sizeof *t);
    t->agent = agent;
    return t;
}

int psdrx_motion_correct(psdrx_motion *m, long long agent, double t_end, double period_s,
                         double dt, int ok, psdrx_position *pos)
{
    psdrx_motion_track *t = track_of(m, agent);
    double tc = t_end + dt;
    if (!ok || !isfinite(tc)) {
        t->have = 0;
        return 0;
    }
    int done = 0;
    double g[3] = {tc - t->tc[0], t->tc[0] - t->tc[1], t->tc[1] - t->tc[2]};
    psdrx_position now = *pos;
    int gaps_ok = t->have >= 3;
    for (int i = 0; i < 3; i++)
        gaps_ok = gaps_ok && g[i] > 0.0 && g[i] <= PSDRX_MOTION_MAX_GAP * period_s;
    if (gaps_ok) {
        /* the velocity over the last interval, used when the two intervals before agree with
         * it (smooth motion; a jump between two static points of a grid does not) */
        const psdrx_position *q[4] = {&now, &t->pos[0], &t->pos[1], &t->pos[2]};
        double v[3][3];
        for (int i = 0; i < 3; i++) {
            v[i][0] = (q[i]->x - q[i + 1]->x) / g[i];
            v[i][1] = (q[i]->y - q[i + 1]->y) / g[i];
            v[i][2] = (q[i]->z - q[i + 1]->z) / g[i];
        }
        double b2 = 0.0, d1 = 0.0, d2 = 0.0;
        for (int j = 0; j < 3; j++) {
            b2 += v[0][j] * v[0][j];
            d1 += (v[0][j] - v[1][j]) * (v[0][j] - v[1][j]);
            d2 += (v[1][j] - v[2][j]) * (v[1][j] - v[2][j]);
        }
        double lim = PSDRX_MOTION_MAX_DV * PSDRX_MOTION_MAX_DV * b2;
        if (d1 <= lim && d2 <= lim) {
            double k = dt / g[0];
#define MOVE(f) pos->f = now.f - k * (now.f - t->pos[0].f)
            MOVE(x);
            MOVE(y);
            MOVE(z);
            MOVE(theta_x);
            MOVE(theta_y);
            MOVE(impact_x);
            MOVE(impact_y);
            MOVE(meas_x);
            MOVE(meas_y);
#undef MOVE
            done = 1;
        }
    }
    t->have = t->have < 3 ? t->have + 1 : 3;
    t->tc[2] = t->tc[1];
    t->pos[2] = t->pos[1];
    t->tc[1] = t->tc[0];
    t->pos[1] = t->pos[0];
    t->tc[0] = tc;
    t->pos[0] = now;
    return done;
}

double psdrx_grid_offset(uint32_t early, uint32_t late)
{
    double a = sqrt((double)early), b = sqrt((double)late);
    double s = a + b;
    return s > 0.0 ? (b - a) / s : 0.0;
}

int psdrx_grid_neighbours(uint32_t even, uint32_t odd, unsigned lag, unsigned n_chips,
                          uint32_t *early, uint32_t *late)
{
    if (n_chips < 3 || lag >= 2u * n_chips)
        return 0;
    unsigned l1 = lag >> 1, le, ll;
    if (lag & 1u) {
        le = l1;
        ll = l1 == n_chips - 1 ? 0 : l1 + 1;
    } else {
        le = l1 == 0 ? n_chips - 1 : l1 - 1;
        ll = l1;
    }
    if ((le & 1u) == (ll & 1u))
        return 0;
    *early = (le & 1u) ? odd : even;
    *late = (le & 1u) ? even : odd;
    return 1;
}

void psdrx_grid_init(psdrx_grid *g, unsigned sph)
{
    memset(g, 0, sizeof *g);
    g->sph = sph;
}

/* x modulo m into [-m/2, m/2) */
static double wrap_half(double x, double m)
{
    return x - m * floor(x / m + 0.5);
}

int psdrx_grid_update(psdrx_grid *g, unsigned long long seq, unsigned long long slipped,
                      unsigned lag, unsigned n_chips, uint32_t even, uint32_t odd, int detect)
{
    double sph = (double)g->sph;
    uint32_t early, late;
    if (g->sph == 0 || n_chips == 0)
        return -1;
    if (!detect) {
        g->have_psi = 0;
        return -1;
    }
    if (!psdrx_grid_neighbours(even, odd, lag, n_chips, &early, &late))
        return -1;
    double per = 2.0 * (double)n_chips * sph;
    double psi = (double)slipped + ((double)lag + psdrx_grid_offset(early, late)) * sph;
    if (!g->have_psi || !g->have_seq || seq <= g->seq) {
        g->psi = psi;
    } else {
        double k = (double)(seq - g->seq);
        double d = g->have_drift ? g->drift : 0.0;
        double pred = g->psi + k * d;
        double eps = wrap_half(psi - pred, per);
        if (!g->have_drift) {
            g->drift = eps / k;
            g->have_drift = 1;
            g->psi = psi;
        } else {
            g->psi = pred + PSDRX_GRID_ALPHA * eps;
            g->drift = d + PSDRX_GRID_BETA * eps / k;
        }
    }
    g->have_psi = 1;
    g->have_seq = 1;
    g->seq = seq;
    g->psi = g->psi - per * floor(g->psi / per);
    double ahead = g->psi + 2.0 * (g->have_drift ? g->drift : 0.0);
    long t = (long)floor(ahead - sph * floor(ahead / sph) + 0.5);
    return (int)(t % (long)g->sph);
}
