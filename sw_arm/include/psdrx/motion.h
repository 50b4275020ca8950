/* Gold periods of a moving agent: the time the period's position stands for, and its
 * correction to the period's uniform mean (docs/app.md, psdrx run, "Gold agent").
 *
 * The electrode magnitudes of a period are the correlation of the whole period, in which a
 * chip weighs what its window's correlation gain makes it weigh: the code of an agent whose
 * clock is off by some ppm drifts across the PL's half-chip grid during the period, and a
 * window straddling a chip transition weighs less than one inside a chip.  The position from
 * those magnitudes is the agent's position averaged with these weights, i.e. (for smooth
 * motion) the position at the weights' centroid, dt after the period's centre; the PL
 * publishes the channel sum of the electrode correlations over the period (SUM) and over its
 * first half (HALF), from which dt follows (psdrx_gold_dt).  psdrx_motion_correct moves the position back by dt along the
 * velocity of the agent's previous period, so that it stands for the period's centre, i.e.
 * the uniform mean over the period, as a tone window's position does. */
#ifndef PSDRX_MOTION_H
#define PSDRX_MOTION_H

#include <stdint.h>

#include "psdrx/core.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PSDRX_MOTION_AGENTS 64      /* agents tracked at once (more: the oldest is dropped) */
#define PSDRX_MOTION_MAX_GAP 2.5    /* the previous period is used up to this many periods back */
#define PSDRX_MOTION_MAX_DV 0.25    /* the last three intervals' velocities agree to this fraction */
#define PSDRX_GOLD_SPH 100          /* the product's ADC samples per half chip (CAPS3.GOLD_SPH):
                                       psdrx solve's Gold period for the gap rule */

/* The centroid of a Gold period's chip weights minus the period's centre [s]: sum_i, sum_q
 * the channel sum over the period (SUM_I, SUM_Q words, signed), half_i, half_q over its first
 * M = (N + 1) / 2 chips (HALF words), lag the peak lag (its parity phi is the windows'),
 * n_chips the code length N, t_half the duration of a half chip [s].  The halves' weight per
 * chip, |HALF| / M and |SUM - HALF| / (N - M), define a weight linear in time, a + b t; the
 * windows centre on half chips t_m = 2m + phi - N from the period's centre, so
 * dt = t_half sum_m t_m (a + b t_m) / sum_m (a + b t_m), clamped to half a period; 0 when
 * the weights vanish.  psdrx.calib.gold_dt computes the same bits. */
double psdrx_gold_dt(int32_t sum_i, int32_t sum_q, int32_t half_i, int32_t half_q, unsigned lag,
                     unsigned n_chips, double t_half);

typedef struct {
    long long agent;
    int have;                         /* periods stored: 0 .. 3 */
    double tc[3];                     /* t_end + dt of the last three periods [s], newest first */
    psdrx_position pos[3];            /* their positions as solved (before the correction) */
} psdrx_motion_track;

typedef struct {
    unsigned n, next;
    psdrx_motion_track a[PSDRX_MOTION_AGENTS];
} psdrx_motion;

void psdrx_motion_init(psdrx_motion *m);
/* A Gold line of `agent`: its period ends at t_end [s], lasts period_s, dt from psdrx_gold_dt;
 * ok: the line's position *pos is valid (status ok).  With ok and the agent's three previous
 * ok periods each at most PSDRX_MOTION_MAX_GAP periods before the next, the velocity
 * v = (pos - prev) / (tc - prev.tc) (tc = t_end + dt) is used when the velocities of the two
 * intervals before differ from it, and from each other, by at most PSDRX_MOTION_MAX_DV of
 * its size (smooth motion: a jump between two static points is not corrected, nor the
 * periods next to it): every field of *pos becomes pos - dt v and 1
 * is returned; otherwise *pos is left as it is and 0 returned.  Either way the line becomes
 * the agent's newest previous period (a line that is not ok forgets them). */
int psdrx_motion_correct(psdrx_motion *m, long long agent, double t_end, double period_s,
                         double dt, int ok, psdrx_position *pos);

/* The Gold grid tracking loop (a delay-locked loop on the agent of Gold slot 0, docs/app.md
 * "Gold agent"; psdrx.calib.GridTracker computes the same bits).  The PL's correlators work
 * on a half-chip grid; the sub-chip offset of an agent's chip edges from that grid costs
 * correlation gain (up to a third of the amplitude at half a half chip) and weights the
 * period's chips unevenly.  GOLD_GRID moves the grid: at the end of every period the PL drops
 * (target - grid) mod SPH ADC samples.  psdrx_grid_neighbours turns the slot's TRACK_EVEN /
 * TRACK_ODD words (the powers at the peak's neighbours by the parity of their chip lag) into
 * the powers at PEAK_LAG - 1 (early) and + 1 (late), 0 where the two share a parity (PEAK_LAG 0
 * and 2N - 1) or the lag is out of range; psdrx_grid_offset is the discriminator,
 * (sqrt(late) - sqrt(early)) / (sqrt(late) + sqrt(early)) in half chips (0 when the chip edges
 * lie on the grid, for any carrier phase; 0 when both are 0);
 * psdrx_grid_update follows the code phase psi = slipped + (lag + D) SPH [ADC samples] modulo
 * the period 2 N SPH (slipped: the samples dropped before the period, lag its PEAK_LAG) with
 * an alpha-beta filter (phase and drift per period, the emitter's clock offset) and returns
 * the GOLD_GRID target for two periods on, the phase modulo SPH (the target written after
 * reading period k takes effect at the end of period k + 1), or -1 while nothing is known; an
 * undetected period restarts the phase and keeps the drift, a period psdrx_grid_neighbours
 * cannot read changes nothing.  The whole code phase, not its
 * part modulo SPH, keeps a drift of more than SPH / 4 per period from aliasing. */
#define PSDRX_GRID_ALPHA 0.4
#define PSDRX_GRID_BETA 0.1

typedef struct {
    unsigned sph;                     /* ADC samples per half chip (CAPS3.GOLD_SPH) */
    int have_psi, have_drift, have_seq;
    double psi, drift;
    unsigned long long seq;
} psdrx_grid;

int psdrx_grid_neighbours(uint32_t even, uint32_t odd, unsigned lag, unsigned n_chips,
                          uint32_t *early, uint32_t *late);
double psdrx_grid_offset(uint32_t early, uint32_t late);
void psdrx_grid_init(psdrx_grid *g, unsigned sph);
/* period seq (GOLD_RES_SEQ), the ADC samples dropped before it, slot 0's PEAK_LAG, the code
 * length N, slot 0's TRACK_EVEN, TRACK_ODD and detect flag */
int psdrx_grid_update(psdrx_grid *g, unsigned long long seq, unsigned long long slipped,
                      unsigned lag, unsigned n_chips, uint32_t even, uint32_t odd, int detect);

#ifdef __cplusplus
}
#endif
#endif
