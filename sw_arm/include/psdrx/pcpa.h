/*
 * psdrx PCPA front end: bearings from a planar circular photodiode array (seed 000) and the
 * sensor position / heading from the bearings of beacons at known positions.
 *
 * Contract: no I/O, no global state; every function returns a psdrx_pcpa_status and writes
 * its outputs only on PSDRX_PCPA_OK (locate also fills diagnostics on "degenerate" /
 * "no_convergence", see below). The per-estimate functions never allocate; the calibration
 * (psdrx_pcpa_cal_init) and psdrx_pcpa_build_calibration allocate once.
 * Numpy references: sim/psdrx/pcpa/estimators.py and locate.py (same algorithm, same
 * summation order; the golden test sw_arm/tests/test_pcpa.c checks 1e-9).
 *
 * Conventions (docs/pcpa.md): channel n faces the sensor-frame azimuth n * 360/N; a bearing is
 * the sensor-frame azimuth of a beacon in degrees, in [-180, 180); world bearing = heading +
 * bearing; beacon positions in metres.
 */
#ifndef PSDRX_PCPA_H
#define PSDRX_PCPA_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define PSDRX_PCPA_MAX_CH 64        /* channels N */
#define PSDRX_PCPA_MAX_M 7200       /* calibration columns M */
#define PSDRX_PCPA_MAX_BEACONS 32   /* beacons per locate */

typedef enum {
    PSDRX_PCPA_OK = 0,
    PSDRX_PCPA_E_INPUT,           /* "bad_input": wrong size, NaN/inf, bad parameter */
    PSDRX_PCPA_E_NO_SIGNAL,       /* "no_signal": all-zero measurement / no first harmonic */
    PSDRX_PCPA_E_TOO_FEW,         /* "too_few": fewer than 3 beacons (or capture bearings) */
    PSDRX_PCPA_E_COLLINEAR,       /* "collinear": all beacons on one line */
    PSDRX_PCPA_E_DEGENERATE,      /* "degenerate": geometry does not fix the position (e.g. the
                                     sensor on the circle through three beacons) */
    PSDRX_PCPA_E_NO_CONVERGENCE,  /* "no_convergence": Gauss-Newton did not converge */
    PSDRX_PCPA_E_NO_CONSENSUS,    /* "no_consensus": RANSAC found no 3 consistent beacons */
    PSDRX_PCPA_E_CALIB_GAP,       /* "calibration_gap": capture bearings leave a gap > max */
    PSDRX_PCPA_E_NOMEM,           /* "out_of_memory" */
    PSDRX_PCPA_STATUS_COUNT
} psdrx_pcpa_status;

/* Machine-readable name used as the JSON "status" (same names as the numpy reference). */
const char *psdrx_pcpa_status_name(psdrx_pcpa_status st);
/* One-sentence explanation. */
const char *psdrx_pcpa_status_message(psdrx_pcpa_status st);

/* Wrap an angle to [-180, 180) degrees. */
double psdrx_pcpa_wrap_deg(double a);

/* ---------------------------------------------------------------- frequency domain */
typedef struct {
    double bearing_deg;   /* -angle(S_1) (seed eq 21) */
    double s1_re, s1_im;  /* sum psi_k cos(2 pi k/N), sum psi_k sin(2 pi k/N) */
    double quality;       /* |S_1| / sum |psi_k|, 0..1 */
} psdrx_pcpa_fd_result;

/* Twiddles cos(2 pi k/n), sin(2 pi k/n) of the first DFT harmonic, computed once. */
typedef struct {
    size_t n;
    double c[PSDRX_PCPA_MAX_CH], s[PSDRX_PCPA_MAX_CH];
} psdrx_pcpa_fd_tw;
/* E_INPUT unless n in 3..PSDRX_PCPA_MAX_CH. */
psdrx_pcpa_status psdrx_pcpa_fd_tw_init(psdrx_pcpa_fd_tw *tw, size_t n);
/* The seed's FD bearing of psi[0..tw->n-1] (eq 19-21) with precomputed twiddles. */
psdrx_pcpa_status psdrx_pcpa_bearing_fd_tw(const psdrx_pcpa_fd_tw *tw, const double *psi,
                                           psdrx_pcpa_fd_result *out);
/* The same, twiddles computed on the call (convenience). n in 3..PSDRX_PCPA_MAX_CH. */
psdrx_pcpa_status psdrx_pcpa_bearing_fd(size_t n, const double *psi, psdrx_pcpa_fd_result *out);

/* ---------------------------------------------------------------- least squares */
typedef struct {
    size_t n, m;
    double *r;            /* n x m, row-major: r[i*m + j] = channel i at bearing j*360/m */
    double *rt;           /* the same transposed, m x n: rt[j*n + i] (LS's contiguous loop) */
    double *rr, *rb, *bb; /* per column j: R_j.R_j, R_j.(R_{j+1}-R_j), |R_{j+1}-R_j|^2 */
    double *d;            /* scratch (m): R_j.psi of the current estimate (not thread-safe) */
    psdrx_pcpa_fd_tw tw;  /* twiddles for n */
    double *fd_corr;      /* calibrated FD: correction [deg] at raw angle i*360/m (m) */
    int fd_ok;            /* 1 when R allows the calibrated FD (docs/pcpa.md) */
} psdrx_pcpa_cal;

