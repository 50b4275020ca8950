/* Gold periods of a moving agent (see include/psdrx/motion.h). */
#include "psdrx/motion.h"

#include <math.h>
#include <string.h>

double psdrx_gold_dt(int32_t sum_i, int32_t sum_q, int32_t mom_i, int32_t mom_q, unsigned lag,
                     unsigned n_chips, double t_half)
{
    double si = (double)sum_i, sq = (double)sum_q;
    double den = si * si + sq * sq;
    if (!(den > 0.0))
        return 0.0;
    double num = (double)mom_i * si + (double)mom_q * sq;
    double mbar = (double)(1 << PSDRX_GOLD_MOM_SHIFT) * num / den;
    double dt = (2.0 * mbar + (double)(lag & 1u) - (double)n_chips) * t_half;
    double lim = (double)n_chips * t_half; /* half a period */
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
    double gap = tc - t->tc;
    psdrx_position now = *pos;
    if (t->have && gap > 0.0 && gap <= PSDRX_MOTION_MAX_GAP * period_s) {
        double k = dt / gap;
#define MOVE(f) pos->f = now.f - k * (now.f - t->pos.f)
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
    t->have = 1;
    t->tc = tc;
    t->pos = now;
    return done;
}
