/* psdrx PCPA math: FD and LS bearing estimators, calibration builder, locate (+ RANSAC).
 * Mirrors sim/psdrx/pcpa/estimators.py and locate.py step by step (docs/pcpa.md). The
 * symmetric eigenproblems use LAPACKE_dsyev (reference LAPACK, as numpy's eigh). */
#include "psdrx/pcpa.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define NO_SIGNAL_REL 1e-9
#define COND_MAX 1e6
#define COLLINEAR_REL 1e-6
#define GN_MAX_ITER 50
#define GN_TOL 1e-12

static const char *const names[PSDRX_PCPA_STATUS_COUNT] = {
    "ok", "bad_input", "no_signal", "too_few", "collinear", "degenerate",
    "no_convergence", "no_consensus", "calibration_gap", "out_of_memory"};

static const char *const messages[PSDRX_PCPA_STATUS_COUNT] = {
    "ok",
    "input has the wrong size, a non-finite value or an invalid parameter",
    "the measurement carries no usable signal (all zero or no first harmonic)",
    "fewer than 3 beacons (or distinct capture bearings) are available",
    "all beacons lie on one line: the bearings do not fix the position reliably",
    "the geometry does not fix the position (e.g. the sensor on the circle through 3 beacons)",
    "the position iteration did not converge",
    "no 3 beacons agree within the inlier threshold",
    "the rotation capture leaves a gap wider than max_gap_deg between bearings",
    "out of memory"};

const char *psdrx_pcpa_status_name(psdrx_pcpa_status st)
{
    return ((unsigned)st < PSDRX_PCPA_STATUS_COUNT) ? names[st] : "unknown";
}

const char *psdrx_pcpa_status_message(psdrx_pcpa_status st)
{
    return ((unsigned)st < PSDRX_PCPA_STATUS_COUNT) ? messages[st] : "unknown status";
}

/* numpy's np.mod(a, b) for b > 0: result in [0, b) with the sign of b */
static double pymod(double a, double b)
{
    double r = fmod(a, b);
    if (r != 0.0 && r < 0.0)
        r += b;
    return r;
}

double psdrx_pcpa_wrap_deg(double a)
{
    return pymod(a + 180.0, 360.0) - 180.0;
}

static int all_finite(size_t n, const double *v)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* ---------------------------------------------------------------- FD */
psdrx_pcpa_status psdrx_pcpa_fd_tw_init(psdrx_pcpa_fd_tw *tw, size_t n)
{
    if (!tw || n < 3 || n > PSDRX_PCPA_MAX_CH)
        return PSDRX_PCPA_E_INPUT;
    tw->n = n;
    for (size_t k = 0; k < n; k++) {
        double a = 2.0 * M_PI * (double)k / (double)n;
        tw->c[k] = cos(a);
        tw->s[k] = sin(a);
    }
    return PSDRX_PCPA_OK;
}

/* psi scaled by 2^-e into out, e the exponent that puts max |psi| in [0.5, 1) (0 for psi = 0):
 * both estimators are homogeneous in psi and a power-of-two scaling is exact, so a measurement
 * in the normal range gives the same bits and a subnormal or near-overflow one the bearing of
 * its shape (numpy _unit_scale) */
static int unit_scale(size_t n, const double *psi, double *out)
{
    double m = 0.0;
    for (size_t k = 0; k < n; k++)
        m = fmax(m, fabs(psi[k]));
    int e = 0;
    (void)frexp(m, &e);
    for (size_t k = 0; k < n; k++)
        out[k] = ldexp(psi[k], -e);
    return e;
}

/* first harmonic of w = the measurement's w * 2^-e (unit_scale): angle [deg] (and s1_re,
 * s1_im of the measurement, quality into out if not NULL); E_NO_SIGNAL as the numpy reference */
static psdrx_pcpa_status fd_core(const psdrx_pcpa_fd_tw *tw, const double *w, int e,
                                 psdrx_pcpa_fd_result *out, double *angle_deg)
{
    const size_t n = tw->n;
    double re = 0.0, im = 0.0, tot = 0.0;
    for (size_t k = 0; k < n; k++) {
        re += w[k] * tw->c[k];
        im += w[k] * tw->s[k];
    }
    for (size_t k = 0; k < n; k++)
        tot += fabs(w[k]);
    double mag = hypot(re, im);
    if (tot == 0.0 || mag <= NO_SIGNAL_REL * tot)
        return PSDRX_PCPA_E_NO_SIGNAL;
    *angle_deg = atan2(im, re) * (180.0 / M_PI);
    if (out) {
        out->s1_re = ldexp(re, e);
        out->s1_im = ldexp(im, e);
        out->quality = mag / tot;
    }
    return PSDRX_PCPA_OK;
}

