/* psdrx intrinsic calibration (see include/psdrx/intrinsics.h; the numpy reference is
 * psdrx.calib.calibrate_intrinsics). SVDs and solves through LAPACKE. */
#include "psdrx/intrinsics.h"

#include <lapacke.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const param_names[PSDRX_INTR_MAX_PARAMS] = {
    "fx_mm", "fy_mm", "cx_mm", "cy_mm", "k1", "k2", "p1", "p2",
    "nonlin[0]", "nonlin[1]", "nonlin[2]", "nonlin[3]", "nonlin[4]", "nonlin[5]",
    "nonlin[6]", "nonlin[7]", "nonlin[8]", "nonlin[9]", "nonlin[10]"};

const char *psdrx_intr_param_name(int i)
{
    return i >= 0 && i < PSDRX_INTR_MAX_PARAMS ? param_names[i] : "unknown";
}

void psdrx_nonlin_fields(double lx, double ly, double x, double y, double bx[PSDRX_N_NONLIN],
                         double by[PSDRX_N_NONLIN])
{
    double u = 2.0 * x / lx, v = 2.0 * y / ly, u2 = u * u, v2 = v * v;
    memset(bx, 0, PSDRX_N_NONLIN * sizeof *bx);
    memset(by, 0, PSDRX_N_NONLIN * sizeof *by);
    bx[0] = u2;
    bx[1] = v2;
    by[2] = u2;
    by[3] = v2;
    bx[4] = u2 * u;
    bx[5] = u2 * v;
    bx[6] = v2 * v;
    by[7] = u2 * u;
    by[8] = u2 * v;
    by[9] = u * v2;
    by[10] = v2 * v;
}

static void say(char *why, size_t len, const char *fmt, ...)
{
    if (!why || !len)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, len, fmt, ap);
    va_end(ap);
}

/* the points span a plane: singular values of the centred points (square roots of the
 * scatter eigenvalues) not in a ratio below 1e-9 */
static int spread_ok(size_t n, const double (*p)[2])
{
    return sqrt(fmax(psdrx_spread_ratio(n, p), 0.0)) > 1e-9;
}

psdrx_status psdrx_dlt_norm(size_t n, const double (*p)[2], double *s, double *cx, double *cy)
{
    double mx = 0.0, my = 0.0, d = 0.0;
    for (size_t i = 0; i < n; i++) {
        mx += p[i][0];
        my += p[i][1];
    }
    mx /= (double)n;
    my /= (double)n;
    for (size_t i = 0; i < n; i++)
        d += hypot(p[i][0] - mx, p[i][1] - my);
    d /= (double)n;
    if (!(d > 0.0) || !isfinite(d))
        return PSDRX_E_DEGENERATE;
    *s = sqrt(2.0) / d;
    *cx = mx;
    *cy = my;
    return PSDRX_OK;
}

void psdrx_dlt_rows(double *a, size_t i, double X, double Y, double x, double y)
{
    const double r[18] = {X, Y, 1, 0, 0, 0, -x * X, -x * Y, -x,
                          0, 0, 0, X, Y, 1, -y * X, -y * Y, -y};
    memcpy(&a[2 * i * 9], r, sizeof r);
}

psdrx_status psdrx_dlt_solve(size_t n, double *a, double Hn[3][3])
{
    double s9[9], vt[81], sup[8];
    lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', (lapack_int)(2 * n), 9, a, 9,
                                     s9, NULL, 1, vt, 9, sup);
    if (info != 0)
        return PSDRX_E_LAPACK;
    if (!(s9[7] > 1e-12 * s9[0]))
        return PSDRX_E_DEGENERATE;
    for (int i = 0; i < 9; i++)
        Hn[i / 3][i % 3] = vt[8 * 9 + i];
    return PSDRX_OK;
}

/* normalised DLT homography dst ~ H src (the reference's psdrx.calib.homography) */
static psdrx_status homography(size_t n, const double (*src)[2], const double (*dst)[2],
                               double H[3][3])
{
    double Ts[3], Td[3]; /* s, cx, cy */
    psdrx_status st;
    if ((st = psdrx_dlt_norm(n, src, &Ts[0], &Ts[1], &Ts[2])) != PSDRX_OK ||
        (st = psdrx_dlt_norm(n, dst, &Td[0], &Td[1], &Td[2])) != PSDRX_OK)
        return st;
    double *a = malloc(2 * n * 9 * sizeof *a);
    if (!a)
        return PSDRX_E_PARAM;
    for (size_t i = 0; i < n; i++)
        psdrx_dlt_rows(a, i, Ts[0] * (src[i][0] - Ts[1]), Ts[0] * (src[i][1] - Ts[2]),
                       Td[0] * (dst[i][0] - Td[1]), Td[0] * (dst[i][1] - Td[2]));
    double Hn[3][3], M[3][3];
    st = psdrx_dlt_solve(n, a, Hn);
    free(a);
    if (st != PSDRX_OK)
        return st;
    /* H = Td^-1 Hn Ts, Ts = [[s,0,-s cx],[0,s,-s cy],[0,0,1]] */
    double TsM[3][3] = {{Ts[0], 0, -Ts[0] * Ts[1]}, {0, Ts[0], -Ts[0] * Ts[2]}, {0, 0, 1}};
    double TdI[3][3] = {{1.0 / Td[0], 0, Td[1]}, {0, 1.0 / Td[0], Td[2]}, {0, 0, 1}};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            M[i][j] = Hn[i][0] * TsM[0][j] + Hn[i][1] * TsM[1][j] + Hn[i][2] * TsM[2][j];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            H[i][j] = TdI[i][0] * M[0][j] + TdI[i][1] * M[1][j] + TdI[i][2] * M[2][j];
    if (!(fabs(H[2][2]) > 0.0))
        return PSDRX_E_DEGENERATE;
    double h22 = H[2][2];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            H[i][j] /= h22;
    return PSDRX_OK;
}

