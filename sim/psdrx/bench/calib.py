#!/usr/bin/env python3
"""Calibration benchmark: psdrx calibrate-intrinsics on synthetic bench data and the seed's
Table 3 AoA workbench with the bench error sources on (psdrx.workbench), in two columns.

Usage: python -m psdrx.bench.calib --psdrx build/host/psdrx --out build/bench/calib.json

Writes calib.json {"results": [{"case", "param", "true", "est", "std", "abs_err"}],
"reproj_rms_um", "aoa_err_deg": {"seed_calibrated": {"max", "avg", "std"},
"psdrx_calibrated": {...}, "crlb": {...}}, "table3": per point and rotation} and calib.txt
(the same as readable tables) and calib_cdf.png (seed Figure 10: the CDF of the Table 3
errors in both columns).

Cases (every fit by the C application, the numpy reference agrees to ~1e-8 of a standard
deviation, sw_arm/tests/check_cli.py):
  pinhole_random   a lens drawn at random, ideal PSD, 2 um spot noise, exact template: every
                   parameter against its true value;
  bench_device     psdrx.workbench.draw_device: lens of the seed's tolerance class, the
                   S5991-01 sheet nonlinearity with device variation, defocus blur, template
                   placement error 0.2 mm, 100-measurement averages; the fitted lens
                   parameters are effective ones (the sheet's linear and radial parts go into
                   fx, fy, k1), so "true" is the lens alone and abs_err is not an error of the
                   combined model: the AoA test below is.
Table 3 workbench (seed section 5.1): the emitter at 9 grid positions 1 m in front of the
receiver, the receiver rotated about its lens centre to 0, 5 and 10 deg on a stage that
reports the angle to its 0.025 deg resolution; 100 measurements per position and angle;
error = |measured AoA increment - reported increment|.  seed_calibrated: nominal 16 mm lens,
optical centre at the PSD centre, no distortion, no nonlinearity correction (the electrical
calibration is exact here); psdrx_calibrated: the bench_device calibration, whose views are
drawn independently of the test measurements.  CRLB: the increment's standard deviation from
the spot noise alone (2 um per axis per measurement, two measurements per increment) and the
mean |error| it implies.  z_sensitivity: seed section 4 (Figures 4-6) from psdrx.sensitivity.
"""

import argparse
import json
import os
import subprocess
import tempfile

import numpy as np

from .. import calib, sensitivity as sz, workbench
from ..geometry import Lens, undistort

CFG = {"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
       "lens": {"f_mm": 16.0, "cx_mm": 0.0, "cy_mm": 0.0, "k1": 0.0, "k2": 0.0},
       "plane": [0, 0, 1, -2500.0], "electrical": {"gain": [1, 1, 1, 1], "offset": [0, 0, 0, 0]}}


def c_fit(exe, T, V, nonlin, tmp):
    pc = os.path.join(tmp, "cfg.json")
    pv = os.path.join(tmp, "views.json")
    json.dump(CFG, open(pc, "w"))
    json.dump({"template": T.tolist(), "views": [{"impact": v.tolist()} for v in V],
               "nonlin": bool(nonlin)}, open(pv, "w"))
    p = subprocess.run([exe, "calibrate-intrinsics", "--config", pc, "--views", pv],
                       capture_output=True, text=True, check=True)
    return json.loads(p.stdout)


def rows(case, fit, lens):
    true = dict(fx_mm=lens.fx, fy_mm=lens.fy, cx_mm=lens.cx_mm, cy_mm=lens.cy_mm, k1=lens.k1,
                k2=lens.k2, p1=lens.p1, p2=lens.p2)
    out = []
    for e in fit["params"]:
        if e["name"] in true:
            t = true[e["name"]]
            out.append(dict(case=case, param=e["name"], true=t, est=e["value"], std=e["std"],
                            abs_err=abs(e["value"] - t)))
    return out


def lens_of(fit):
    L = fit["lens"]
    return Lens(f_mm=L["f_mm"], cx_mm=L["cx_mm"], cy_mm=L["cy_mm"], k1=L["k1"], k2=L["k2"],
                p1=L["p1"], p2=L["p2"], fy_mm=L["fy_mm"]), fit.get("psd_nonlin")


def theta_x(m, lens, nonlin):
    x, y = m[..., 0], m[..., 1]
    if nonlin is not None:
        x, y = calib.psd_correct(x, y, nonlin)
    xu, yu = undistort(x, y, lens)
    return np.degrees(np.arctan((xu - lens.cx_mm) / lens.fx))