psdrx_pcpa_status psdrx_pcpa_bearing_fd_tw(const psdrx_pcpa_fd_tw *tw, const double *psi,
                                           psdrx_pcpa_fd_result *out)
{
    if (!tw || !psi || !out || tw->n < 3 || tw->n > PSDRX_PCPA_MAX_CH || !all_finite(tw->n, psi))
        return PSDRX_PCPA_E_INPUT;
    double ps[PSDRX_PCPA_MAX_CH], b;
    int e = unit_scale(tw->n, psi, ps);
    psdrx_pcpa_status st = fd_core(tw, ps, e, out, &b);
    if (st == PSDRX_PCPA_OK)
        out->bearing_deg = psdrx_pcpa_wrap_deg(b);
    return st;
}

psdrx_pcpa_status psdrx_pcpa_bearing_fd(size_t n, const double *psi, psdrx_pcpa_fd_result *out)
{
    psdrx_pcpa_fd_tw tw;
    if (!psi || !out || psdrx_pcpa_fd_tw_init(&tw, n) != PSDRX_PCPA_OK)
        return PSDRX_PCPA_E_INPUT;
    return psdrx_pcpa_bearing_fd_tw(&tw, psi, out);
}

/* numpy FdCalibration.correct: t + linear interpolation of the table at t (t in [0, 360)) */
static double fd_correct(const double *corr, size_t m, double theta_deg)
{
    double t = pymod(theta_deg, 360.0);
    double x = t * ((double)m / 360.0);
    size_t i = (size_t)floor(x);
    if (i > m - 1)
        i = m - 1;
    double f = x - (double)i;
    double c0 = corr[i], c1 = corr[(i + 1) % m];
    return t + (c0 + f * (c1 - c0));
}

psdrx_pcpa_status psdrx_pcpa_bearing_fd_cal(const psdrx_pcpa_cal *cal, const double *psi,
                                            psdrx_pcpa_fd_result *out)
{
    if (!cal || !cal->fd_ok || !cal->fd_corr || !psi || !out || !all_finite(cal->n, psi))
        return PSDRX_PCPA_E_INPUT;
    double w[PSDRX_PCPA_MAX_CH];
    int e = 2 * unit_scale(cal->n, psi, w);
    for (size_t k = 0; k < cal->n; k++)
        w[k] = w[k] * fabs(w[k]);
    double b;
    psdrx_pcpa_status st = fd_core(&cal->tw, w, e, out, &b);
    if (st == PSDRX_PCPA_OK)
        out->bearing_deg = psdrx_pcpa_wrap_deg(fd_correct(cal->fd_corr, cal->m, b));
    return st;
}

/* The calibrated FD's table (numpy FdCalibration): 1 = built, 0 = R allows none.
 * th: scratch of 2 m + 2 doubles, ec: m + 2 doubles. */
static int fd_table(psdrx_pcpa_cal *cal, double *th, double *ec)
{
    const size_t n = cal->n, m = cal->m;
    double w[PSDRX_PCPA_MAX_CH];
    for (size_t j = 0; j < m; j++) {
        int any = 0;
        for (size_t i = 0; i < n; i++) {
            double v = cal->rt[j * n + i];
            w[i] = v * fabs(v);
            any |= w[i] != 0.0;
        }
        double a;
        if (!any || fd_core(&cal->tw, w, 0, NULL, &a) != PSDRX_PCPA_OK)
            return 0;
        th[j] = pymod(a, 360.0);
    }
    size_t j0 = 0;
    for (size_t j = 1; j < m; j++)
        if (th[j] < th[j0])
            j0 = j;
    /* et = [ths[m-1] - 360, ths[0..m-1], ths[0] + 360], ths the angles from column j0 on */
    double *et = th + m;
    for (size_t k = 0; k < m; k++) {
        size_t j = (j0 + k) % m;
        et[k + 1] = th[j];
        ec[k + 1] = psdrx_pcpa_wrap_deg((double)j * 360.0 / (double)m - th[j]);
        if (k > 0 && !(et[k + 1] - et[k] > 0.0))
            return 0;
    }
    et[0] = et[m] - 360.0;
    ec[0] = ec[m];
    et[m + 1] = et[1] + 360.0;
    ec[m + 1] = ec[1];
    size_t k = 0;
    for (size_t i = 0; i < m; i++) {
        double u = (double)i * 360.0 / (double)m;
        while (k < m && et[k + 1] <= u)   /* searchsorted(et, u, side="right") - 1 */
            k++;
        double f = (u - et[k]) / (et[k + 1] - et[k]);
        cal->fd_corr[i] = ec[k] + f * (ec[k + 1] - ec[k]);
    }
    return 1;
}