static double fro3(const double H[3][3])
{
    double s = 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            s += H[i][j] * H[i][j];
    return sqrt(s);
}

/* Zhang's closed form, zero skew; returns 0 when not positive definite */
static int zhang(size_t nv, const double (*Hs)[3][3], double f0, double k[4])
{
    double *V = malloc(2 * nv * 6 * sizeof *V);
    if (!V)
        return 0;
    for (size_t v = 0; v < nv; v++) {
        double h[3][3];
        for (int j = 0; j < 3; j++) {
            h[0][j] = Hs[v][0][j] / f0;
            h[1][j] = Hs[v][1][j] / f0;
            h[2][j] = Hs[v][2][j];
        }
        double nn = fro3((const double (*)[3])h);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                h[i][j] /= nn;
#define VIJ(i, j, o)                                                                           \
    do {                                                                                       \
        (o)[0] = h[0][i] * h[0][j];                                                            \
        (o)[1] = h[0][i] * h[1][j] + h[1][i] * h[0][j];                                        \
        (o)[2] = h[1][i] * h[1][j];                                                            \
        (o)[3] = h[2][i] * h[0][j] + h[0][i] * h[2][j];                                        \
        (o)[4] = h[2][i] * h[1][j] + h[1][i] * h[2][j];                                        \
        (o)[5] = h[2][i] * h[2][j];                                                            \
    } while (0)
        double v12[6], v11[6], v22[6];
        VIJ(0, 1, v12);
        VIJ(0, 0, v11);
        VIJ(1, 1, v22);
#undef VIJ
        for (int c = 0; c < 6; c++) {
            V[(2 * v) * 6 + c] = v12[c];
            V[(2 * v + 1) * 6 + c] = v11[c] - v22[c];
        }
    }
    double s[6], vt[36], sup[5];
    lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', (lapack_int)(2 * nv), 6, V, 6, s,
                                     NULL, 1, vt, 6, sup);
    free(V);
    if (info != 0)
        return 0;
    const double *b = &vt[5 * 6];
    double B11 = b[0], B12 = b[1], B22 = b[2], B13 = b[3], B23 = b[4], B33 = b[5];
    double den = B11 * B22 - B12 * B12;
    if (B11 == 0.0 || den == 0.0)
        return 0;
    double v0 = (B12 * B13 - B11 * B23) / den;
    double lam = B33 - (B13 * B13 + v0 * (B12 * B13 - B11 * B23)) / B11;
    if (!(lam / B11 > 0.0) || !(lam * B11 / den > 0.0))
        return 0;
    double a = sqrt(lam / B11), bb = sqrt(lam * B11 / den);
    double u0 = -B13 * a * a / lam;
    k[0] = a * f0;
    k[1] = bb * f0;
    k[2] = u0 * f0;
    k[3] = v0 * f0;
    return isfinite(k[0]) && isfinite(k[1]) && isfinite(k[2]) && isfinite(k[3]);
}

/* (fx, fy) with the principal point at the sensor centre (least squares, 2 unknowns) */
static int focal_fixed_centre(size_t nv, const double (*Hs)[3][3], double k[4])
{
    double ata[3] = {0, 0, 0}, atb[2] = {0, 0}; /* [a00, a01, a11] */
    for (size_t v = 0; v < nv; v++) {
        double h[3][3], nn = fro3(Hs[v]);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                h[i][j] = Hs[v][i][j] / nn;
        double rows[2][3] = {{h[0][0] * h[0][1], h[1][0] * h[1][1], -h[2][0] * h[2][1]},
                             {h[0][0] * h[0][0] - h[0][1] * h[0][1],
                              h[1][0] * h[1][0] - h[1][1] * h[1][1],
                              -(h[2][0] * h[2][0] - h[2][1] * h[2][1])}};
        for (int r = 0; r < 2; r++) {
            ata[0] += rows[r][0] * rows[r][0];
            ata[1] += rows[r][0] * rows[r][1];
            ata[2] += rows[r][1] * rows[r][1];
            atb[0] += rows[r][0] * rows[r][2];
            atb[1] += rows[r][1] * rows[r][2];
        }
    }
    double det = ata[0] * ata[2] - ata[1] * ata[1];
    if (!(fabs(det) > 0.0))
        return 0;
    double w0 = (ata[2] * atb[0] - ata[1] * atb[1]) / det;
    double w1 = (ata[0] * atb[1] - ata[1] * atb[0]) / det;
    if (!(w0 > 0.0) || !(w1 > 0.0))
        return 0;
    k[0] = 1.0 / sqrt(w0);
    k[1] = 1.0 / sqrt(w1);
    k[2] = k[3] = 0.0;
    return 1;
}