/* Copy r (n x m, row-major) and precompute the column products and the calibrated FD's
 * correction table. E_INPUT for bad sizes or non-finite values, E_NO_SIGNAL for an all-zero
 * column, E_NOMEM. fd_ok = 0 (LS still usable) when a column has no first harmonic or the
 * columns' FD angles do not increase with the bearing. */
psdrx_pcpa_status psdrx_pcpa_cal_init(psdrx_pcpa_cal *cal, size_t n, size_t m, const double *r);
void psdrx_pcpa_cal_free(psdrx_pcpa_cal *cal);

typedef struct {
    double bearing_deg;   /* refined bearing (minimum of the interpolated residual) */
    size_t m0;            /* grid index of the minimum residual (seed eq 11) */
    double grid_deg;      /* m0 * 360/m wrapped (seed eq 12) */
    double lambda;        /* optimal scale at the refined bearing (eq 9) */
    double residual;      /* e / |r|^2 at the refined bearing (0 = perfect shape match) */
} psdrx_pcpa_ls_result;

/* LS bearing of psi[0..cal->n-1] (seed section 2.3, refined on the two segments next to the
 * grid minimum, closed form). */
psdrx_pcpa_status psdrx_pcpa_bearing_ls(psdrx_pcpa_cal *cal, const double *psi,
                                        psdrx_pcpa_ls_result *out);

/* Calibrated FD bearing of psi[0..cal->n-1]: the first harmonic of w_k = psi_k |psi_k|, its
 * angle corrected by cal's table (removes the channel pattern's and per-channel bias; the
 * numpy reference estimators.bearing_fd(psi, cal)). s1_re, s1_im, quality are those of w.
 * E_INPUT also when cal->fd_ok == 0. */
psdrx_pcpa_status psdrx_pcpa_bearing_fd_cal(const psdrx_pcpa_cal *cal, const double *psi,
                                            psdrx_pcpa_fd_result *out);
/* Operation counts per estimate (see docs/pcpa.md): FD 4N+1 (calibrated: 5N+9),
 * LS 2N + 2NM + 3M + 40. */
unsigned long psdrx_pcpa_ops_fd(size_t n);
unsigned long psdrx_pcpa_ops_fd_cal(size_t n);
unsigned long psdrx_pcpa_ops_ls(size_t n, size_t m);

/* ---------------------------------------------------------------- calibration builder */
/* R (n x m, row-major, largest entry 1) from a rotation capture: j captures, bearing_deg[j]
 * (sensor-frame bearing of the reference beacon) and v[j*n + i]; equal bearings (to 1e-6
 * deg) averaged, columns interpolated linearly (circularly) at k*360/m. E_TOO_FEW with
 * fewer than 3 distinct bearings, E_CALIB_GAP when two neighbouring bearings are more than
 * max_gap_deg apart (*gap_deg, if not NULL, gets the largest gap), E_NO_SIGNAL when no
 * entry is positive, E_INPUT for bad sizes / non-finite values. */
psdrx_pcpa_status psdrx_pcpa_build_calibration(size_t n, size_t j, const double *bearing_deg,
                                               const double *v, size_t m, double max_gap_deg,
                                               double *r_out, double *gap_deg);

/* ---------------------------------------------------------------- position from bearings */
typedef struct {
    double x, y;          /* sensor position [m] */
    double heading_deg;   /* sensor x axis from the world x axis, CCW, [-180, 180) */
    double rms_deg;       /* RMS angle residual of the beacons used */
    double cond;          /* condition number of the (scaled) Jacobian */
    int iterations;       /* Gauss-Newton steps */
} psdrx_pcpa_pose;

/* Least-squares position and heading from k >= 3 bearings (ADoA, heading unknown).
 * bx, by: beacon positions [m]; bearing_deg: sensor-frame bearings. Statuses: E_INPUT,
 * E_TOO_FEW, E_COLLINEAR, E_DEGENERATE (cond > 1e6; *out still filled), E_NO_CONVERGENCE
 * (*out filled). */
psdrx_pcpa_status psdrx_pcpa_locate(size_t k, const double *bx, const double *by,
                                    const double *bearing_deg, psdrx_pcpa_pose *out);

/* Outlier-robust locate: exhaustive consensus over all 3-beacon subsets (deterministic),
 * inliers within inlier_deg, most inliers then smallest squared residual; refit on the
 * inliers. inliers[k] (may be NULL) gets 1 for the beacons used. k == 3: plain locate. */
psdrx_pcpa_status psdrx_pcpa_locate_ransac(size_t k, const double *bx, const double *by,
                                           const double *bearing_deg, double inlier_deg,
                                           psdrx_pcpa_pose *out, unsigned char *inliers);

#ifdef __cplusplus
}
#endif

#endif