unsigned long psdrx_pcpa_ops_fd(size_t n)
{
    return 4ul * n + 1ul;
}

unsigned long psdrx_pcpa_ops_fd_cal(size_t n)
{
    return 5ul * n + 9ul;
}

unsigned long psdrx_pcpa_ops_ls(size_t n, size_t m)
{
    return 2ul * n + 2ul * n * m + 3ul * m + 40ul;
}

/* ---------------------------------------------------------------- LS */
void psdrx_pcpa_cal_free(psdrx_pcpa_cal *cal)
{
    if (!cal)
        return;
    free(cal->r);
    free(cal->rt);
    free(cal->fd_corr);
    free(cal->rr);
    free(cal->rb);
    free(cal->bb);
    free(cal->d);
    memset(cal, 0, sizeof *cal);
}

psdrx_pcpa_status psdrx_pcpa_cal_init(psdrx_pcpa_cal *cal, size_t n, size_t m, const double *r)
{
    if (!cal)
        return PSDRX_PCPA_E_INPUT;
    memset(cal, 0, sizeof *cal);
    if (!r || n < 3 || m < 3 || n > PSDRX_PCPA_MAX_CH || m > PSDRX_PCPA_MAX_M ||
        !all_finite(n * m, r))
        return PSDRX_PCPA_E_INPUT;
    cal->n = n;
    cal->m = m;
    cal->r = malloc(n * m * sizeof(double));
    cal->rt = malloc(n * m * sizeof(double));
    cal->fd_corr = malloc(m * sizeof(double));
    cal->rr = malloc(m * sizeof(double));
    cal->rb = malloc(m * sizeof(double));
    cal->bb = malloc(m * sizeof(double));
    cal->d = malloc((2 * m + 2) * sizeof(double));   /* d (m); fd_table's scratch at init */
    double *ec = malloc((m + 2) * sizeof(double));
    if (!cal->r || !cal->rt || !cal->fd_corr || !cal->rr || !cal->rb || !cal->bb || !cal->d ||
        !ec) {
        free(ec);
        psdrx_pcpa_cal_free(cal);
        return PSDRX_PCPA_E_NOMEM;
    }
    memcpy(cal->r, r, n * m * sizeof(double));
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < m; j++)
            cal->rt[j * n + i] = r[i * m + j];
    for (size_t j = 0; j < m; j++) {
        const double *a = cal->rt + j * n, *b = cal->rt + ((j + 1) % m) * n;
        double rr = 0.0, rb = 0.0, bb = 0.0;
        for (size_t i = 0; i < n; i++)
            rr += a[i] * a[i];
        for (size_t i = 0; i < n; i++)
            rb += a[i] * (b[i] - a[i]);
        for (size_t i = 0; i < n; i++) {
            double d = b[i] - a[i];
            bb += d * d;
        }
        if (!(rr > 0.0)) {
            free(ec);
            psdrx_pcpa_cal_free(cal);
            return PSDRX_PCPA_E_NO_SIGNAL;
        }
        cal->rr[j] = rr;
        cal->rb[j] = rb;
        cal->bb[j] = bb;
    }
    psdrx_pcpa_fd_tw_init(&cal->tw, n);
    cal->fd_ok = fd_table(cal, cal->d, ec);
    free(ec);
    return PSDRX_PCPA_OK;
}