static void rodrigues(const double r[3], double R[3][3])
{
    double th = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    double K[3][3] = {{0, -r[2], r[1]}, {r[2], 0, -r[0]}, {-r[1], r[0], 0}}, K2[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            K2[i][j] = K[i][0] * K[0][j] + K[i][1] * K[1][j] + K[i][2] * K[2][j];
    double a, b;
    if (th < 1e-8) {
        a = 1.0;
        b = 0.5;
    } else {
        a = sin(th) / th;
        b = (1.0 - cos(th)) / (th * th);
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            R[i][j] = (i == j ? 1.0 : 0.0) + a * K[i][j] + b * K2[i][j];
}

static void rodrigues_inv(const double R[3][3], double r[3])
{
    double c = (R[0][0] + R[1][1] + R[2][2] - 1.0) / 2.0;
    c = c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
    double th = acos(c);
    double w[3] = {R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1]};
    if (th < 1e-8) {
        for (int i = 0; i < 3; i++)
            r[i] = 0.5 * w[i];
        return;
    }
    if (M_PI - th < 1e-4) {
        int k = 0;
        double M[3][3];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                M[i][j] = (R[i][j] + (i == j ? 1.0 : 0.0)) / 2.0;
        for (int i = 1; i < 3; i++)
            if (M[i][i] > M[k][k])
                k = i;
        double a[3], nn = 0, dot = 0;
        for (int i = 0; i < 3; i++) {
            a[i] = M[i][k] / sqrt(M[k][k]);
            nn += a[i] * a[i];
        }
        nn = sqrt(nn);
        for (int i = 0; i < 3; i++) {
            a[i] /= nn;
            dot += a[i] * w[i];
        }
        for (int i = 0; i < 3; i++)
            r[i] = th * (dot < 0 ? -a[i] : a[i]);
        return;
    }
    for (int i = 0; i < 3; i++)
        r[i] = th / (2.0 * sin(th)) * w[i];
}

static psdrx_status pose_from_h(const double H[3][3], const double k[4], double R[3][3],
                                double t[3])
{
    double B[3][3];
    for (int j = 0; j < 3; j++) {
        B[2][j] = H[2][j];
        B[1][j] = (H[1][j] - k[3] * H[2][j]) / k[1];
        B[0][j] = (H[0][j] - k[2] * H[2][j]) / k[0];
    }
    double n1 = sqrt(B[0][0] * B[0][0] + B[1][0] * B[1][0] + B[2][0] * B[2][0]);
    if (!(n1 > 0.0))
        return PSDRX_E_DEGENERATE;
    double lam = 1.0 / n1;
    if (lam * B[2][2] < 0.0)
        lam = -lam;
    double r1[3], r2[3], q[9];
    for (int i = 0; i < 3; i++) {
        r1[i] = lam * B[i][0];
        r2[i] = lam * B[i][1];
        t[i] = lam * B[i][2];
    }
    double r3[3] = {r1[1] * r2[2] - r1[2] * r2[1], r1[2] * r2[0] - r1[0] * r2[2],
                    r1[0] * r2[1] - r1[1] * r2[0]};
    for (int i = 0; i < 3; i++) {
        q[i * 3 + 0] = r1[i];
        q[i * 3 + 1] = r2[i];
        q[i * 3 + 2] = r3[i];
    }
    double s[3], u[9], vt[9], sup[2];
    if (LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', 3, 3, q, 3, s, u, 3, vt, 3, sup) != 0)
        return PSDRX_E_LAPACK;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            R[i][j] = u[i * 3] * vt[j] + u[i * 3 + 1] * vt[3 + j] + u[i * 3 + 2] * vt[6 + j];
    double det = R[0][0] * (R[1][1] * R[2][2] - R[1][2] * R[2][1]) -
                 R[0][1] * (R[1][0] * R[2][2] - R[1][2] * R[2][0]) +
                 R[0][2] * (R[1][0] * R[2][1] - R[1][1] * R[2][0]);
    if (det < 0.0)
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                R[i][j] -= 2.0 * u[i * 3 + 2] * vt[6 + j];
    return PSDRX_OK;
}

typedef struct {
    size_t n, nv;
    int nl;                     /* number of nonlinearity coefficients (0 or 11) */
    const double (*tpl)[2];
    const double (*m)[2];       /* nv * n */
    double *bx, *by;            /* (nv * n) x PSDRX_N_NONLIN */
} problem;

/* residuals of view v (2 n values) for intrinsics q (8 + nl) and pose (6) */
static void view_res(const problem *pb, size_t v, const double *q, const double *pose,
                     double *out)
{
    double R[3][3];
    rodrigues(pose, R);
    const double fx = q[0], fy = q[1], cx = q[2], cy = q[3], k1 = q[4], k2 = q[5], p1 = q[6],
                 p2 = q[7];
    for (size_t i = 0; i < pb->n; i++) {
        double X = pb->tpl[i][0], Y = pb->tpl[i][1];
        double P0 = R[0][0] * X + R[0][1] * Y + pose[3];
        double P1 = R[1][0] * X + R[1][1] * Y + pose[4];
        double P2 = R[2][0] * X + R[2][1] * Y + pose[5];
        double a = P0 / P2, b = P1 / P2, s = a * a + b * b;
        double kr = 1.0 + k1 * s + k2 * s * s;
        double ad = a * kr + 2.0 * p1 * a * b + p2 * (s + 2.0 * a * a);
        double bd = b * kr + p1 * (s + 2.0 * b * b) + 2.0 * p2 * a * b;
        size_t idx = v * pb->n + i;
        double mx = pb->m[idx][0], my = pb->m[idx][1];
        for (int j = 0; j < pb->nl; j++) {
            mx += pb->bx[idx * PSDRX_N_NONLIN + j] * q[8 + j];
            my += pb->by[idx * PSDRX_N_NONLIN + j] * q[8 + j];
        }
        out[2 * i] = mx - (cx + fx * ad);
        out[2 * i + 1] = my - (cy + fy * bd);
    }
}

static void residuals(const problem *pb, const double *p, double *r)
{
    int k = 8 + pb->nl;
    for (size_t v = 0; v < pb->nv; v++)
        view_res(pb, v, p, p + k + 6 * v, r + 2 * pb->n * v);
}

static double sumsq(const double *r, size_t m)
{
    double s = 0;
    for (size_t i = 0; i < m; i++)
        s += r[i] * r[i];
    return s;
}

/* central-difference Jacobian, row-major m x np; scratch rp, rm of m */
static void jacobian(const problem *pb, double *p, size_t np, double *J, double *rp,
                     double *rm)
{
    size_t m = 2 * pb->n * pb->nv, k = 8 + (size_t)pb->nl;
    memset(J, 0, m * np * sizeof *J);
    for (size_t j = 0; j < np; j++) {
        double h = 1e-4 * (1.0 + fabs(p[j])), p0 = p[j];
        if (j < k) {
            p[j] = p0 + h;
            residuals(pb, p, rp);
            p[j] = p0 - h;
            residuals(pb, p, rm);
            p[j] = p0;
            for (size_t i = 0; i < m; i++)
                J[i * np + j] = (rp[i] - rm[i]) / (2.0 * h);
        } else {
            size_t v = (j - k) / 6, off = 2 * pb->n * v;
            double *pose = p + k + 6 * v;
            p[j] = p0 + h;
            view_res(pb, v, p, pose, rp);
            p[j] = p0 - h;
            view_res(pb, v, p, pose, rm);
            p[j] = p0;
            for (size_t i = 0; i < 2 * pb->n; i++)
                J[(off + i) * np + j] = (rp[i] - rm[i]) / (2.0 * h);
        }
    }
}

/* A = J^T J (np x np), g = J^T r */
static void normal_eq(const double *J, const double *r, size_t m, size_t np, double *A,
                      double *g)
{
    memset(A, 0, np * np * sizeof *A);
    memset(g, 0, np * sizeof *g);
    for (size_t i = 0; i < m; i++) {
        const double *row = J + i * np;
        for (size_t a = 0; a < np; a++) {
            if (row[a] == 0.0)
                continue;
            g[a] += row[a] * r[i];
            for (size_t b = a; b < np; b++)
                A[a * np + b] += row[a] * row[b];
        }
    }
    for (size_t a = 0; a < np; a++)
        for (size_t b = 0; b < a; b++)
            A[a * np + b] = A[b * np + a];
}

/* ---------------------------------------------------------------- Levenberg-Marquardt */

/* A least-squares problem for lm_solve: m residuals res(ctx, p) of np parameters, their
 * Jacobian jac(ctx, p) (row-major m x np; p may be changed during the call and restored; rp,
 * rm: scratch of m) and the caller's scratch (pn, g, d: np; rn, rp, rm: m; J: m x np; A, Ad:
 * np x np; piv: np). */
typedef struct {
    size_t np, m;
    void (*res)(const void *ctx, const double *p, double *r);
    void (*jac)(const void *ctx, double *p, double *J, double *rp, double *rm);
    const void *ctx;
    int max_iter;
    double *pn, *rn, *rp, *rm, *J, *A, *Ad, *g, *d;
    lapack_int *piv;
} lm_problem;

/* Levenberg-Marquardt from p (r: its residuals, *cost: their sum of squares) with damping
 * lambda * diag(J^T J) (from 1e-3, x10 on a rejected or singular step, /10 down to 1e-12 on an
 * accepted one) until a step gains less than 1e-18 * cost or changes every parameter by less
 * than 1e-14 (1 + |p|), or max_iter iterations; then up to three Gauss-Newton steps to the
 * stationary point J^T r = 0, each kept only if it raises the cost by no more than rounding
 * (LM_POLISH_TOL; as the numpy reference). On return p, r and *cost are those of
 * the optimum, A = J^T J and g = J^T r at it; returns the LM iterations run. */
#define LM_POLISH_TOL 1e-9 /* relative cost rise a polish step may make (rounding) */

static int lm_solve(const lm_problem *lp, double *p, double *r, double *cost)
{
    const size_t np = lp->np, m = lp->m;
    double lam = 1e-3;
    int it;
    for (it = 1; it <= lp->max_iter; it++) {
        lp->jac(lp->ctx, p, lp->J, lp->rp, lp->rm);
        normal_eq(lp->J, r, m, np, lp->A, lp->g);
        int improved = 0;
        double cn = *cost;
        while (lam < 1e16) {
            memcpy(lp->Ad, lp->A, np * np * sizeof *lp->A);
            for (size_t a = 0; a < np; a++) {
                lp->Ad[a * np + a] += lam * lp->A[a * np + a];
                lp->d[a] = -lp->g[a];
            }
            if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, (lapack_int)np, 1, lp->Ad, (lapack_int)np,
                              lp->piv, lp->d, 1) != 0) {
                lam *= 10.0;
                continue;
            }
            for (size_t a = 0; a < np; a++)
                lp->pn[a] = p[a] + lp->d[a];
            lp->res(lp->ctx, lp->pn, lp->rn);
            cn = sumsq(lp->rn, m);
            if (cn <= *cost) {
                improved = 1;
                lam = fmax(lam / 10.0, 1e-12);
                break;
            }
            lam *= 10.0;
        }
        if (!improved)
            break;
        double dec = *cost - cn;
        memcpy(p, lp->pn, np * sizeof *p);
        memcpy(r, lp->rn, m * sizeof *r);
        *cost = cn;
        int small = 1;
        for (size_t a = 0; a < np; a++)
            if (!(fabs(lp->d[a]) <= 1e-14 * (1.0 + fabs(p[a]))))
                small = 0;
        if (dec <= 1e-18 * *cost || small)
            break;
    }
    if (it > lp->max_iter)
        it = lp->max_iter;
    for (int gn = 0; gn < 3; gn++) {
        lp->jac(lp->ctx, p, lp->J, lp->rp, lp->rm);
        normal_eq(lp->J, r, m, np, lp->A, lp->g);
        for (size_t a = 0; a < np; a++)
            lp->d[a] = -lp->g[a];
        if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, (lapack_int)np, 1, lp->A, (lapack_int)np, lp->piv,
                          lp->d, 1) != 0)
            break;
        for (size_t a = 0; a < np; a++)
            lp->pn[a] = p[a] + lp->d[a];
        lp->res(lp->ctx, lp->pn, lp->rn);
        const double cn = sumsq(lp->rn, m);
        /* a step that raises the cost beyond rounding is not the stationary point's (an
         * ill-conditioned problem still far from it): keep the LM optimum */
        if (!(cn <= *cost * (1.0 + LM_POLISH_TOL)))
            break;
        memcpy(p, lp->pn, np * sizeof *p);
        memcpy(r, lp->rn, m * sizeof *r);
        *cost = cn;
    }
    lp->jac(lp->ctx, p, lp->J, lp->rp, lp->rm);
    normal_eq(lp->J, r, m, np, lp->A, lp->g);
    return it;
}

