/* psdrx core math (see include/psdrx/core.h for the contract). */
#include "psdrx/core.h"

#include <float.h>
#include <math.h>

static const char *const status_names[PSDRX_STATUS_COUNT] = {
    [PSDRX_OK] = "ok",
    [PSDRX_E_NONFINITE] = "non_finite",
    [PSDRX_E_SUM] = "sum_not_positive",
    [PSDRX_E_OFF_SENSOR] = "off_sensor",
    [PSDRX_E_UNDISTORT] = "not_undistortable",
    [PSDRX_E_PARALLEL] = "ray_misses_plane",
    [PSDRX_E_BEHIND] = "plane_behind_receiver",
    [PSDRX_E_TOO_FEW] = "too_few_points",
    [PSDRX_E_DEGENERATE] = "degenerate",
    [PSDRX_E_LAPACK] = "svd_failed",
    [PSDRX_E_PARAM] = "bad_parameter",
};

static const char *const status_messages[PSDRX_STATUS_COUNT] = {
    [PSDRX_OK] = "ok",
    [PSDRX_E_NONFINITE] = "an input value is NaN or infinite",
    [PSDRX_E_SUM] = "the sum of the four calibrated electrode values is not positive (no signal)",
    [PSDRX_E_OFF_SENSOR] = "the impact point lies outside the PSD active area",
    [PSDRX_E_UNDISTORT] = "the measured radius is beyond what the lens distortion model reaches",
    [PSDRX_E_PARALLEL] = "the ray is parallel to the plane and misses it",
    [PSDRX_E_BEHIND] = "the ray meets the plane behind the receiver (Z <= 0)",
    [PSDRX_E_TOO_FEW] = "too few calibration points",
    [PSDRX_E_DEGENERATE] = "degenerate calibration points (collinear or coincident)",
    [PSDRX_E_LAPACK] = "the singular value decomposition did not converge",
    [PSDRX_E_PARAM] = "invalid parameter",
};

const char *psdrx_status_name(psdrx_status st)
{
    if ((unsigned)st >= PSDRX_STATUS_COUNT)
        return "unknown";
    return status_names[st];
}

const char *psdrx_status_message(psdrx_status st)
{
    if ((unsigned)st >= PSDRX_STATUS_COUNT)
        return "unknown status";
    return status_messages[st];
}

psdrx_status psdrx_electrical_apply(const psdrx_electrical *cal, const double raw[PSDRX_NCH],
                                    double out[PSDRX_NCH])
{
    double v[PSDRX_NCH];
    for (int i = 0; i < PSDRX_NCH; i++) {
        double r = raw[i];
        if (!isfinite(r))
            return PSDRX_E_NONFINITE;
        double n = cal->noise_floor[i];
        if (n != 0.0) {
            double p = r * r - n * n;
            r = p > 0.0 ? sqrt(p) : 0.0;
        }
        v[i] = cal->gain[i] * (r - cal->offset[i]);
        if (!isfinite(v[i]))
            return PSDRX_E_NONFINITE;
    }
    for (int i = 0; i < PSDRX_NCH; i++)
        out[i] = v[i];
    return PSDRX_OK;
}

psdrx_status psdrx_impact_point(const psdrx_psd *psd, const double v[PSDRX_NCH],
                                double *x_mm, double *y_mm)
{
    for (int i = 0; i < PSDRX_NCH; i++)
        if (!isfinite(v[i]))
            return PSDRX_E_NONFINITE;
    /* order [X1, X2, Y1, Y2] */
    double s = v[0] + v[1] + v[2] + v[3];
    if (!(s > 0.0))
        return PSDRX_E_SUM;
    double nx = (v[1] + v[2]) - (v[0] + v[3]);
    double ny = (v[1] + v[3]) - (v[0] + v[2]);
    double x = psd->lx_mm * nx / (2.0 * s);
    double y = psd->ly_mm * ny / (2.0 * s);
    if (!isfinite(x) || !isfinite(y))
        return PSDRX_E_NONFINITE;
    *x_mm = x;
    *y_mm = y;
    return PSDRX_OK;
}