psdrx_pcpa_status psdrx_pcpa_bearing_ls(psdrx_pcpa_cal *cal, const double *psi_in,
                                        psdrx_pcpa_ls_result *out)
{
    if (!cal || !cal->r || !psi_in || !out || !all_finite(cal->n, psi_in))
        return PSDRX_PCPA_E_INPUT;
    const size_t n = cal->n, m = cal->m;
    double ps[PSDRX_PCPA_MAX_CH];
    int ex = unit_scale(n, psi_in, ps);
    const double *psi = ps;
    double pp = 0.0;
    for (size_t i = 0; i < n; i++)
        pp += psi[i] * psi[i];
    if (!(pp > 0.0))
        return PSDRX_PCPA_E_NO_SIGNAL;
    double *d = cal->d;
    size_t m0 = 0;
    double emin = INFINITY;
    for (size_t j = 0; j < m; j++) {
        const double *col = cal->rt + j * n;    /* contiguous: column j of R */
        double s = 0.0;
        for (size_t i = 0; i < n; i++)
            s += col[i] * psi[i];
        d[j] = s;
    }
    for (size_t j = 0; j < m; j++) {
        double e = cal->rr[j] - d[j] * d[j] / pp;
        if (e < emin) {
            emin = e;
            m0 = j;
        }
    }
    double best_e = emin, best_t = 0.0;
    size_t best_j = m0;
    size_t segs[2] = {(m0 + m - 1) % m, m0};
    for (int s = 0; s < 2; s++) {
        size_t j = segs[s], jn = (j + 1) % m;
        double bp = d[jn] - d[j];
        double c2 = cal->bb[j] - bp * bp / pp;
        double c1 = 2.0 * (cal->rb[j] - d[j] * bp / pp);
        double c0 = cal->rr[j] - d[j] * d[j] / pp;
        double t;
        if (c2 > 0.0)
            t = fmin(fmax(-c1 / (2.0 * c2), 0.0), 1.0);
        else
            t = (c1 >= 0.0) ? 0.0 : 1.0;
        double et = c0 + c1 * t + c2 * t * t;
        if (et < best_e) {
            best_e = et;
            best_j = j;
            best_t = t;
        }
    }
    size_t jn = (best_j + 1) % m;
    double dt = d[best_j] + best_t * (d[jn] - d[best_j]);
    double rt2 = cal->rr[best_j] + 2.0 * best_t * cal->rb[best_j] +
                 best_t * best_t * cal->bb[best_j];
    out->bearing_deg = psdrx_pcpa_wrap_deg(((double)best_j + best_t) * 360.0 / (double)m);
    out->m0 = m0;
    out->grid_deg = psdrx_pcpa_wrap_deg((double)m0 * 360.0 / (double)m);
    out->lambda = ldexp(dt / pp, -ex);
    out->residual = rt2 > 0.0 ? best_e / rt2 : NAN;
    return PSDRX_PCPA_OK;
}

/* ---------------------------------------------------------------- calibration builder */
typedef struct {
    long long key;
    size_t idx;
} cap_key;

static int cmp_key(const void *a, const void *b)
{
    const cap_key *x = a, *y = b;
    if (x->key != y->key)
        return x->key < y->key ? -1 : 1;
    return x->idx < y->idx ? -1 : (x->idx > y->idx);
}