def seed_table3(dev, rng, cals, n_meas=100, dist=1000.0):
    """Seed Table 3: errors (deg) per calibration, point and rotation (9, 2, n_meas)."""
    gx, gy = np.meshgrid([0.0, 80.0, 160.0], [-80.0, 0.0, 80.0])
    pts = np.c_[gx.ravel(), gy.ravel(), np.full(9, dist)]
    err = {k: np.zeros((9, 2, n_meas)) for k in cals}
    for i, P in enumerate(pts):
        m0 = dev.measure(np.tile(P, (n_meas, 1)), rng, workbench.SPOT_NOISE_MM)
        for j, cmd in enumerate((5.0, 10.0)):
            true = cmd + rng.uniform(-workbench.ENCODER_DEG / 2, workbench.ENCODER_DEG / 2)
            reported = cmd        # the stage reports its encoder reading, to 0.025 deg
            R = workbench.rot(0.0, -true)           # receiver turned by +true about Y
            m1 = dev.measure(np.tile(R @ P, (n_meas, 1)), rng, workbench.SPOT_NOISE_MM)
            for k, (lens, nl) in cals.items():
                d = theta_x(m0, lens, nl) - theta_x(m1, lens, nl)
                err[k][i, j] = np.abs(d - reported)
    return err


def stats(e):
    return dict(max=float(e.max()), avg=float(e.mean()), std=float(e.std()))


def z_sensitivity(th_deg=np.linspace(-15, 15, 7)):
    """Seed section 4 (Figures 4-6) from the application's equations (psdrx.sensitivity):
    per plane of Table 2, for rays at theta_y = th_deg, the partial derivatives of Z, the
    largest |Z error| of 100 calibrations with a 1 cm template error, and the X/Y/Z error of a
    0.1 deg AoA error [mm]."""
    th = np.radians(th_deg)
    zs = dict(theta_deg=[float(v) for v in th_deg])
    for name, pl in sz.PLANES.items():
        raw = (0.0, 0.0, 1.0, -4000.0) if name == "coplanar" else (0.0, -1.0, 3.7321, -14928.20)
        dA, dB, dC, dD = sz.z_partials(pl.as_tuple() if name == "coplanar" else raw,
                                       np.zeros(th.size), th)
        zs[name] = dict(dZ_dA=dA.tolist(), dZ_dB=dB.tolist(), dZ_dC=dC.tolist(),
                        dZ_dD=dD.tolist(),
                        z_err_template_1cm_mm=sz.z_error_template(raw, th, 10.0, 100).tolist(),
                        xyz_err_aoa_0p1deg_mm=sz.aoa_errors(raw, th, np.radians(0.1)).tolist())
    return zs