#define ML_ITERS 8 /* Gauss-Newton steps (psdrx.psd.ML_ITERS) */

psdrx_status psdrx_impact_ml(const psdrx_psd *psd, const double v[PSDRX_NCH],
                             const double sigma[PSDRX_NCH], double *x_mm, double *y_mm)
{
    double x0, y0, w[PSDRX_NCH];
    psdrx_status st = psdrx_impact_point(psd, v, &x0, &y0);
    if (st != PSDRX_OK)
        return st;
    for (int k = 0; k < PSDRX_NCH; k++) {
        if (!(sigma[k] > 0.0) || !isfinite(sigma[k]))
            return PSDRX_E_PARAM;
        w[k] = 1.0 / (sigma[k] * sigma[k]);
    }
    double th[3] = {v[0] + v[1] + v[2] + v[3], 2.0 * x0 / psd->lx_mm, 2.0 * y0 / psd->ly_mm};
    for (int it = 0; it < ML_ITERS; it++) {
        const double I0 = th[0], u = th[1], q = th[2];
        /* model [X1, X2, Y1, Y2] and its derivatives by (I0, u, v) */
        const double wm[4] = {(1 - u) * (1 - q) / 4, (1 + u) * (1 + q) / 4,
                              (1 + u) * (1 - q) / 4, (1 - u) * (1 + q) / 4};
        const double du[4] = {-(1 - q) / 4, (1 + q) / 4, (1 - q) / 4, -(1 + q) / 4};
        const double dv[4] = {-(1 - u) / 4, (1 + u) / 4, -(1 + u) / 4, (1 - u) / 4};
        double A[3][3] = {{0}}, g[3] = {0};
        for (int k = 0; k < PSDRX_NCH; k++) {
            const double J[3] = {wm[k], I0 * du[k], I0 * dv[k]};
            const double r = v[k] - I0 * wm[k];
            for (int i = 0; i < 3; i++) {
                g[i] += w[k] * J[i] * r;
                for (int j = 0; j < 3; j++)
                    A[i][j] += w[k] * J[i] * J[j];
            }
        }
        /* 3 x 3 solve by Cholesky (A is symmetric positive definite for I0 > 0) */
        const double l00 = sqrt(A[0][0]);
        const double l10 = A[1][0] / l00, l20 = A[2][0] / l00;
        const double l11 = sqrt(A[1][1] - l10 * l10);
        const double l21 = (A[2][1] - l20 * l10) / l11;
        const double l22 = sqrt(A[2][2] - l20 * l20 - l21 * l21);
        if (!(l00 > 0.0) || !(l11 > 0.0) || !(l22 > 0.0))
            return PSDRX_E_NONFINITE;
        const double z0 = g[0] / l00, z1 = (g[1] - l10 * z0) / l11,
                     z2 = (g[2] - l20 * z0 - l21 * z1) / l22;
        const double d2 = z2 / l22, d1 = (z1 - l21 * d2) / l11,
                     d0 = (z0 - l10 * d1 - l20 * d2) / l00;
        th[0] += d0;
        th[1] += d1;
        th[2] += d2;
        if (fabs(d1) <= 1e-15 * (1 + fabs(th[1])) && fabs(d2) <= 1e-15 * (1 + fabs(th[2])))
            break;
    }
    const double x = psd->lx_mm * th[1] / 2.0, y = psd->ly_mm * th[2] / 2.0;
    if (!isfinite(x) || !isfinite(y))
        return PSDRX_E_NONFINITE;
    *x_mm = x;
    *y_mm = y;
    return PSDRX_OK;
}

double psdrx_lens_fy(const psdrx_lens *lens)
{
    return lens->fy_mm != 0.0 ? lens->fy_mm : lens->f_mm;
}

static int radial_only(const psdrx_lens *l)
{
    return l->p1 == 0.0 && l->p2 == 0.0 && psdrx_lens_fy(l) == l->f_mm;
}