psdrx_pcpa_status psdrx_pcpa_build_calibration(size_t n, size_t j, const double *bearing_deg,
                                               const double *v, size_t m, double max_gap_deg,
                                               double *r_out, double *gap_deg)
{
    if (!bearing_deg || !v || !r_out || n < 3 || n > PSDRX_PCPA_MAX_CH || m < 3 ||
        m > PSDRX_PCPA_MAX_M || j == 0 || !isfinite(max_gap_deg))
        return PSDRX_PCPA_E_INPUT;
    if (!all_finite(j, bearing_deg) || !all_finite(j * n, v))
        return PSDRX_PCPA_E_INPUT;
    cap_key *keys = malloc(j * sizeof *keys);
    double *ang = malloc((j + 1) * sizeof(double));
    double *mean = malloc((j + 1) * n * sizeof(double));
    if (!keys || !ang || !mean) {
        free(keys);
        free(ang);
        free(mean);
        return PSDRX_PCPA_E_NOMEM;
    }
    for (size_t i = 0; i < j; i++) {
        double a = pymod(bearing_deg[i], 360.0);
        long long k = (long long)nearbyint(a * 1e6);
        k %= 360000000LL;
        keys[i].key = k;
        keys[i].idx = i;
    }
    qsort(keys, j, sizeof *keys, cmp_key);
    /* group equal keys; within a group sum in input order (stable by idx) */
    size_t u = 0;
    for (size_t i = 0; i < j;) {
        size_t e = i;
        while (e < j && keys[e].key == keys[i].key)
            e++;
        ang[u] = (double)keys[i].key / 1e6;
        for (size_t c = 0; c < n; c++) {
            double s = 0.0;
            for (size_t q = i; q < e; q++)
                s += v[keys[q].idx * n + c];
            mean[u * n + c] = s / (double)(e - i);
        }
        u++;
        i = e;
    }
    free(keys);
    psdrx_pcpa_status st = PSDRX_PCPA_OK;
    if (u < 3) {
        st = PSDRX_PCPA_E_TOO_FEW;
        goto done;
    }
    double gmax = -1.0;
    for (size_t i = 0; i < u; i++) {
        double nx = (i + 1 < u) ? ang[i + 1] : ang[0] + 360.0;
        double g = nx - ang[i];
        if (g > gmax)
            gmax = g;
    }
    if (gap_deg)
        *gap_deg = gmax;
    if (gmax > max_gap_deg) {
        st = PSDRX_PCPA_E_CALIB_GAP;
        goto done;
    }
    ang[u] = ang[0] + 360.0;
    memcpy(&mean[u * n], &mean[0], n * sizeof(double));
    double mx = -INFINITY;
    for (size_t col = 0; col < m; col++) {
        double phi = (double)col * 360.0 / (double)m;
        if (phi < ang[0])
            phi += 360.0;
        /* searchsorted(ang_ext, phi, side="right") - 1, clamped to [0, u-1] */
        size_t lo = 0, hi = u + 1;
        while (lo < hi) {
            size_t mid = (lo + hi) / 2;
            if (ang[mid] <= phi)
                lo = mid + 1;
            else
                hi = mid;
        }
        size_t i = lo == 0 ? 0 : lo - 1;
        if (i > u - 1)
            i = u - 1;
        double w = (phi - ang[i]) / (ang[i + 1] - ang[i]);
        for (size_t c = 0; c < n; c++) {
            double val = mean[i * n + c] + w * (mean[(i + 1) * n + c] - mean[i * n + c]);
            r_out[c * m + col] = val;
            if (val > mx)
                mx = val;
        }
    }
    if (!(mx > 0.0)) {
        st = PSDRX_PCPA_E_NO_SIGNAL;
        goto done;
    }
    for (size_t q = 0; q < n * m; q++)
        r_out[q] /= mx;
done:
    free(ang);
    free(mean);
    return st;
}

/* ---------------------------------------------------------------- locate */
static double resid(double bx, double by, double beta, double x, double y, double psi)
{
    double th = atan2(by - y, bx - x);
    return pymod(th - psi - beta + M_PI, 2.0 * M_PI) - M_PI;
}

/* solve a 3x3 system by Gaussian elimination with partial pivoting; 0 if singular */
static int solve3(double a[3][3], double b[3], double x[3])
{
    for (int c = 0; c < 3; c++) {
        int p = c;
        for (int r = c + 1; r < 3; r++)
            if (fabs(a[r][c]) > fabs(a[p][c]))
                p = r;
        if (a[p][c] == 0.0)
            return 0;
        if (p != c) {
            for (int k = 0; k < 3; k++) {
                double t = a[c][k];
                a[c][k] = a[p][k];
                a[p][k] = t;
            }
            double t = b[c];
            b[c] = b[p];
            b[p] = t;
        }
        for (int r = c + 1; r < 3; r++) {
            double f = a[r][c] / a[c][c];
            for (int k = c; k < 3; k++)
                a[r][k] -= f * a[c][k];
            b[r] -= f * b[c];
        }
    }
    for (int r = 2; r >= 0; r--) {
        double s = b[r];
        for (int k = r + 1; k < 3; k++)
            s -= a[r][k] * x[k];
        x[r] = s / a[r][r];
    }
    return 1;
}

