/* psdrx calibration: plane from a template (seed eq 6-12) and electrical gains/offsets.
 * The SVDs use LAPACKE_dgesvd (reference LAPACK via Debian's liblapacke). */
#include "psdrx/core.h"
#include "psdrx/intrinsics.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* the Hartley normalisation of p as a matrix T: [[s, 0, -s cx], [0, s, -s cy], [0, 0, 1]] */
static psdrx_status hartley(size_t n, const double (*p)[2], double T[3][3])
{
    double s, cx, cy;
    psdrx_status st = psdrx_dlt_norm(n, p, &s, &cx, &cy);
    if (st != PSDRX_OK)
        return st;
    memset(T, 0, sizeof(double[3][3]));
    T[0][0] = s;
    T[0][2] = -s * cx;
    T[1][1] = s;
    T[1][2] = -s * cy;
    T[2][2] = 1.0;
    return PSDRX_OK;
}

double psdrx_spread_ratio(size_t n, const double (*p)[2])
{
    double mx = 0.0, my = 0.0, sxx = 0.0, syy = 0.0, sxy = 0.0;
    for (size_t i = 0; i < n; i++) {
        mx += p[i][0];
        my += p[i][1];
    }
    mx /= (double)n;
    my /= (double)n;
    for (size_t i = 0; i < n; i++) {
        double dx = p[i][0] - mx, dy = p[i][1] - my;
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    double tr = sxx + syy, det = sxx * syy - sxy * sxy;
    double disc = sqrt(fmax(tr * tr / 4.0 - det, 0.0));
    double l1 = tr / 2.0 + disc, l2 = tr / 2.0 - disc;
    return l1 > 0.0 ? l2 / l1 : 0.0;
}

static void mat3_mul(const double a[3][3], const double b[3][3], double c[3][3])
{
    double r[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
    memcpy(c, r, sizeof r);
}

static double det3(const double a[3][3])
{
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
           a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
}

psdrx_status psdrx_calibrate_plane(const psdrx_lens *lens, size_t n,
                                   const double (*txy)[2], const double (*ixy)[2],
                                   psdrx_plane_cal *out)
{
    if (n < PSDRX_PLANE_MIN_POINTS)
        return PSDRX_E_TOO_FEW;
    if (!(lens->f_mm > 0.0) || !isfinite(lens->f_mm))
        return PSDRX_E_PARAM;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(txy[i][0]) || !isfinite(txy[i][1]) || !isfinite(ixy[i][0]) ||
            !isfinite(ixy[i][1]))
            return PSDRX_E_NONFINITE;

    psdrx_status st = PSDRX_OK;
    double (*u)[2] = malloc(n * sizeof *u);
    double *a = malloc(2 * n * 9 * sizeof *a);
    double *b = malloc(n * 4 * sizeof *b);
    if (!u || !a || !b) {
        st = PSDRX_E_PARAM;
        goto done;
    }
    for (size_t i = 0; i < n; i++) {
        st = psdrx_undistort(lens, ixy[i][0], ixy[i][1], &u[i][0], &u[i][1]);
        if (st != PSDRX_OK)
            goto done;
    }
    if (sqrt(psdrx_spread_ratio(n, txy)) <= 1e-9 || sqrt(psdrx_spread_ratio(n, ixy)) <= 1e-9) {
        st = PSDRX_E_DEGENERATE;
        goto done;
    }

    /* eq 6: normalised DLT */
    double Tt[3][3], Ti[3][3];
    if ((st = hartley(n, txy, Tt)) != PSDRX_OK || (st = hartley(n, (const double (*)[2])u, Ti)))
        goto done;
    for (size_t i = 0; i < n; i++)
        psdrx_dlt_rows(a, i, Tt[0][0] * txy[i][0] + Tt[0][2], Tt[1][1] * txy[i][1] + Tt[1][2],
                       Ti[0][0] * u[i][0] + Ti[0][2], Ti[1][1] * u[i][1] + Ti[1][2]);
    double Hn[3][3], H[3][3];
    if ((st = psdrx_dlt_solve(n, a, Hn)) != PSDRX_OK)
        goto done;
    /* H = Ti^-1 Hn Tt */
    double Tiinv[3][3] = {{1.0 / Ti[0][0], 0, -Ti[0][2] / Ti[0][0]},
                          {0, 1.0 / Ti[1][1], -Ti[1][2] / Ti[1][1]},
                          {0, 0, 1}};
    mat3_mul(Hn, Tt, H);
    mat3_mul(Tiinv, H, H);

    /* eq 7-10: B = A^-1 H, lambda = 1 / |A^-1 m1|, sign so the template is in front */
    const double f = lens->f_mm, fy = psdrx_lens_fy(lens), cx = lens->cx_mm, cy = lens->cy_mm;
    double B[3][3];
    for (int j = 0; j < 3; j++) {
        B[0][j] = (H[0][j] - cx * H[2][j]) / f;
        B[1][j] = (H[1][j] - cy * H[2][j]) / fy;
        B[2][j] = H[2][j];
    }
    double n1 = sqrt(B[0][0] * B[0][0] + B[1][0] * B[1][0] + B[2][0] * B[2][0]);
    if (!(n1 > 0.0)) {
        st = PSDRX_E_DEGENERATE;
        goto done;
    }
    double lam = 1.0 / n1;
    if (lam * B[2][2] < 0.0)
        lam = -lam;
    double r1v[3], r2v[3], r3v[3], t[3];
    for (int i = 0; i < 3; i++) {
        r1v[i] = lam * B[i][0];
        r2v[i] = lam * B[i][1];
        t[i] = lam * B[i][2];
    }
    if (!(t[2] > 0.0)) {
        st = PSDRX_E_BEHIND;
        goto done;
    }
    r3v[0] = r1v[1] * r2v[2] - r1v[2] * r2v[1];
    r3v[1] = r1v[2] * r2v[0] - r1v[0] * r2v[2];
    r3v[2] = r1v[0] * r2v[1] - r1v[1] * r2v[0];

    /* re-orthonormalise: Q = U S V^T -> R = U V^T (det +1) */
    double q[9], sq[3], uq[9], vq[9], sup2[2];
    for (int i = 0; i < 3; i++) {
        q[i * 3 + 0] = r1v[i];
        q[i * 3 + 1] = r2v[i];
        q[i * 3 + 2] = r3v[i];
    }
    lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', 3, 3, q, 3, sq, uq, 3, vq, 3, sup2);
    if (info != 0) {
        st = PSDRX_E_LAPACK;
        goto done;
    }
    if (!(sq[2] > 1e-12 * sq[0])) {
        st = PSDRX_E_DEGENERATE;
        goto done;
    }
    double R[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            R[i][j] = uq[i * 3 + 0] * vq[0 * 3 + j] + uq[i * 3 + 1] * vq[1 * 3 + j] +
                      uq[i * 3 + 2] * vq[2 * 3 + j];
    if (det3((const double (*)[3])R) < 0.0) {
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                R[i][j] -= 2.0 * uq[i * 3 + 2] * vq[2 * 3 + j];
    }

    /* Levenberg-Marquardt refinement of R, t over the reprojection error */
    double cov6[6][6], s2 = NAN;
    if ((st = psdrx_refine_pose(lens, n, txy, (const double (*)[2])u, R, t, cov6, &s2)) !=
        PSDRX_OK)
        goto done;

    /* eq 11: template points in the receiver frame; eq 12: plane by SVD */
    for (size_t i = 0; i < n; i++) {
        for (int k = 0; k < 3; k++)
            b[i * 4 + k] = R[k][0] * txy[i][0] + R[k][1] * txy[i][1] + t[k];
        b[i * 4 + 3] = 1.0;
    }
    double s4[4], vt4[16], sup4[3];
    info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', (lapack_int)n, 4, b, 4, s4, NULL, 1, vt4,
                          4, sup4);
    if (info != 0) {
        st = PSDRX_E_LAPACK;
        goto done;
    }
    psdrx_plane pl = {{vt4[12], vt4[13], vt4[14], vt4[15]}};
    if ((st = psdrx_plane_normalise(&pl)) != PSDRX_OK)
        goto done;

    /* residual: re-intersect each impact ray with the plane, back into template coords */
    double ss = 0.0, mx = 0.0, sr = 0.0;
    for (size_t i = 0; i < n; i++) {
        double P[3];
        st = psdrx_intersect(&pl, (u[i][0] - cx) / f, (u[i][1] - cy) / fy, P);
        if (st != PSDRX_OK)
            goto done;
        double d[3] = {P[0] - t[0], P[1] - t[1], P[2] - t[2]};
        double qx = R[0][0] * d[0] + R[1][0] * d[1] + R[2][0] * d[2];
        double qy = R[0][1] * d[0] + R[1][1] * d[1] + R[2][1] * d[2];
        double e = hypot(qx - txy[i][0], qy - txy[i][1]);
        ss += e * e;
        if (e > mx)
            mx = e;
        /* reprojection of the eq-11 point with K */
        double Pi[3];
        for (int k = 0; k < 3; k++)
            Pi[k] = R[k][0] * txy[i][0] + R[k][1] * txy[i][1] + t[k];
        double px = cx + f * Pi[0] / Pi[2], py = cy + fy * Pi[1] / Pi[2];
        sr += (px - u[i][0]) * (px - u[i][0]) + (py - u[i][1]) * (py - u[i][1]);
    }

    memcpy(out->plane, pl.abcd, sizeof pl.abcd);
    memcpy(out->R, R, sizeof R);
    memcpy(out->t, t, sizeof t);
    double h22 = H[2][2];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            out->H[i][j] = fabs(h22) > 1e-300 ? H[i][j] / h22 : H[i][j];
    out->rms_residual_mm = sqrt(ss / (double)n);
    out->max_residual_mm = mx;
    out->rms_reproj_mm = sqrt(sr / (double)n);
    psdrx_plane_sigma(n, txy, (const double (*)[3])R, t, (const double (*)[6])cov6, s2,
                      &out->sigma_centre_mm, &out->sigma_edge_mm);
    st = PSDRX_OK;
done:
    free(u);
    free(a);
    free(b);
    return st;
}

/* channel c of n records: mean, variance (two-pass, ddof 0 as numpy's var) and mean square */
static void channel_moments(size_t n, const double (*x)[PSDRX_NCH], int c, double *mean,
                            double *var, double *msq)
{
    double m = 0.0, v = 0.0, ms = 0.0;
    for (size_t i = 0; i < n; i++)
        m += x[i][c];
    m /= (double)n;
    for (size_t i = 0; i < n; i++) {
        v += (x[i][c] - m) * (x[i][c] - m);
        ms += x[i][c] * x[i][c];
    }
    *mean = m;
    *var = v / (double)n;
    *msq = ms / (double)n;
}

psdrx_status psdrx_electrical_from_captures(size_t nd, const double (*dark)[PSDRX_NCH],
                                            size_t nf, const double (*flat)[PSDRX_NCH],
                                            psdrx_capture_mode mode, psdrx_electrical *out,
                                            double noise_var[PSDRX_NCH])
{
    if (nd < 2 || nf < 2)
        return PSDRX_E_TOO_FEW;
    if ((unsigned)mode > PSDRX_CAPTURE_RMS)
        return PSDRX_E_PARAM;
    for (size_t i = 0; i < nd; i++)
        for (int c = 0; c < PSDRX_NCH; c++)
            if (!isfinite(dark[i][c]))
                return PSDRX_E_NONFINITE;
    for (size_t i = 0; i < nf; i++)
        for (int c = 0; c < PSDRX_NCH; c++)
            if (!isfinite(flat[i][c]))
                return PSDRX_E_NONFINITE;
    double F[PSDRX_NCH], md[PSDRX_NCH], vd[PSDRX_NCH], msd[PSDRX_NCH], meanF = 0.0;
    for (int c = 0; c < PSDRX_NCH; c++) {
        double m, v, ms, mf, vf, msf;
        channel_moments(nd, dark, c, &m, &v, &ms);
        channel_moments(nf, flat, c, &mf, &vf, &msf);
        md[c] = m;
        vd[c] = v;
        msd[c] = ms;
        if (mode == PSDRX_CAPTURE_ADC)
            F[c] = vf - v > 0.0 ? sqrt(vf - v) : 0.0;
        else if (mode == PSDRX_CAPTURE_LINEAR)
            F[c] = mf - m;
        else
            F[c] = msf - ms > 0.0 ? sqrt(msf - ms) : 0.0;
        if (!(F[c] > 0.0))
            return PSDRX_E_SUM;
        meanF += F[c];
    }
    meanF /= PSDRX_NCH;
    /* a result the config loader would refuse is a calibration error here: a mean or
     * variance that overflowed (values near 1e308), or a gain outside the config's range */
    psdrx_electrical e;
    for (int c = 0; c < PSDRX_NCH; c++) {
        e.gain[c] = meanF / F[c];
        e.offset[c] = mode == PSDRX_CAPTURE_RMS ? 0.0 : md[c];
        e.noise_floor[c] = mode == PSDRX_CAPTURE_RMS ? sqrt(msd[c]) : 0.0;
        if (!isfinite(meanF) || !isfinite(e.gain[c]) || !isfinite(e.offset[c]) ||
            !isfinite(e.noise_floor[c]) || !isfinite(vd[c]))
            return PSDRX_E_NONFINITE;
        if (!(e.gain[c] >= 1e-12 && e.gain[c] <= 1e12) || fabs(e.offset[c]) > 1e20 ||
            e.noise_floor[c] > 1e20)
            return PSDRX_E_DEGENERATE;
    }
    *out = e;
    for (int c = 0; c < PSDRX_NCH && noise_var; c++)
        noise_var[c] = vd[c];
    return PSDRX_OK;
}
