/*
 * psdrx core math: electrical calibration, impact point (seed eq 1-2), lens undistortion,
 * angle of arrival (eq 3-4), plane intersection (eq 14-17) and plane calibration (eq 6-12).
 *
 * Contract: no I/O, no allocation in the per-measurement path, no global state. Every
 * function returns a psdrx_status; outputs are written only on PSDRX_OK.
 * Units: sensor coordinates in mm (origin at the PSD centre), receiver frame in mm
 * (origin at the lens centre, Z along the optical axis), angles in rad.
 * Channel order everywhere: [X1, X2, Y1, Y2] (docs/architecture.md).
 */
#ifndef PSDRX_CORE_H
#define PSDRX_CORE_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define PSDRX_NCH 4

typedef enum {
    PSDRX_OK = 0,
    PSDRX_E_NONFINITE,        /* an input value is NaN or inf */
    PSDRX_E_SUM,              /* sum of the four calibrated electrodes <= 0 */
    PSDRX_E_OFF_SENSOR,       /* impact point outside the Lx x Ly active area */
    PSDRX_E_UNDISTORT,        /* measured radius beyond what the distortion model reaches */
    PSDRX_E_PARALLEL,         /* ray parallel to the plane: misses it */
    PSDRX_E_BEHIND,           /* ray meets the plane behind the receiver (Z <= 0) */
    PSDRX_E_TOO_FEW,          /* calibration: fewer points than required */
    PSDRX_E_DEGENERATE,       /* calibration: collinear / degenerate configuration */
    PSDRX_E_LAPACK,           /* calibration: the SVD did not converge */
    PSDRX_E_PARAM,            /* invalid parameter (f <= 0, Lx <= 0, zero plane normal...) */
    PSDRX_STATUS_COUNT
} psdrx_status;

/* Short machine-readable name ("ok", "sum_not_positive", ...) used as the JSON "status". */
const char *psdrx_status_name(psdrx_status st);
/* One-sentence human-readable explanation. */
const char *psdrx_status_message(psdrx_status st);

/* PSD nonlinearity correction m -> m + sum_j c_j b_j(u, v), u = 2 x / lx, v = 2 y / ly, on the
 * basis of 2-D polynomial fields of degree 2 and 3 without those the lens model produces
 * (psdrx/intrinsics.h, psdrx_nonlin_fields; the numpy reference psdrx.calib.NONLIN_BASIS). */
#define PSDRX_N_NONLIN 11

typedef struct {
    double lx_mm, ly_mm;               /* active area (9 x 9 mm for the S5991-01) */
    int has_nonlin;                    /* 1: apply nonlin before undistortion */
    double nonlin[PSDRX_N_NONLIN];     /* correction coefficients [mm] */
} psdrx_psd;

typedef struct {
    double f_mm;                       /* focal length [mm] (fx), > 0 */
    double cx_mm, cy_mm;               /* optical centre on the sensor [mm] */
    double k1, k2;                     /* radial distortion, normalised coordinates */
    double p1, p2;                     /* tangential distortion (0: radial model) */
    double fy_mm;                      /* focal length along y [mm]; 0: equal to f_mm */
} psdrx_lens;

/* fy of a lens (fy_mm, or f_mm when fy_mm is 0). */
double psdrx_lens_fy(const psdrx_lens *lens);

/* Apply the PSD nonlinearity correction of psd (no-op without one). */
void psdrx_psd_correct(const psdrx_psd *psd, double x, double y, double *xc, double *yc);

typedef struct {
    double gain[PSDRX_NCH];            /* V = gain * (V' - offset) */
    double offset[PSDRX_NCH];          /* same unit as the raw values */
    double noise_floor[PSDRX_NCH];     /* RMS noise floor n: V' = sqrt(max(V_raw^2 - n^2, 0));
                                          0 disables (then V' = V_raw, sign kept) */
} psdrx_electrical;

typedef struct {
    double abcd[4];                    /* A X + B Y + C Z + D = 0, |(A,B,C)| = 1, D <= 0 */
} psdrx_plane;

/* impact-point estimators (config "solve.estimator") */
enum { PSDRX_EST_EQ12 = 0, PSDRX_EST_ML = 1 };

typedef struct {
    psdrx_psd psd;
    psdrx_lens lens;
    psdrx_plane plane;
    psdrx_electrical elec;
    int estimator;                     /* PSDRX_EST_EQ12 (seed eq 1-2) or PSDRX_EST_ML */
} psdrx_model;

typedef struct {
    double x, y, z;                    /* receiver frame [mm] */
    double theta_x, theta_y;           /* angles of arrival [rad] */
    double impact_x, impact_y;         /* ideal (undistorted) impact point [mm] */
    double meas_x, meas_y;             /* measured impact point from eq 1-2 [mm] */
} psdrx_position;

/* Electrical calibration of one record: out = gain * (V' - offset) (see psdrx_electrical). */
psdrx_status psdrx_electrical_apply(const psdrx_electrical *cal, const double raw[PSDRX_NCH],
                                    double out[PSDRX_NCH]);

/* Seed eq 1-2: impact point (x, y) [mm] of calibrated electrode values v. */
psdrx_status psdrx_impact_point(const psdrx_psd *psd, const double v[PSDRX_NCH],
                                double *x_mm, double *y_mm);

/* Maximum-likelihood impact point (x, y) [mm] of calibrated electrode values v under the
 * PSD's bilinear split v_k = I0 w_k(u, v) (u = 2x/lx, v = 2y/ly), for independent Gaussian
 * noise of standard deviation sigma[k] > 0 on v_k: weighted Gauss-Newton over (I0, u, v)
 * from eq 1-2, as psdrx.psd.impact_ml. Besides eq 1-2's sum and differences it uses the
 * fourth combination of the amplitudes, X1 + X2 - Y1 - Y2 = I0 u v. */