/* lm_problem callbacks of the intrinsics fit */
static void intr_res(const void *ctx, const double *p, double *r)
{
    residuals(ctx, p, r);
}

static void intr_jac(const void *ctx, double *p, double *J, double *rp, double *rm)
{
    const problem *pb = ctx;
    jacobian(pb, p, 8 + (size_t)pb->nl + 6 * pb->nv, J, rp, rm);
}

psdrx_status psdrx_calibrate_intrinsics(size_t n, const double (*tpl)[2], size_t nv,
                                        const double (*impact)[2], double lx, double ly,
                                        int nonlin, double f0, psdrx_intrinsics *out,
                                        double *view_rms_um, double (*poses_out)[6], char *why,
                                        size_t whylen)
{
    say(why, whylen, "ok");
    if (nv < PSDRX_INTR_MIN_VIEWS) {
        say(why, whylen, "need at least %d views, got %zu", PSDRX_INTR_MIN_VIEWS, nv);
        return PSDRX_E_TOO_FEW;
    }
    if (n < PSDRX_INTR_MIN_POINTS) {
        say(why, whylen, "need at least %d template points, got %zu", PSDRX_INTR_MIN_POINTS, n);
        return PSDRX_E_TOO_FEW;
    }
    if (!(lx > 0.0) || !(ly > 0.0) || !(f0 > 0.0) || !isfinite(lx) || !isfinite(ly) ||
        !isfinite(f0)) {
        say(why, whylen, "active area and nominal focal length must be positive");
        return PSDRX_E_PARAM;
    }
    for (size_t i = 0; i < n; i++)
        if (!isfinite(tpl[i][0]) || !isfinite(tpl[i][1])) {
            say(why, whylen, "template point %zu is not finite", i);
            return PSDRX_E_NONFINITE;
        }
    for (size_t i = 0; i < n * nv; i++)
        if (!isfinite(impact[i][0]) || !isfinite(impact[i][1])) {
            say(why, whylen, "view %zu: impact of point %zu is not finite", i / n, i % n);
            return PSDRX_E_NONFINITE;
        }
    if (!spread_ok(n, tpl)) {
        say(why, whylen, "template points are collinear");
        return PSDRX_E_DEGENERATE;
    }
    for (size_t v = 0; v < nv; v++)
        if (!spread_ok(n, impact + v * n)) {
            say(why, whylen, "view %zu: impact points are collinear (template edge-on)", v);
            return PSDRX_E_DEGENERATE;
        }
    const int nl = nonlin ? PSDRX_N_NONLIN : 0;
    const size_t k = 8 + (size_t)nl, np = k + 6 * nv, m = 2 * n * nv;
    if (m <= np) {
        say(why, whylen, "%zu residuals for %zu parameters: add views or points", m, np);
        return PSDRX_E_TOO_FEW;
    }
    psdrx_status st = PSDRX_OK;
    double (*Hs)[3][3] = malloc(nv * sizeof *Hs);
    double *p = malloc(np * sizeof *p), *pn = malloc(np * sizeof *pn);
    double *r = malloc(m * sizeof *r), *rn = malloc(m * sizeof *rn);
    double *rp = malloc(m * sizeof *rp), *rm = malloc(m * sizeof *rm);
    double *J = malloc(m * np * sizeof *J);
    double *A = malloc(np * np * sizeof *A), *Ad = malloc(np * np * sizeof *Ad);
    double *g = malloc(np * sizeof *g), *d = malloc(np * sizeof *d);
    double *sv = malloc(np * sizeof *sv), *U = malloc(np * np * sizeof *U);
    double *VT = malloc(np * np * sizeof *VT), *sup = malloc(np * sizeof *sup);
    double *bx = malloc(n * nv * PSDRX_N_NONLIN * sizeof *bx);
    double *by = malloc(n * nv * PSDRX_N_NONLIN * sizeof *by);
    lapack_int *piv = malloc(np * sizeof *piv);
    if (!Hs || !p || !pn || !r || !rn || !rp || !rm || !J || !A || !Ad || !g || !d || !sv ||
        !U || !VT || !sup || !bx || !by || !piv) {
        say(why, whylen, "out of memory");
        st = PSDRX_E_PARAM;
        goto done;
    }
    for (size_t v = 0; v < nv; v++)
        if ((st = homography(n, tpl, impact + v * n, Hs[v])) != PSDRX_OK) {
            say(why, whylen, "view %zu: no homography (%s)", v, psdrx_status_name(st));
            goto done;
        }
    double k0[4];
    int init_zhang = zhang(nv, (const double (*)[3][3])Hs, f0, k0);
    if (init_zhang && !(fabs(k0[2]) < lx / 2 && fabs(k0[3]) < ly / 2 && k0[0] / k0[1] > 0.5 &&
                        k0[0] / k0[1] < 2.0))
        init_zhang = 0;
    if (!init_zhang && !focal_fixed_centre(nv, (const double (*)[3][3])Hs, k0)) {
        say(why, whylen, "degenerate views (no focal length from the homographies: views "
                         "parallel or too few orientations)");
        st = PSDRX_E_DEGENERATE;
        goto done;
    }
    memset(p, 0, np * sizeof *p);
    p[0] = k0[0];
    p[1] = k0[1];
    p[2] = k0[2];
    p[3] = k0[3];
    double nrm[3 * 64], maxang = 0.0;
    for (size_t v = 0; v < nv; v++) {
        double R[3][3], t[3];
        if ((st = pose_from_h((const double (*)[3])Hs[v], k0, R, t)) != PSDRX_OK) {
            say(why, whylen, "view %zu: no pose from the homography", v);
            goto done;
        }
        rodrigues_inv((const double (*)[3])R, p + k + 6 * v);
        memcpy(p + k + 6 * v + 3, t, sizeof t);
        if (v < 64) {
            for (int i = 0; i < 3; i++)
                nrm[3 * v + i] = R[i][2];
            for (size_t w = 0; w < v; w++) {
                double c = nrm[3 * v] * nrm[3 * w] + nrm[3 * v + 1] * nrm[3 * w + 1] +
                           nrm[3 * v + 2] * nrm[3 * w + 2];
                c = c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
                double ang = acos(c) * 180.0 / M_PI;
                if (ang > maxang)
                    maxang = ang;
            }
        }
    }
    if (maxang < PSDRX_INTR_PARALLEL_DEG) {
        say(why, whylen, "degenerate views: the template normals span only %.3g deg (parallel "
                         "views; tilt the template by >= %g deg between views, better 20-40 "
                         "deg)",
            maxang, PSDRX_INTR_PARALLEL_DEG);
        st = PSDRX_E_DEGENERATE;
        goto done;
    }
    for (size_t i = 0; i < n * nv; i++)
        psdrx_nonlin_fields(lx, ly, impact[i][0], impact[i][1], bx + i * PSDRX_N_NONLIN,
                            by + i * PSDRX_N_NONLIN);
    problem pb = {n, nv, nl, tpl, impact, bx, by};
    const lm_problem lp = {np, m, intr_res, intr_jac, &pb, 200, pn, rn, rp, rm, J, A, Ad, g, d,
                           piv};
    residuals(&pb, p, r);
    double cost = sumsq(r, m);
    const int it = lm_solve(&lp, p, r, &cost);
    /* covariance at the optimum: s^2 (J^T J)^-1 through the diagonally scaled matrix */
    for (size_t a = 0; a < np; a++) {
        sup[a] = sqrt(A[a * np + a]);
        if (!(sup[a] > 0.0)) {
            say(why, whylen, "parameter %zu has no influence on the residuals (degenerate "
                             "views)",
                a);
            st = PSDRX_E_DEGENERATE;
            goto done;
        }
    }
    double *dsc = pn; /* reuse */
    memcpy(dsc, sup, np * sizeof *dsc);
    for (size_t a = 0; a < np; a++)
        for (size_t b = 0; b < np; b++)
            Ad[a * np + b] = A[a * np + b] / (dsc[a] * dsc[b]);
    if (LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', (lapack_int)np, (lapack_int)np, Ad,
                       (lapack_int)np, sv, U, (lapack_int)np, VT, (lapack_int)np, sup) != 0) {
        st = PSDRX_E_LAPACK;
        goto done;
    }
    if (!(sv[np - 1] > 1e-12 * sv[0])) {
        say(why, whylen, "ill-conditioned fit (degenerate views: tilt the template about two "
                         "axes)");
        st = PSDRX_E_DEGENERATE;
        goto done;
    }
    double s2 = cost / (double)(m - np);
    memset(out, 0, sizeof *out);
    out->n_params = (int)k;
    for (size_t a = 0; a < k; a++) {
        /* diag of inv(As): sum_j VT[j][a]^2 / sv[j] */
        double q = 0.0;
        for (size_t j = 0; j < np; j++)
            q += VT[j * np + a] * VT[j * np + a] / sv[j];
        out->value[a] = p[a];
        out->std[a] = sqrt(s2 * q) / dsc[a];
    }
    out->lens.f_mm = p[0];
    out->lens.fy_mm = p[1];
    out->lens.cx_mm = p[2];
    out->lens.cy_mm = p[3];
    out->lens.k1 = p[4];
    out->lens.k2 = p[5];
    out->lens.p1 = p[6];
    out->lens.p2 = p[7];
    out->nonlin_fitted = nl > 0;
    for (int j = 0; j < nl; j++)
        out->nonlin[j] = p[8 + j];
    double tot = 0.0, mx = 0.0;
    for (size_t v = 0; v < nv; v++) {
        double sv2 = 0.0;
        for (size_t i = 0; i < n; i++) {
            double e2 = r[2 * (v * n + i)] * r[2 * (v * n + i)] +
                        r[2 * (v * n + i) + 1] * r[2 * (v * n + i) + 1];
            sv2 += e2;
            if (e2 > mx)
                mx = e2;
        }
        tot += sv2;
        if (view_rms_um)
            view_rms_um[v] = sqrt(sv2 / (double)n) * 1e3;
        if (poses_out)
            memcpy(poses_out[v], p + k + 6 * v, 6 * sizeof(double));
    }
    out->rms_um = sqrt(tot / (double)(n * nv)) * 1e3;
    out->max_um = sqrt(mx) * 1e3;
    out->n_iter = it;
    out->init_zhang = init_zhang;
    st = PSDRX_OK;