psdrx_pcpa_status psdrx_pcpa_locate(size_t k, const double *bx, const double *by,
                                    const double *bearing_deg, psdrx_pcpa_pose *out)
{
    if (!bx || !by || !bearing_deg || !out || k > PSDRX_PCPA_MAX_BEACONS)
        return PSDRX_PCPA_E_INPUT;
    if (!all_finite(k, bx) || !all_finite(k, by) || !all_finite(k, bearing_deg))
        return PSDRX_PCPA_E_INPUT;
    if (k < 3)
        return PSDRX_PCPA_E_TOO_FEW;
    double u[PSDRX_PCPA_MAX_BEACONS], v[PSDRX_PCPA_MAX_BEACONS], beta[PSDRX_PCPA_MAX_BEACONS];
    double cx = 0.0, cy = 0.0;
    for (size_t i = 0; i < k; i++) {
        cx += bx[i];
        cy += by[i];
    }
    cx /= (double)k;
    cy /= (double)k;
    double sxx = 0.0, syy = 0.0, sxy = 0.0;
    for (size_t i = 0; i < k; i++) {
        u[i] = bx[i] - cx;
        v[i] = by[i] - cy;
    }
    for (size_t i = 0; i < k; i++) {
        sxx += u[i] * u[i];
        syy += v[i] * v[i];
        sxy += u[i] * v[i];
    }
    double scale = sqrt((sxx + syy) / (double)k);
    double tr = sxx + syy, det = sxx * syy - sxy * sxy;
    double lmin = tr / 2.0 - sqrt(fmax(tr * tr / 4.0 - det, 0.0));
    double lmax = tr - lmin;
    if (!(scale > 0.0) || lmin <= (COLLINEAR_REL * COLLINEAR_REL) * lmax)
        return PSDRX_PCPA_E_COLLINEAR;
    double ata[16] = {0};
    for (size_t i = 0; i < k; i++) {
        u[i] /= scale;
        v[i] /= scale;
        beta[i] = bearing_deg[i] * (M_PI / 180.0);
        double cb = cos(beta[i]), sb = sin(beta[i]);
        double row[4] = {u[i] * sb - v[i] * cb, u[i] * cb + v[i] * sb, cb, sb};
        for (int a = 0; a < 4; a++)
            for (int b = 0; b < 4; b++)
                ata[a * 4 + b] += row[a] * row[b];
    }
    double w4[4];
    if (LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'V', 'U', 4, ata, 4, w4) != 0)
        return PSDRX_PCPA_E_DEGENERATE;
    double c = ata[0], s = ata[4], p = ata[8], q = ata[12]; /* column 0 */
    double nrm = hypot(c, s);
    if (nrm < 1e-12)
        return PSDRX_PCPA_E_DEGENERATE;
    c /= nrm;
    s /= nrm;
    p /= nrm;
    q /= nrm;
    double x = -s * p - c * q, y = c * p - s * q, psi = atan2(s, c);
    double sc = 0.0;
    for (size_t i = 0; i < k; i++)
        sc += cos(resid(u[i], v[i], beta[i], x, y, psi));
    if (sc < 0.0)
        psi += M_PI;
    int it = 0, converged = 0;
    for (it = 1; it <= GN_MAX_ITER; it++) {
        double jtj[3][3] = {{0}}, jtr[3] = {0};
        for (size_t i = 0; i < k; i++) {
            double dx = u[i] - x, dy = v[i] - y, d2 = dx * dx + dy * dy;
            if (d2 < 1e-24)
                return PSDRX_PCPA_E_DEGENERATE;
        }
        for (size_t i = 0; i < k; i++) {
            double dx = u[i] - x, dy = v[i] - y, d2 = dx * dx + dy * dy;
            double jr[3] = {dy / d2, -dx / d2, -1.0};
            double r = resid(u[i], v[i], beta[i], x, y, psi);
            for (int a = 0; a < 3; a++) {
                for (int b = 0; b < 3; b++)
                    jtj[a][b] += jr[a] * jr[b];
                jtr[a] += jr[a] * r;
            }
        }
        double rhs[3] = {-jtr[0], -jtr[1], -jtr[2]}, step[3];
        if (!solve3(jtj, rhs, step))
            return PSDRX_PCPA_E_DEGENERATE;
        x += step[0];
        y += step[1];
        psi += step[2];
        if (fmax(fmax(fabs(step[0]), fabs(step[1])), fabs(step[2])) < GN_TOL) {
            converged = 1;
            break;
        }
    }
    if (it > GN_MAX_ITER)
        it = GN_MAX_ITER;
    double jtj[9] = {0}, ssr = 0.0;
    for (size_t i = 0; i < k; i++) {
        double dx = u[i] - x, dy = v[i] - y, d2 = dx * dx + dy * dy;
        double jr[3] = {dy / d2, -dx / d2, -1.0};
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                jtj[a * 3 + b] += jr[a] * jr[b];
        double r = resid(u[i], v[i], beta[i], x, y, psi);
        ssr += r * r;
    }
    double w3[3];
    double cond = INFINITY;
    if (LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'N', 'U', 3, jtj, 3, w3) == 0 && w3[0] > 0.0)
        cond = sqrt(w3[2] / w3[0]);
    out->x = x * scale + cx;
    out->y = y * scale + cy;
    out->heading_deg = psdrx_pcpa_wrap_deg(psi * (180.0 / M_PI));
    out->rms_deg = sqrt(ssr / (double)k) * (180.0 / M_PI);
    out->cond = cond;
    out->iterations = it;
    if (!(cond <= COND_MAX))
        return PSDRX_PCPA_E_DEGENERATE;
    if (!converged)
        return PSDRX_PCPA_E_NO_CONVERGENCE;
    return PSDRX_PCPA_OK;
}