psdrx_status psdrx_impact_ml(const psdrx_psd *psd, const double v[PSDRX_NCH],
                             const double sigma[PSDRX_NCH], double *x_mm, double *y_mm);

/* Forward distortion: measured (x, y) of the ideal point (xu, yu). With p1 = p2 = 0 and
 * fy = f the radial model about the optical centre; else the Brown-Conrady model of the
 * numpy reference (psdrx.geometry, normalised coordinates (xu - cx)/fx, (yu - cy)/fy). */
psdrx_status psdrx_distort(const psdrx_lens *lens, double xu, double yu, double *x, double *y);

/* Largest normalised undistorted radius where g(r) = r(1 + k1 r^2 + k2 r^4) still increases
 * (INFINITY if always). */
double psdrx_lens_max_radius(const psdrx_lens *lens);

/* Inverse distortion: ideal (xu, yu) of the measured (x, y); radial model: safeguarded Newton
 * on the normalised radius inside the monotone branch, to machine precision; with tangential
 * terms or fy != f: 2-D Newton in normalised coordinates (PSDRX_E_UNDISTORT if it does not
 * converge or leaves the monotone region). */
psdrx_status psdrx_undistort(const psdrx_lens *lens, double x, double y, double *xu, double *yu);

/* Normalise a plane in place: |(A,B,C)| = 1, D <= 0. PSDRX_E_PARAM for a zero normal. */
psdrx_status psdrx_plane_normalise(psdrx_plane *pl);

/* Eq 15-17: point on the (normalised) plane along the direction (tan_x, tan_y, 1). */
psdrx_status psdrx_intersect(const psdrx_plane *pl, double tan_x, double tan_y,
                             double xyz[3]);

/* Validate a model (finite values, f > 0, Lx, Ly > 0, gains finite, plane normal != 0)
 * and normalise its plane. */
psdrx_status psdrx_model_check(psdrx_model *m);

/* Full chain for one record of raw electrode values. */
psdrx_status psdrx_solve(const psdrx_model *m, const double raw[PSDRX_NCH], psdrx_position *out);

/* ---- calibration (allocates scratch internally; not for the per-measurement loop) ---- */

typedef struct {
    double plane[4];                   /* normalised as psdrx_plane */
    double R[3][3];                    /* template -> receiver rotation (re-orthonormalised) */
    double t[3];                       /* template origin in the receiver frame [mm] */
    double H[3][3];                    /* homography template (mm) -> ideal sensor (mm),
                                          scaled so that H[2][2] = 1 when possible */
    double rms_residual_mm;            /* RMS distance between each template point and the
                                          re-intersected ray of its impact, in the plane */
    double max_residual_mm;
    double rms_reproj_mm;              /* RMS sensor reprojection residual [mm] */
    double sigma_centre_mm;            /* position uncertainty (3-D RMS) from the plane's
                                          covariance at the template centre [mm] */
    double sigma_edge_mm;              /* the same at the farthest template point [mm] */
} psdrx_plane_cal;

#define PSDRX_PLANE_MIN_POINTS 5

/* Ratio of the smallest to the largest eigenvalue of the 2-D scatter matrix of n points
 * (0: collinear or coincident): the degeneracy test of the plane and intrinsic
 * calibrations. */
double psdrx_spread_ratio(size_t n, const double (*p)[2]);

/* Plane calibration from n >= 5 template points (template_xy[i] in mm on the template,
 * impact_xy[i] measured on the sensor in mm, undistorted here with lens): closed form
 * (eq 6-10), Levenberg-Marquardt refinement of R, t over the reprojection error
 * (psdrx_refine_pose), plane from the refined pose (eq 11-12), its uncertainty
 * (psdrx_plane_sigma). */
psdrx_status psdrx_calibrate_plane(const psdrx_lens *lens, size_t n,
                                   const double (*template_xy)[2],
                                   const double (*impact_xy)[2], psdrx_plane_cal *out);

/* Electrical calibration from a dark capture (nd x 4, no light) and a flat-field capture
 * (nf x 4, equal photocurrent on the four electrodes: spot on the centre or uniform light),
 * in one of three modes; gains are normalised so that their reciprocals average 1:
 *  PSDRX_CAPTURE_ADC:     raw ADC samples, modulated source (as the numpy reference
 *                         psdrx.calib.electrical_from_captures): offset = mean(dark),
 *                         noise_var = var(dark), rms_c = sqrt(var(flat_c) - noise_var_c),
 *                         gain_c = mean(rms) / rms_c; noise_floor = 0.
 *  PSDRX_CAPTURE_LINEAR:  amplitude records of a linear path (correlator peaks):
 *                         offset = mean(dark), F = mean(flat) - offset, gain_c = mean(F)/F_c.
 *  PSDRX_CAPTURE_RMS:     RMS amplitude records (tone path): noise_floor = RMS(dark),
 *                         offset = 0, F_c = sqrt(mean(flat_c^2) - noise_floor_c^2),
 *                         gain_c = mean(F) / F_c.
 * noise_var (may be NULL) gets the per-channel dark variance. Needs nd, nf >= 2. */
typedef enum { PSDRX_CAPTURE_ADC = 0, PSDRX_CAPTURE_LINEAR = 1, PSDRX_CAPTURE_RMS = 2 } psdrx_capture_mode;

psdrx_status psdrx_electrical_from_captures(size_t nd, const double (*dark)[PSDRX_NCH],
                                            size_t nf, const double (*flat)[PSDRX_NCH],
                                            psdrx_capture_mode mode, psdrx_electrical *out,
                                            double noise_var[PSDRX_NCH]);

#ifdef __cplusplus
}
#endif
#endif