done:
    free(Hs);
    free(p);
    free(pn);
    free(r);
    free(rn);
    free(rp);
    free(rm);
    free(J);
    free(A);
    free(Ad);
    free(g);
    free(d);
    free(sv);
    free(U);
    free(VT);
    free(sup);
    free(bx);
    free(by);
    free(piv);
    return st;
}

/* ---------------------------------------------------------------- plane pose refinement */

static void pose_res(const psdrx_lens *l, size_t n, const double (*T)[2], const double (*U)[2],
                     const double q[6], double *r)
{
    double R[3][3];
    rodrigues(q, R);
    const double fy = psdrx_lens_fy(l);
    for (size_t i = 0; i < n; i++) {
        double P0 = R[0][0] * T[i][0] + R[0][1] * T[i][1] + q[3];
        double P1 = R[1][0] * T[i][0] + R[1][1] * T[i][1] + q[4];
        double P2 = R[2][0] * T[i][0] + R[2][1] * T[i][1] + q[5];
        r[2 * i] = l->cx_mm + l->f_mm * P0 / P2 - U[i][0];
        r[2 * i + 1] = l->cy_mm + fy * P1 / P2 - U[i][1];
    }
}

/* lm_problem callbacks of the pose refinement: q = Rodrigues vector, t */
typedef struct {
    const psdrx_lens *l;
    size_t n;
    const double (*T)[2], (*U)[2];
} pose_problem;

