/*
 * psdrx intrinsic calibration of PSD + lens (Zhang's method with a PSD nonlinearity term),
 * the C twin of the numpy reference psdrx.calib.calibrate_intrinsics (same model, same steps,
 * same optimum to numerical precision).
 *
 * Model of a measured impact point m (eq 1-2 output, mm) of template point X_i in view v:
 *     m + N(m) = distort(project(R_v [X_i, 0] + t_v))
 * lens fx (f_mm), fy, cx, cy, k1, k2, p1, p2 (psdrx_distort); N the PSD nonlinearity
 * correction (psdrx_psd_correct). Closed form from the per-view homographies (zero skew;
 * principal point at the sensor centre when Zhang's form is not positive definite), then
 * Levenberg-Marquardt over every parameter and the per-view poses (Rodrigues vectors),
 * central-difference Jacobian; standard deviations from s^2 (J^T J)^-1 at the optimum with
 * s^2 = sum r^2 / (2 n V - n_params). Allocates scratch; not for the measurement loop.
 */
#ifndef PSDRX_INTRINSICS_H
#define PSDRX_INTRINSICS_H

#include <stddef.h>

#include "psdrx/core.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PSDRX_INTR_MIN_VIEWS 3
#define PSDRX_INTR_MIN_POINTS 5
#define PSDRX_INTR_N_LENS 8                 /* fx, fy, cx, cy, k1, k2, p1, p2 */
#define PSDRX_INTR_MAX_PARAMS (PSDRX_INTR_N_LENS + PSDRX_N_NONLIN)
#define PSDRX_INTR_PARALLEL_DEG 3.0        /* the view normals must span at least this */

typedef struct {
    psdrx_lens lens;                       /* fitted lens (fy_mm always set) */
    int nonlin_fitted;                     /* 1: nonlin[] fitted, 0: zeros */
    double nonlin[PSDRX_N_NONLIN];         /* PSD correction coefficients [mm] */
    int n_params;                          /* 8 or 8 + PSDRX_N_NONLIN (values/std used) */
    double value[PSDRX_INTR_MAX_PARAMS];   /* fx, fy, cx, cy, k1, k2, p1, p2, nonlin... */
    double std[PSDRX_INTR_MAX_PARAMS];     /* their standard deviations */
    double rms_um, max_um;                 /* residuals over all views [um] */
    int n_iter;                            /* Levenberg-Marquardt iterations */
    int init_zhang;                        /* 1: Zhang's closed form, 0: centre fallback */
} psdrx_intrinsics;

/* Names of the parameters in value[] order ("fx_mm", ..., "nonlin[10]"). */
const char *psdrx_intr_param_name(int i);

/* Basis fields of the PSD correction at (x, y) [mm]: bx[j], by[j] (PSDRX_N_NONLIN each). */
void psdrx_nonlin_fields(double lx, double ly, double x, double y, double bx[PSDRX_N_NONLIN],
                         double by[PSDRX_N_NONLIN]);

/* The normalised DLT homography (seed eq 6; the numpy reference psdrx.calib.homography) in
 * three steps, shared by the plane calibration and the intrinsics fit:
 * psdrx_dlt_norm: the Hartley normalisation of n points: centroid (*cx, *cy) and scale
 *   *s = sqrt(2) / mean distance from it (PSDRX_E_DEGENERATE if the points coincide);
 * psdrx_dlt_rows: rows 2i, 2i+1 of the 2n x 9 DLT matrix a for the normalised
 *   correspondence (X, Y) -> (x, y);
 * psdrx_dlt_solve: Hn, the unit-norm right singular vector of a with the smallest singular
 *   value (a is overwritten; PSDRX_E_DEGENERATE below rank 8, PSDRX_E_LAPACK). */
psdrx_status psdrx_dlt_norm(size_t n, const double (*p)[2], double *s, double *cx, double *cy);
void psdrx_dlt_rows(double *a, size_t i, double X, double Y, double x, double y);
psdrx_status psdrx_dlt_solve(size_t n, double *a, double Hn[3][3]);

/* Calibrate from nv views of an n-point planar template: tpl[i] [mm] on the template,
 * impact[v * n + i] the measured point of LED i in view v [mm]. nonlin: also fit the PSD
 * correction; f0_mm: nominal focal length (scales the closed form only). Outputs: out,
 * view_rms_um[nv] and poses[nv] = (rx, ry, rz, tx, ty, tz) (either may be NULL).
 * Errors: PSDRX_E_TOO_FEW (views, points or residuals), PSDRX_E_NONFINITE,
 * PSDRX_E_DEGENERATE (collinear template or impacts, parallel views, no focal length from the
 * homographies, ill-conditioned fit), PSDRX_E_LAPACK; why gets a sentence naming the
 * problem. */
psdrx_status psdrx_calibrate_intrinsics(size_t n, const double (*tpl)[2], size_t nv,
                                        const double (*impact)[2], double lx, double ly,
                                        int nonlin, double f0_mm, psdrx_intrinsics *out,
                                        double *view_rms_um, double (*poses)[6], char *why,
                                        size_t whylen);

/* Levenberg-Marquardt refinement of a template pose (R, t) over the sensor reprojection error
 * of the n template points T against the undistorted impacts U (the plane calibration after
 * its closed form; psdrx.calib._refine_pose). cov = (J^T J)^-1 of (Rodrigues vector, t), s2
 * the residual variance sum r^2 / (2n - 6). */
psdrx_status psdrx_refine_pose(const psdrx_lens *lens, size_t n, const double (*T)[2],
                               const double (*U)[2], double R[3][3], double t[3],
                               double cov[6][6], double *s2);

/* Position uncertainty (3-D RMS) on the plane of pose (R, t) from the pose covariance
 * s2 cov, for the ray of the template centroid and of the template point farthest from it. */
void psdrx_plane_sigma(size_t n, const double (*T)[2], const double R[3][3], const double t[3],
                       const double cov[6][6], double s2, double *sig_centre, double *sig_edge);

#ifdef __cplusplus
}
#endif
#endif