void psdrx_psd_correct(const psdrx_psd *psd, double x, double y, double *xc, double *yc)
{
    if (!psd->has_nonlin) {
        *xc = x;
        *yc = y;
        return;
    }
    double u = 2.0 * x / psd->lx_mm, v = 2.0 * y / psd->ly_mm;
    const double *c = psd->nonlin;
    double u2 = u * u, v2 = v * v;
    /* psdrx.calib.NONLIN_BASIS order */
    *xc = x + c[0] * u2 + c[1] * v2 + c[4] * u2 * u + c[5] * u2 * v + c[6] * v2 * v;
    *yc = y + c[2] * u2 + c[3] * v2 + c[7] * u2 * u + c[8] * u2 * v + c[9] * u * v2 +
          c[10] * v2 * v;
}

/* Full model in normalised coordinates: (a, b) -> (ad, bd). */
static void distort_norm(const psdrx_lens *l, double a, double b, double *ad, double *bd)
{
    double s = a * a + b * b;
    double k = 1.0 + l->k1 * s + l->k2 * s * s;
    *ad = a * k + 2.0 * l->p1 * a * b + l->p2 * (s + 2.0 * a * a);
    *bd = b * k + l->p1 * (s + 2.0 * b * b) + 2.0 * l->p2 * a * b;
}

psdrx_status psdrx_distort(const psdrx_lens *lens, double xu, double yu, double *x, double *y)
{
    if (!isfinite(xu) || !isfinite(yu))
        return PSDRX_E_NONFINITE;
    if (!radial_only(lens)) {
        double fx = lens->f_mm, fy = psdrx_lens_fy(lens), ad, bd;
        distort_norm(lens, (xu - lens->cx_mm) / fx, (yu - lens->cy_mm) / fy, &ad, &bd);
        *x = lens->cx_mm + fx * ad;
        *y = lens->cy_mm + fy * bd;
        return PSDRX_OK;
    }
    double dx = xu - lens->cx_mm, dy = yu - lens->cy_mm;
    double s = (dx * dx + dy * dy) / (lens->f_mm * lens->f_mm);
    double k = 1.0 + lens->k1 * s + lens->k2 * s * s;
    *x = lens->cx_mm + dx * k;
    *y = lens->cy_mm + dy * k;
    return PSDRX_OK;
}

static double g_dist(const psdrx_lens *l, double r)
{
    double s = r * r;
    return r * (1.0 + l->k1 * s + l->k2 * s * s);
}

static double dg_dist(const psdrx_lens *l, double r)
{
    double s = r * r;
    return 1.0 + 3.0 * l->k1 * s + 5.0 * l->k2 * s * s;
}

double psdrx_lens_max_radius(const psdrx_lens *l)
{
    /* g'(r) = 1 + 3 k1 s + 5 k2 s^2, s = r^2: smallest positive root s */
    double best = INFINITY;
    if (l->k2 != 0.0) {
        double disc = 9.0 * l->k1 * l->k1 - 20.0 * l->k2;
        if (disc >= 0.0) {
            double q = sqrt(disc);
            double r1 = (-3.0 * l->k1 - q) / (10.0 * l->k2);
            double r2 = (-3.0 * l->k1 + q) / (10.0 * l->k2);
            if (r1 > 0.0 && r1 < best)
                best = r1;
            if (r2 > 0.0 && r2 < best)
                best = r2;
        }
    } else if (l->k1 != 0.0) {
        double s = -1.0 / (3.0 * l->k1);
        if (s > 0.0)
            best = s;
    }
    return isfinite(best) ? sqrt(best) : INFINITY;
}

/* Inverse of the full model: Newton in normalised coordinates from (ad, bd), the same
 * iteration as psdrx.geometry._undistort_general. */