static void pose_lm_res(const void *ctx, const double *q, double *r)
{
    const pose_problem *pp = ctx;
    pose_res(pp->l, pp->n, pp->T, pp->U, q, r);
}

static void pose_lm_jac(const void *ctx, double *q, double *J, double *rp, double *rm)
{
    const pose_problem *pp = ctx;
    for (int j = 0; j < 6; j++) {
        double h = 1e-4 * (1.0 + fabs(q[j])), q0 = q[j];
        q[j] = q0 + h;
        pose_lm_res(pp, q, rp);
        q[j] = q0 - h;
        pose_lm_res(pp, q, rm);
        q[j] = q0;
        for (size_t i = 0; i < 2 * pp->n; i++)
            J[i * 6 + j] = (rp[i] - rm[i]) / (2.0 * h);
    }
}

psdrx_status psdrx_refine_pose(const psdrx_lens *l, size_t n, const double (*T)[2],
                               const double (*U)[2], double R[3][3], double t[3],
                               double cov[6][6], double *s2)
{
    size_t m = 2 * n;
    if (n < 4)
        return PSDRX_E_TOO_FEW;
    double *r = malloc(m * sizeof *r), *rn = malloc(m * sizeof *rn);
    double *rp = malloc(m * sizeof *rp), *rm = malloc(m * sizeof *rm);
    double *J = malloc(m * 6 * sizeof *J);
    psdrx_status st = PSDRX_OK;
    if (!r || !rn || !rp || !rm || !J) {
        st = PSDRX_E_PARAM;
        goto done;
    }
    double q[6], qn[6], A[36], Ad[36], g[6], d[6];
    lapack_int piv[6];
    const pose_problem pp = {l, n, T, U};
    const lm_problem lp = {6, m, pose_lm_res, pose_lm_jac, &pp, 100, qn, rn, rp, rm, J, A, Ad,
                           g, d, piv};
    rodrigues_inv((const double (*)[3])R, q);
    memcpy(q + 3, t, 3 * sizeof *t);
    pose_res(l, n, T, U, q, r);
    double cost = sumsq(r, m);
    lm_solve(&lp, q, r, &cost);
    /* (J^T J)^-1 */
    double Id[36] = {0};
    for (int a = 0; a < 6; a++)
        Id[a * 6 + a] = 1.0;
    if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, 6, 6, A, 6, piv, Id, 6) != 0) {
        st = PSDRX_E_DEGENERATE;
        goto done;
    }
    for (int a = 0; a < 36; a++)
        cov[a / 6][a % 6] = Id[a];
    *s2 = m > 6 ? cost / (double)(m - 6) : NAN;
    rodrigues(q, R);
    memcpy(t, q + 3, 3 * sizeof *t);