def plot_table3_cdf(err, png, title="seed Table 3 workbench with bench errors (Figure 10)"):
    """Seed Figure 10: the CDF of every Table 3 error, one curve per calibration."""
    from ..plots import finish, pyplot
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for k, lab in (("seed_calibrated", "as the seed calibrated (nominal 16 mm lens)"),
                   ("psdrx_calibrated", "psdrx calibrated (calibrate-intrinsics)")):
        e = np.sort(err[k].ravel())
        ax.plot(e, np.arange(1, e.size + 1) / e.size, label=lab)
    ax.axvline(0.1, color="grey", lw=0.8, ls="--")
    ax.set_xscale("log")
    finish(fig, ax, png, "AoA increment error [deg]", "CDF", title, 8, 120)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m psdrx.bench.calib",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--psdrx", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=14)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    results = []
    with tempfile.TemporaryDirectory(prefix="bench-calib-") as tmp:
        # 1. a random lens, ideal PSD
        lens = Lens(f_mm=rng.uniform(14.5, 17.5), cx_mm=rng.uniform(-0.3, 0.3),
                    cy_mm=rng.uniform(-0.3, 0.3), k1=rng.uniform(-0.1, 0.1),
                    k2=rng.uniform(-0.1, 0.1), p1=rng.uniform(-8e-4, 8e-4),
                    p2=rng.uniform(-8e-4, 8e-4))
        T = workbench.grid_template(7, 7, 70.0)
        V = workbench.calibration_views(workbench.Device(lens=lens), T, rng, placement_mm=0.0,
                                    n_avg=1)
        fit0 = c_fit(a.psdrx, T, V, False, tmp)
        results += rows("pinhole_random", fit0, lens)
        # 2. a bench device; its calibration data, then independent test data
        dev = workbench.draw_device(int(rng.integers(1 << 30)))
        cal_rng = np.random.default_rng(a.seed + 1000)
        Vb = workbench.calibration_views(dev, T, cal_rng)
        fit = c_fit(a.psdrx, T, Vb, True, tmp)
        results += rows("bench_device", fit, dev.lens)
    cals = {"seed_calibrated": (Lens(), None), "psdrx_calibrated": lens_of(fit)}
    test_rng = np.random.default_rng(a.seed + 2000)
    err = seed_table3(dev, test_rng, cals)
    # CRLB of the increment from the spot noise: two measurements, sigma_theta ~ sigma / f
    s = np.degrees(np.sqrt(2) * workbench.SPOT_NOISE_MM / workbench.F_NOMINAL_MM)
    crlb = dict(std=float(s), avg=float(s * np.sqrt(2 / np.pi)))
    aoa = {k: stats(v) for k, v in err.items()}
    aoa["crlb"] = crlb
    table3 = {k: [[stats(v[i, j]) for j in range(2)] for i in range(9)] for k, v in err.items()}
    zs = z_sensitivity()
    th_deg = np.asarray(zs["theta_deg"])
    out = dict(results=results, reproj_rms_um=fit["rms_um"], z_sensitivity=zs,
               reproj_rms_um_pinhole=fit0["rms_um"], aoa_err_deg=aoa, table3=table3,
               device_lens=vars(dev.lens), calib_init=fit["init"])
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    json.dump(out, open(a.out, "w"), indent=1)
    lines = ["calibrate-intrinsics (C application) on synthetic bench data",
             f"{'case':<16}{'param':<8}{'true':>14}{'est':>14}{'std':>12}{'abs_err':>12}"]
    for r in results:
        lines.append(f"{r['case']:<16}{r['param']:<8}{r['true']:>14.6g}{r['est']:>14.6g}"
                     f"{r['std']:>12.3g}{r['abs_err']:>12.3g}")
    lines.append(f"reprojection RMS: pinhole_random {fit0['rms_um']:.3f} um, bench_device "
                 f"{fit['rms_um']:.3f} um (with the PSD nonlinearity correction)")
    lines.append("")
    lines.append("seed Table 3 workbench, AoA increment error [deg] (bench errors on)")
    lines.append(f"{'':<10}{'seed calibrated (max/avg/std)':>34}{'psdrx calibrated':>34}")
    for i in range(9):
        for j, ang in enumerate((5, 10)):
            a_ = table3["seed_calibrated"][i][j]
            b_ = table3["psdrx_calibrated"][i][j]
            lines.append(f"P{i + 1} {ang:>2} deg {a_['max']:>10.4f}{a_['avg']:>10.4f}"
                         f"{a_['std']:>10.4f}    {b_['max']:>10.4f}{b_['avg']:>10.4f}"
                         f"{b_['std']:>10.4f}")
    A, B = aoa["seed_calibrated"], aoa["psdrx_calibrated"]
    lines.append(f"all        {A['max']:>10.4f}{A['avg']:>10.4f}{A['std']:>10.4f}    "
                 f"{B['max']:>10.4f}{B['avg']:>10.4f}{B['std']:>10.4f}")
    lines.append(f"CRLB (spot noise only): std {crlb['std']:.4f} deg, mean |error| "
                 f"{crlb['avg']:.4f} deg; encoder resolution {workbench.ENCODER_DEG} deg")
    lines.append(f"improvement (avg): {A['avg'] / B['avg']:.1f}x, (max): "
                 f"{A['max'] / B['max']:.1f}x")
    lines.append("")
    lines.append("seed section 4 (receiver 4 m above the plane, template of Table 1), rays at "
                 "theta_y [deg]: " + " ".join(f"{t:>7.1f}" for t in th_deg))
    for name in sz.PLANES:
        z = zs[name]
        lines.append(f"{name:<9} dZ/dD          " + " ".join(f"{v:>7.3f}" for v in z["dZ_dD"]))
        lines.append(f"{name:<9} max|dZ| 1 cm tpl" + " ".join(
            f"{v:>7.1f}" for v in z["z_err_template_1cm_mm"]) + "  mm (100 calibrations)")
        for ax_i, ax_n in ((1, "Y"), (2, "Z")):
            lines.append(f"{name:<9} |d{ax_n}| AoA 0.1deg " + " ".join(
                f"{v:>7.2f}" for v in z["xyz_err_aoa_0p1deg_mm"][ax_i]) + "  mm")
    # seed Figure 10: CDF of every error of the table, both columns
    png = os.path.splitext(a.out)[0] + "_cdf.png"
    plot_table3_cdf(err, png)
    lines.append(f"CDF plot: {png}; share below 0.1 deg: seed calibrated "
                 f"{np.mean(err['seed_calibrated'] < 0.1):.0%}, psdrx calibrated "
                 f"{np.mean(err['psdrx_calibrated'] < 0.1):.0%}")
    txt = "\n".join(lines) + "\n"
    open(os.path.splitext(a.out)[0] + ".txt", "w").write(txt)
    print(txt, end="")


if __name__ == "__main__":
    main()