static psdrx_status undistort_general(const psdrx_lens *l, double x, double y, double *xu,
                                      double *yu)
{
    const double fx = l->f_mm, fy = psdrx_lens_fy(l);
    const double k1 = l->k1, k2 = l->k2, p1 = l->p1, p2 = l->p2;
    const double ad = (x - l->cx_mm) / fx, bd = (y - l->cy_mm) / fy;
    double a = ad, b = bd;
    int ok = 0;
    for (int it = 0; it < 50; it++) {
        double s = a * a + b * b;
        double k = 1.0 + k1 * s + k2 * s * s;
        double dk = 2.0 * k1 + 4.0 * k2 * s;
        double fa = a * k + 2.0 * p1 * a * b + p2 * (s + 2.0 * a * a) - ad;
        double fb = b * k + p1 * (s + 2.0 * b * b) + 2.0 * p2 * a * b - bd;
        double jaa = k + a * dk * a + 2.0 * p1 * b + 6.0 * p2 * a;
        double jab = a * dk * b + 2.0 * p1 * a + 2.0 * p2 * b;
        double jba = b * dk * a + 2.0 * p1 * a + 2.0 * p2 * b;
        double jbb = k + b * dk * b + 6.0 * p1 * b + 2.0 * p2 * a;
        double det = jaa * jbb - jab * jba;
        double da = (jbb * fa - jab * fb) / det;
        double db = (jaa * fb - jba * fa) / det;
        if (!isfinite(da) || !isfinite(db))
            break;
        a -= da;
        b -= db;
        ok = (fabs(da) <= 4.0 * DBL_EPSILON * fmax(fabs(a), 1e-300) &&
              fabs(db) <= 4.0 * DBL_EPSILON * fmax(fabs(b), 1e-300)) ||
             fabs(da) + fabs(db) == 0.0;
        if (ok)
            break;
    }
    double s = a * a + b * b;
    if (!ok || !(1.0 + 3.0 * k1 * s + 5.0 * k2 * s * s > 0.0))
        return PSDRX_E_UNDISTORT;
    *xu = l->cx_mm + fx * a;
    *yu = l->cy_mm + fy * b;
    return PSDRX_OK;
}

psdrx_status psdrx_undistort(const psdrx_lens *l, double x, double y, double *xu, double *yu)
{
    if (!isfinite(x) || !isfinite(y))
        return PSDRX_E_NONFINITE;
    if (!radial_only(l))
        return undistort_general(l, x, y, xu, yu);
    if (l->k1 == 0.0 && l->k2 == 0.0) {
        *xu = x;
        *yu = y;
        return PSDRX_OK;
    }
    double dx = x - l->cx_mm, dy = y - l->cy_mm;
    double rd = hypot(dx, dy) / l->f_mm;
    double rmax = psdrx_lens_max_radius(l);
    double hi;
    if (isfinite(rmax)) {
        if (rd > g_dist(l, rmax))
            return PSDRX_E_UNDISTORT;
        hi = rmax;
    } else {
        hi = (rd > 1e-300 ? rd : 1e-300) * 2.0;
        for (int i = 0; i < 200 && g_dist(l, hi) < rd; i++)
            hi *= 2.0;
        if (g_dist(l, hi) < rd)
            return PSDRX_E_UNDISTORT;
    }
    double lo = 0.0;
    double r = rd < hi ? rd : hi;
    for (int it = 0; it < 100; it++) {
        double f = g_dist(l, r) - rd;
        if (f < 0.0)
            lo = r;
        if (f > 0.0)
            hi = r;
        double d = dg_dist(l, r);
        double rn = r - f / d;
        if (!isfinite(rn) || rn <= lo || rn >= hi)
            rn = 0.5 * (lo + hi);
        double tol = 2.0 * DBL_EPSILON * (r > 1e-300 ? r : 1e-300);
        int done = fabs(rn - r) <= tol || f == 0.0;
        r = rn;
        if (done)
            break;
    }
    double scale = rd > 0.0 ? r / rd : 1.0;
    *xu = l->cx_mm + dx * scale;
    *yu = l->cy_mm + dy * scale;
    return PSDRX_OK;
}

psdrx_status psdrx_plane_normalise(psdrx_plane *pl)
{
    double *p = pl->abcd;
    for (int i = 0; i < 4; i++)
        if (!isfinite(p[i]))
            return PSDRX_E_NONFINITE;
    double nn = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    if (!(nn > 0.0))
        return PSDRX_E_PARAM;
    double sgn = p[3] > 0.0 ? -1.0 : 1.0;
    for (int i = 0; i < 4; i++)
        p[i] = sgn * p[i] / nn;
    return PSDRX_OK;
}