done:
    free(r);
    free(rn);
    free(rp);
    free(rm);
    free(J);
    return st;
}

void psdrx_plane_sigma(size_t n, const double (*T)[2], const double R[3][3], const double t[3],
                       const double cov[6][6], double s2, double *sig_centre, double *sig_edge)
{
    double c[2] = {0, 0};
    for (size_t i = 0; i < n; i++) {
        c[0] += T[i][0];
        c[1] += T[i][1];
    }
    c[0] /= (double)n;
    c[1] /= (double)n;
    size_t far = 0;
    double best = -1.0;
    for (size_t i = 0; i < n; i++) {
        double dd = hypot(T[i][0] - c[0], T[i][1] - c[1]);
        if (dd > best) {
            best = dd;
            far = i;
        }
    }
    double q[6];
    rodrigues_inv(R, q);
    memcpy(q + 3, t, 3 * sizeof *t);
    double s2u = isfinite(s2) ? s2 : 0.0;
    for (int w = 0; w < 2; w++) {
        const double xy[2] = {w ? T[far][0] : c[0], w ? T[far][1] : c[1]};
        double P[3], ray[3];
        for (int k = 0; k < 3; k++)
            P[k] = R[k][0] * xy[0] + R[k][1] * xy[1] + t[k];
        for (int k = 0; k < 3; k++)
            ray[k] = P[k] / P[2];
        double Jp[3][6];
        for (int j = 0; j < 6; j++) {
            double h = 1e-6 * (1.0 + fabs(q[j])), v[2][3];
            for (int sg = 0; sg < 2; sg++) {
                double qq[6], Rq[3][3];
                memcpy(qq, q, sizeof qq);
                qq[j] += sg ? -h : h;
                rodrigues(qq, Rq);
                double nt = Rq[0][2] * qq[3] + Rq[1][2] * qq[4] + Rq[2][2] * qq[5];
                double nr = Rq[0][2] * ray[0] + Rq[1][2] * ray[1] + Rq[2][2] * ray[2];
                for (int k = 0; k < 3; k++)
                    v[sg][k] = nt / nr * ray[k];
            }
            for (int k = 0; k < 3; k++)
                Jp[k][j] = (v[0][k] - v[1][k]) / (2.0 * h);
        }
        double tr = 0.0;
        for (int k = 0; k < 3; k++)
            for (int a = 0; a < 6; a++)
                for (int b = 0; b < 6; b++)
                    tr += Jp[k][a] * cov[a][b] * Jp[k][b];
        double sgm = sqrt(fmax(s2u * tr, 0.0));
        if (w)
            *sig_edge = sgm;
        else
            *sig_centre = sgm;
    }
}