psdrx_pcpa_status psdrx_pcpa_locate_ransac(size_t k, const double *bx, const double *by,
                                           const double *bearing_deg, double inlier_deg,
                                           psdrx_pcpa_pose *out, unsigned char *inliers)
{
    if (!bx || !by || !bearing_deg || !out || !(inlier_deg > 0.0) ||
        k > PSDRX_PCPA_MAX_BEACONS)
        return PSDRX_PCPA_E_INPUT;
    if (!all_finite(k, bx) || !all_finite(k, by) || !all_finite(k, bearing_deg))
        return PSDRX_PCPA_E_INPUT;
    if (k <= 3) {
        psdrx_pcpa_status st = psdrx_pcpa_locate(k, bx, by, bearing_deg, out);
        if (inliers)
            for (size_t i = 0; i < k; i++)
                inliers[i] = st == PSDRX_PCPA_OK;
        return st;
    }
    int have = 0;
    size_t best_cnt = 0;
    double best_sse = 0.0;
    unsigned char best_in[PSDRX_PCPA_MAX_BEACONS] = {0};
    for (size_t a = 0; a < k; a++)
        for (size_t b = a + 1; b < k; b++)
            for (size_t c = b + 1; c < k; c++) {
                double tx[3] = {bx[a], bx[b], bx[c]}, ty[3] = {by[a], by[b], by[c]};
                double tb[3] = {bearing_deg[a], bearing_deg[b], bearing_deg[c]};
                psdrx_pcpa_pose sol;
                if (psdrx_pcpa_locate(3, tx, ty, tb, &sol) != PSDRX_PCPA_OK)
                    continue;
                size_t cnt = 0;
                double sse = 0.0;
                unsigned char in[PSDRX_PCPA_MAX_BEACONS];
                for (size_t i = 0; i < k; i++) {
                    double r = psdrx_pcpa_wrap_deg(
                        atan2(by[i] - sol.y, bx[i] - sol.x) * (180.0 / M_PI) -
                        sol.heading_deg - bearing_deg[i]);
                    in[i] = fabs(r) < inlier_deg;
                    if (in[i]) {
                        cnt++;
                        sse += r * r;
                    }
                }
                /* score (cnt, -sse), strictly better */
                if (!have || cnt > best_cnt || (cnt == best_cnt && -sse > -best_sse)) {
                    have = 1;
                    best_cnt = cnt;
                    best_sse = sse;
                    memcpy(best_in, in, k);
                }
            }
    if (!have) {
        psdrx_pcpa_status st = psdrx_pcpa_locate(k, bx, by, bearing_deg, out);
        if (inliers)
            memset(inliers, 0, k);
        return st == PSDRX_PCPA_OK ? PSDRX_PCPA_E_NO_CONSENSUS : st;
    }
    if (best_cnt < 3) {
        if (inliers)
            memset(inliers, 0, k);
        return PSDRX_PCPA_E_NO_CONSENSUS;
    }
    double sx[PSDRX_PCPA_MAX_BEACONS], sy[PSDRX_PCPA_MAX_BEACONS], sb[PSDRX_PCPA_MAX_BEACONS];
    size_t ns = 0;
    for (size_t i = 0; i < k; i++)
        if (best_in[i]) {
            sx[ns] = bx[i];
            sy[ns] = by[i];
            sb[ns] = bearing_deg[i];
            ns++;
        }
    if (inliers)
        memcpy(inliers, best_in, k);
    return psdrx_pcpa_locate(ns, sx, sy, sb, out);
}