psdrx_status psdrx_intersect(const psdrx_plane *pl, double tx, double ty, double xyz[3])
{
    if (!isfinite(tx) || !isfinite(ty))
        return PSDRX_E_NONFINITE;
    const double *p = pl->abcd;
    double den = p[0] * tx + p[1] * ty + p[2];
    double ray_norm = sqrt(1.0 + tx * tx + ty * ty);
    if (fabs(den) <= 1e-12 * ray_norm)
        return PSDRX_E_PARALLEL;
    double z = -p[3] / den;
    if (!(z > 0.0))
        return PSDRX_E_BEHIND;
    xyz[0] = tx * z;
    xyz[1] = ty * z;
    xyz[2] = z;
    return PSDRX_OK;
}

psdrx_status psdrx_model_check(psdrx_model *m)
{
    const double vals[] = {m->psd.lx_mm, m->psd.ly_mm, m->lens.f_mm, m->lens.cx_mm,
                           m->lens.cy_mm, m->lens.k1, m->lens.k2, m->lens.p1, m->lens.p2,
                           m->lens.fy_mm};
    for (size_t i = 0; i < sizeof vals / sizeof vals[0]; i++)
        if (!isfinite(vals[i]))
            return PSDRX_E_NONFINITE;
    for (int i = 0; i < PSDRX_N_NONLIN; i++)
        if (!isfinite(m->psd.nonlin[i]))
            return PSDRX_E_NONFINITE;
    if (m->lens.fy_mm < 0.0)
        return PSDRX_E_PARAM;
    for (int i = 0; i < PSDRX_NCH; i++)
        if (!isfinite(m->elec.gain[i]) || !isfinite(m->elec.offset[i]) ||
            !isfinite(m->elec.noise_floor[i]))
            return PSDRX_E_NONFINITE;
    if (!(m->psd.lx_mm > 0.0) || !(m->psd.ly_mm > 0.0) || !(m->lens.f_mm > 0.0))
        return PSDRX_E_PARAM;
    for (int i = 0; i < PSDRX_NCH; i++)
        if (m->elec.noise_floor[i] < 0.0)
            return PSDRX_E_PARAM;
    return psdrx_plane_normalise(&m->plane);
}

psdrx_status psdrx_solve(const psdrx_model *m, const double raw[PSDRX_NCH], psdrx_position *out)
{
    double v[PSDRX_NCH], x, y, xu, yu, p[3];
    psdrx_status st = psdrx_electrical_apply(&m->elec, raw, v);
    if (st != PSDRX_OK)
        return st;
    if (m->estimator == PSDRX_EST_ML) {
        /* the calibrated channels' noise: the raw noise floor (equal when not given)
         * through the electrical gain */
        double sg[PSDRX_NCH];
        for (int k = 0; k < PSDRX_NCH; k++)
            sg[k] = fabs(m->elec.gain[k]) *
                    (m->elec.noise_floor[k] > 0.0 ? m->elec.noise_floor[k] : 1.0);
        st = psdrx_impact_ml(&m->psd, v, sg, &x, &y);
    } else {
        st = psdrx_impact_point(&m->psd, v, &x, &y);
    }
    if (st != PSDRX_OK)
        return st;
    /* boundary included, as the model's on_area() */
    if (fabs(x) > 0.5 * m->psd.lx_mm || fabs(y) > 0.5 * m->psd.ly_mm)
        return PSDRX_E_OFF_SENSOR;
    double xc, yc;
    psdrx_psd_correct(&m->psd, x, y, &xc, &yc);
    st = psdrx_undistort(&m->lens, xc, yc, &xu, &yu);
    if (st != PSDRX_OK)
        return st;
    double tx = (xu - m->lens.cx_mm) / m->lens.f_mm;
    double ty = (yu - m->lens.cy_mm) / psdrx_lens_fy(&m->lens);
    st = psdrx_intersect(&m->plane, tx, ty, p);
    if (st != PSDRX_OK)
        return st;
    out->x = p[0];
    out->y = p[1];
    out->z = p[2];
    out->theta_x = atan(tx);
    out->theta_y = atan(ty);
    out->impact_x = xu;
    out->impact_y = yu;
    out->meas_x = x;
    out->meas_y = y;
    return PSDRX_OK;
}
