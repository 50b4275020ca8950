"""Model report: ``python -m psdrx.model_report --out build/report`` (``make model-report``).

Writes model_report.md and PNG plots:
  table6   seed Table 6 analogue: tone 50 kHz, periphery impact point (4.5, 4.5) mm, plane
           square to the axis at 4 / 4.5 / 5 m, SNR 20 / 30 / 40 dB, 100 trials, full
           sample-domain chain (scenario.simulate -> receiver.tone_amplitudes -> solve),
           CRLB beside each row;
  circle   static circle r = 500 mm at 2.5 m, with lens distortion and a plane calibrated
           from a simulated 3 x 3 template, fitted radius, RMSE, max;
  gold     Table 9 analogue: Gold n = 9 (511 chips), 81-point 200 x 200 mm grid at 1 m,
           SNR -20 ... 30 dB, CRLB beside each row.
Every number comes from seeded simulations; the same command reproduces them exactly.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from . import crlb, plots, psd
from . import reference as rcv
from . import scenario as sc_mod
from .calib import calibrate_plane
from .demo.rtlchain import heartbeat
from .geometry import Lens, Plane

WINDOW = 102_200          # 10.22 ms = 511 periods of 50 kHz at 10 MS/s (seed section 5.2)
SKIP = 20_000             # 2 ms for the band-pass to settle before the window


def _stats(err):
    err = np.asarray(err, dtype=float)
    return dict(max=float(err.max()), avg=float(err.mean()), std=float(err.std()),
                rmse=float(np.sqrt(np.mean(err ** 2))))


def _tone_position(adc, solve_cfg, f=50e3):
    cfg = rcv.ToneConfig(freqs_hz=(f,), window=WINDOW, skip=SKIP)
    out = rcv.tone_amplitudes(adc, cfg)
    return rcv.solve(out["amp"][0, 0], solve_cfg), out["amp"][0, 0]


def table6(trials=100, seed=0, heights=(4000.0, 4500.0, 5000.0), snrs=(20.0, 30.0, 40.0),
           power_lsb=None, impact_mm=(4.5, 4.5)):
    """Seed Table 6 analogue. Returns a list of row dicts (height, snr, stats, crlb).
    impact_mm: ideal impact point of the agent (the seed's periphery point by default)."""
    rows = []
    lens = Lens()
    for hi, H in enumerate(heights):
        plane = Plane.tilted(H)
        X = H * impact_mm[0] / lens.f_mm
        Y = H * impact_mm[1] / lens.f_mm
        # At the corner the whole spot lands on X2: AC amplitude 900 LSB on X2 with a DC of
        # 900 (m = 1), so that DC + peak + 4 sigma stays below full scale at 20 dB.
        d = np.linalg.norm([X, Y, H])
        pw = (900.0 * (d / 1000.0) ** 2 / (H / d) ** 2 if power_lsb is None else power_lsb)
        agent = sc_mod.Agent(emission=sc_mod.tone(50e3), trajectory=sc_mod.Static((X, Y)),
                             power_lsb=pw, mod_depth=1.0)
        scfg = rcv.SolveConfig(lens=lens, plane=plane.as_tuple())
        for si, snr in enumerate(snrs):
            sc = sc_mod.Scenario(receiver=sc_mod.Receiver(lens=lens), plane=plane,
                                 agents=(agent,), noise=sc_mod.Noise(snr))
            errs, errs_s, clip = [], [], 0
            for k in range(trials):
                rec = sc_mod.simulate(sc, n_samples=SKIP + WINDOW,
                                      seed=seed + 100_000 * hi + 1000 * si + k)
                clip += int(rec.n_clipped.sum())
                try:
                    pos, amp = _tone_position(rec.adc, scfg)
                except ValueError:
                    errs.append(np.nan)
                    continue
                errs.append(np.linalg.norm(pos - rec.truth[0].pos_mm[0]))
                x, y = psd.impact_point(amp)
                errs_s.append(np.hypot(x - impact_mm[0], y - impact_mm[1]))
            tr = rec.truth[0]
            c = crlb.position_crlb(tr.amp_lsb[0], rec.sigma_lsb, WINDOW, lens, plane)
            errs = np.array(errs)
            rows.append(dict(height_mm=H, snr_db=snr, point_mm=tr.pos_mm[0].tolist(),
                             n_failed=int(np.isnan(errs).sum()),
                             sigma_lsb=rec.sigma_lsb, amp_lsb=tr.amp_lsb[0].tolist(),
                             n_clipped=clip,
                             **_stats(errs[np.isfinite(errs)]),
                             sensor_avg_um=1e3 * float(np.mean(errs_s)),
                             crlb_rms_mm=float(c["sr"]),
                             crlb_sensor_rms_um=1e3 * float(c["sensor"]["sr"])))
    return rows


def _fit_circle(uv):
    """Algebraic (Kasa) least-squares circle: centre (2,), radius."""
    A = np.c_[2 * uv, np.ones(len(uv))]
    b = np.sum(uv ** 2, axis=1)
    sol = np.linalg.lstsq(A, b, rcond=None)[0]
    c = sol[:2]
    return c, float(np.sqrt(sol[2] + c @ c))


def circle(n_points=72, radius_mm=500.0, height_mm=2500.0, snr_db=30.0, seed=1,
           lens=Lens(16.0, 0.0, 0.0, -0.01, 0.0)):
    """Static circle: n_points static positions on a circle, each measured over one window.
    The plane is calibrated first from a 3 x 3 template (400 mm pitch) measured the same way."""
    true_plane = Plane.tilted(height_mm)
    rx = sc_mod.Receiver(lens=lens)

    def measure(uv, s, cfg):
        ag = sc_mod.Agent(trajectory=sc_mod.Static(tuple(uv)), power_lsb=400.0)
        sc = sc_mod.Scenario(receiver=rx, plane=true_plane, agents=(ag,),
                             noise=sc_mod.Noise(snr_db))
        rec = sc_mod.simulate(sc, n_samples=SKIP + WINDOW, seed=s)
        out = rcv.tone_amplitudes(rec.adc, rcv.ToneConfig(freqs_hz=(50e3,), window=WINDOW,
                                                          skip=SKIP))
        return out["amp"][0, 0], rec

    tmpl = np.array([(i, j) for j in (-400.0, 0.0, 400.0) for i in (-400.0, 0.0, 400.0)])
    imp = []
    for k, uv in enumerate(tmpl):
        a, _ = measure(uv, seed * 1000 + k, None)
        imp.append(psd.impact_point(a))
    cal = calibrate_plane(tmpl, np.array(imp), lens)
    scfg = rcv.SolveConfig(lens=lens, plane=cal["plane"])
    ang = 2 * np.pi * np.arange(n_points) / n_points
    uv_true = radius_mm * np.c_[np.cos(ang), np.sin(ang)]
    est, est_tp, truth, cr = [], [], [], []
    tcfg = rcv.SolveConfig(lens=lens, plane=true_plane.as_tuple())
    for k, uv in enumerate(uv_true):
        a, rec = measure(uv, seed * 1000 + 500 + k, None)
        est.append(rcv.solve(a, scfg))
        est_tp.append(rcv.solve(a, tcfg))
        truth.append(rec.truth[0].pos_mm[0])
        cr.append(crlb.position_crlb(rec.truth[0].amp_lsb[0], rec.sigma_lsb, WINDOW, lens,
                                     true_plane)["sr"])
    est = np.array(est)
    truth = np.array(truth)
    err = np.linalg.norm(est - truth, axis=1)
    rmse_tp = float(np.sqrt(np.mean(np.sum((np.array(est_tp) - truth) ** 2, axis=1))))
    e1, e2 = true_plane.basis()
    uv_est = np.c_[(est - true_plane.origin()) @ e1, (est - true_plane.origin()) @ e2]
    c, r = _fit_circle(uv_est)
    radial = np.hypot(*(uv_est - c).T) - r
    return dict(n_points=n_points, radius_mm=radius_mm, height_mm=height_mm, snr_db=snr_db,
                lens=dict(k1=lens.k1, k2=lens.k2), plane_cal=dict(
                    plane=list(cal["plane"]), rms_residual_mm=cal["rms_residual_mm"]),
                fitted_radius_mm=r, fitted_centre_mm=c.tolist(),
                radial_rms_mm=float(np.sqrt(np.mean(radial ** 2))), **_stats(err),
                rmse_true_plane_mm=rmse_tp,
                crlb_rms_mm=float(np.mean(cr)), uv_est=uv_est.tolist(), uv_true=uv_true.tolist())


def gold_sweep(snrs=(-20.0, -10.0, 0.0, 10.0, 20.0, 30.0), seed=2, height_mm=1000.0,
               n_grid=9, spacing_mm=25.0, code=(9, 7)):
    """Table 9 analogue: Gold n = 9 on an n_grid^2 grid at height_mm, one code period each."""
    plane = Plane.tilted(height_mm)
    lens = Lens()
    grid = sc_mod.Grid(spacing_mm=spacing_mm, nx=n_grid, ny=n_grid).points()
    N = (1 << code[0]) - 1
    n_samp = N * 200
    scfg = rcv.SolveConfig(lens=lens, plane=plane.as_tuple())
    gcfg = rcv.GoldConfig(codes=(code,))
    rows = []
    for si, snr in enumerate(snrs):
        errs, crs, miss, clip = [], [], 0, 0
        rng = np.random.default_rng(seed + si)
        for k, uv in enumerate(grid):
            ag = sc_mod.Agent(emission=sc_mod.gold(*code), trajectory=sc_mod.Static(tuple(uv)),
                              power_lsb=240.0, mod_depth=0.5, clock_ppm=rng.uniform(-100, 100))
            sc = sc_mod.Scenario(plane=plane, agents=(ag,), noise=sc_mod.Noise(snr))
            rec = sc_mod.simulate(sc, n_samples=n_samp, seed=seed * 10_000 + si * 100 + k)
            clip += int(rec.n_clipped.sum())
            out = rcv.gold_correlate(rec.adc, gcfg)
            if not out["detected"][0]:
                miss += 1
            try:
                pos = rcv.solve(out["amp"][0], scfg)
                errs.append(np.linalg.norm(pos - rec.truth[0].pos_mm[0]))
            except ValueError:
                errs.append(np.nan)
            crs.append(crlb.position_crlb(rec.truth[0].amp_lsb[0], rec.sigma_lsb, n_samp, lens,
                                          plane, kind="known")["sr"])
        errs = np.array(errs)
        ok = np.isfinite(errs)
        rows.append(dict(snr_db=snr, n_points=len(grid), n_not_detected=miss,
                         n_failed=int((~ok).sum()), n_clipped=clip, sigma_lsb=rec.sigma_lsb,
                         **_stats(errs[ok]), crlb_rms_mm=float(np.mean(crs))))
    return rows


# Seed values, transcribed from seed 002 Tables 6 and 9 (max, avg, std in mm).
SEED_T6 = {(4000.0, 20.0): (61.13, 20.31, 10.66), (4000.0, 30.0): (21.14, 6.57, 3.47),
           (4000.0, 40.0): (8.98, 2.60, 1.36), (4500.0, 20.0): (72.48, 23.08, 12.02),
           (4500.0, 30.0): (22.53, 7.23, 3.73), (4500.0, 40.0): (9.17, 2.63, 1.23),
           (5000.0, 20.0): (76.42, 25.39, 13.33), (5000.0, 30.0): (24.61, 8.20, 4.29),
           (5000.0, 40.0): (9.34, 2.60, 1.39)}
SEED_T9 = {-20.0: (24.763, 8.250, 3.436), -10.0: (8.336, 2.471, 1.526),
           0.0: (4.921, 1.863, 0.971), 10.0: (3.380, 1.789, 0.768),
           20.0: (3.098, 1.425, 0.711), 30.0: (2.854, 1.398, 0.679)}


def _plots(out, t6, circ, g9):
    plt = plots.pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for H in sorted({r["height_mm"] for r in t6}):
        rr = [r for r in t6 if r["height_mm"] == H]
        s = [r["snr_db"] for r in rr]
        l, = ax.semilogy(s, [r["rmse"] for r in rr], "o-", label=f"model RMSE, H = {H / 1e3} m")
        ax.semilogy(s, [r["crlb_rms_mm"] for r in rr], "--", color=l.get_color(),
                    label=f"CRLB, H = {H / 1e3} m")
        ax.semilogy(s, [SEED_T6[(H, x)][1] for x in s], ":", marker="x", color=l.get_color(),
                    label=f"seed avg, H = {H / 1e3} m")
    plots.finish(fig, ax, out / "table6.png", "SNR [dB] (per channel, per sample, docs/model.md)",
                 "3-D position error [mm]", "Table 6 analogue: tone 50 kHz, impact (4.5, 4.5) mm",
                 6, 120)

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.5))
    ut = np.array(circ["uv_true"])
    ue = np.array(circ["uv_est"])
    d = ue - ut
    scale = 500.0
    ax.plot(ut[:, 0], ut[:, 1], "k.", ms=3, label="truth")
    ax.quiver(ut[:, 0], ut[:, 1], d[:, 0] * scale, d[:, 1] * scale, angles="xy",
              scale_units="xy", scale=1, color="C3", width=0.004,
              label=f"in-plane error x {scale:g}")
    ax.set_aspect("equal")
    ax.set_xlabel("u [mm]")
    ax.set_ylabel("v [mm]")
    ax.set_title(f"static circle r = {circ['radius_mm']:g} mm at {circ['height_mm'] / 1e3} m")
    ax.legend(fontsize=7, loc="upper right")
    ang = np.degrees(np.arctan2(ut[:, 1], ut[:, 0]))
    o = np.argsort(ang)
    ax2.plot(ang[o], d[o, 0], ".-", label="error u")
    ax2.plot(ang[o], d[o, 1], ".-", label="error v")
    ax2.plot(ang[o], np.hypot(d[o, 0], d[o, 1]), "k.-", label="|error| in plane")
    ax2.set_xlabel("angle on the circle [deg]")
    ax2.set_ylabel("error [mm]")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "circle.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    s = [r["snr_db"] for r in g9]
    ax.semilogy(s, [r["avg"] for r in g9], "o-", label="model avg")
    ax.semilogy(s, [r["max"] for r in g9], "s-", label="model max")
    ax.semilogy(s, [r["crlb_rms_mm"] for r in g9], "--", label="CRLB (rms)")
    ax.semilogy(s, [SEED_T9[x][1] for x in s], "x:", label="seed avg (Table 9)")
    plots.finish(fig, ax, out / "gold_snr.png", "SNR [dB] (per channel, per sample)",
                 "3-D position error [mm]", "Table 9 analogue: Gold n = 9, 81 points at 1 m",
                 7, 120)


def _t6_table(L, rows, seed_cols=True):
    L.append("| H [m] | SNR [dB] | max [mm] | avg [mm] | std [mm] | RMSE [mm] | CRLB rms [mm] "
             "| RMSE/CRLB | sensor avg [um] | clipped |" + (" seed max / avg / std [mm] |"
                                                            if seed_cols else ""))
    L.append("|---" * (11 if seed_cols else 10) + "|")
    for r in rows:
        sd = SEED_T6.get((r["height_mm"], r["snr_db"]))
        sds = f" {sd[0]} / {sd[1]} / {sd[2]} |" if sd else " - |"
        L.append(f"| {r['height_mm'] / 1e3:g} | {r['snr_db']:g} | {r['max']:.3f} | "
                 f"{r['avg']:.3f} | {r['std']:.3f} | {r['rmse']:.3f} | {r['crlb_rms_mm']:.3f} | "
                 f"{r['rmse'] / r['crlb_rms_mm']:.2f} | {r['sensor_avg_um']:.2f} | "
                 f"{r['n_clipped']} |" + (sds if seed_cols else ""))


def _markdown(t6, t6c, circ, g9, trials, elapsed):
    L = []
    L.append("# psdrx model report\n")
    L.append("Generated by `make model-report` (`python -m psdrx.model_report --out build/report`); "
             "every number below is from seeded simulations of the full sample-domain chain "
             "(`psdrx.scenario.simulate` -> `psdrx.reference` -> `solve`), regenerated "
             f"identically by that command (this run: {elapsed:.0f} s).  SNR is per channel, "
             "per sample, at the ADC input, before filtering (docs/model.md); the CRLB column "
             "is the rms 3-D bound sqrt(sX^2 + sY^2 + sZ^2) of `psdrx.crlb.position_crlb` for "
             "the true amplitudes, the noise sigma and N samples of the window.\n")
    L.append("## Table 6 analogue (tone 50 kHz, impact point (4.5, 4.5) mm)\n")
    L.append(f"Plane square to the optical axis at H, agent at (H 4.5/16, H 4.5/16, H), "
             f"window {WINDOW} samples (10.22 ms, 511 periods) after {SKIP} settling samples, "
             f"{trials} trials per row, each a fresh noise realisation and start phase; "
             "receiver: boxcar /25, Butterworth band-pass order 4, bw 2 kHz, noise floor "
             f"from the {rcv.ToneConfig().noise_hz / 1e3:g} kHz band.  At this corner the whole photocurrent lands on X2; "
             "X1, Y1, Y2 carry no signal.\n")
    _t6_table(L, t6)
    L.append("\nThe same chain with the agent on the optical axis (impact point (0, 0), all four "
             "channels carry signal), H = 4 m: the receiver reaches the CRLB there, so the "
             "excess at the corner is the estimator's behaviour on signal-free channels "
             "(see the discussion).\n")
    _t6_table(L, t6c, seed_cols=False)
    L.append("\n![Table 6 analogue](table6.png)\n")
    L.append("## Static circle (r = 500 mm at 2.5 m)\n")
    L.append(f"{circ['n_points']} static points, tone 50 kHz, SNR {circ['snr_db']:g} dB, lens "
             f"k1 = {circ['lens']['k1']}, plane calibrated from a simulated 3 x 3 template "
             f"(400 mm pitch) measured with the same chain (calibration residual "
             f"{circ['plane_cal']['rms_residual_mm']:.3f} mm rms).\n")
    L.append("| fitted radius [mm] | radial rms about fit [mm] | RMSE vs truth [mm] | "
             "max [mm] | avg [mm] | RMSE, true plane [mm] | CRLB rms [mm] | "
             "seed RMSE / max [mm] |")
    L.append("|---|---|---|---|---|---|---|---|")
    L.append(f"| {circ['fitted_radius_mm']:.3f} | {circ['radial_rms_mm']:.3f} | "
             f"{circ['rmse']:.3f} | {circ['max']:.3f} | {circ['avg']:.3f} | "
             f"{circ['rmse_true_plane_mm']:.3f} | {circ['crlb_rms_mm']:.3f} | 2.21 / 3.43 |")
    L.append("\n![circle](circle.png)\n")
    L.append("## Table 9 analogue (Gold n = 9, 81-point 200 x 200 mm grid at 1 m)\n")
    L.append("One code period (511 chips, 102,200 samples) per point, emitter clock offset "
             "uniform in +-100 ppm, random code phase; receiver: I/Q at half-chip rate, "
             "circular correlation over all 1022 half-chip lags on the channel sum, "
             "per-electrode magnitude at the peak with the off-peak floor removed.\n")
    L.append("| SNR [dB] | max [mm] | avg [mm] | std [mm] | RMSE [mm] | CRLB rms [mm] | "
             "not detected | clipped | seed max / avg / std [mm] |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    for r in g9:
        sd = SEED_T9[r["snr_db"]]
        L.append(f"| {r['snr_db']:g} | {r['max']:.3f} | {r['avg']:.3f} | {r['std']:.3f} | "
                 f"{r['rmse']:.3f} | {r['crlb_rms_mm']:.3f} | {r['n_not_detected']}/"
                 f"{r['n_points']} | {r['n_clipped']} | {sd[0]} / {sd[1]} / {sd[2]} |")
    L.append("\n![Gold SNR sweep](gold_snr.png)\n")
    L.append(_discussion(t6, t6c, circ, g9))
    return "\n".join(L) + "\n"


def _discussion(t6, t6c, circ, g9):
    """'Why our numbers differ' section, with the figures of this run."""
    r = {(x["height_mm"], x["snr_db"]): x for x in t6}
    c = {x["snr_db"]: x for x in t6c}
    g = {x["snr_db"]: x for x in g9}
    ratio = [x["rmse"] / x["crlb_rms_mm"] for x in t6]
    ratio_c = [x["rmse"] / x["crlb_rms_mm"] for x in t6c]
    r20 = r.get((4000.0, 20.0))
    gain_db = 10 * np.log10(WINDOW / 2)
    L = ["## Why our numbers differ from the paper's\n"]
    L.append(
        f"* **SNR definition.** The seed never defines its SNR. Ours is per channel, per "
        f"sample, at the ADC input, before any filtering. A {WINDOW}-sample window has a "
        f"coherent processing gain of 10 log10(N/2) = {gain_db:.1f} dB, so our \"20 dB\" is an "
        f"amplitude estimate at about {20 + gain_db:.0f} dB: ")
    if r20:
        L[-1] += (f"{r20['avg']:.2f} mm average error at 4 m where the seed reports "
                  f"{SEED_T6[(4000.0, 20.0)][1]} mm, an error ratio "
                  "that corresponds to "
                  f"{20 * np.log10(SEED_T6[(4000.0, 20.0)][1] / r20['avg']):.0f} dB of SNR "
                  "(error ~ 1/sqrt(SNR)). ")
    L[-1] += ("The seed's Table 6 errors fall by about sqrt(10) per 10 dB as ours do, so the "
              "difference is a constant offset in what \"SNR\" means (an SNR after some "
              "processing, or on far fewer effective samples), not a different behaviour.")
    if -20.0 in g and -10.0 in g:
        L.append(
            f"* **Gold sweep.** Here the low-SNR rows agree with the seed in magnitude: "
            f"{g[-20.0]['avg']:.2f} / {g[-10.0]['avg']:.2f} mm average at -20 / -10 dB "
            f"against the seed's {SEED_T9[-20.0][1]} / {SEED_T9[-10.0][1]} mm, and our RMSE sits "
            f"at the CRLB ({g[-20.0]['rmse']:.2f} vs {g[-20.0]['crlb_rms_mm']:.2f} mm at -20 dB). "
            "So the seed's Gold test appears to use a per-sample SNR close to ours while its "
            "tone test does not: the two tables of the paper are not on one SNR scale. Above "
            f"0 dB the seed flattens at 1.4-1.9 mm; ours keeps falling as 1/sqrt(SNR) "
            f"({g.get(30.0, g[-10.0])['avg']:.3f} mm at 30 dB): the seed's floor is systematic "
            "(a moving emitter at 0.2 m/s, template calibration, mechanics) and is absent from "
            "our static simulation.")
    L.append(
        f"* **The corner point.** At (4.5, 4.5) mm the bilinear model puts the whole photocurrent "
        "on X2; X1, Y1 and Y2 carry noise only. Their floor-removed RMS is rectified noise "
        "(clamped at zero, otherwise positive), which pulls the estimate towards the centre and "
        f"costs a constant factor over the CRLB: RMSE/CRLB = {min(ratio):.2f} ... "
        f"{max(ratio):.2f} at the corner against {min(ratio_c):.2f} ... {max(ratio_c):.2f} for "
        "the same chain at the centre, where the band-pass + RMS receiver is efficient. The "
        "CRLB is a bound for unbiased estimators of the signed amplitude; an RMS estimator "
        "cannot be one on a channel without signal.")
    L.append(
        "* **Height.** With the SNR fixed at the ADC (not the emitter power) the sensor-plane "
        "error is the same at every height and the 3-D error scales as H/f, as in the seed.")
    L.append(
        f"* **Static circle.** The radius comes out at {circ['fitted_radius_mm']:.3f} mm with a "
        f"radial scatter of {circ['radial_rms_mm']:.3f} mm about the fit (the CRLB is "
        f"{circ['crlb_rms_mm']:.3f} mm); the RMSE against the truth is {circ['rmse']:.3f} mm with "
        f"the calibrated plane and {circ['rmse_true_plane_mm']:.3f} mm with the true plane, so "
        "the difference is the common error of the plane calibrated from the noisy 9-point "
        "template. The seed's 2.21 mm RMSE is a real measurement with the systematic errors "
        "listed above.")
    return "\n".join(L) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description="psdrx model report")
    ap.add_argument("--out", default="build/report")
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--quick", action="store_true",
                    help="few trials and points (smoke test; numbers not for the report)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    trials = 3 if a.quick else a.trials
    stages = [("Table 6, periphery", lambda: table6(trials=trials)),
              ("Table 6, centre", lambda: table6(trials=trials, heights=(4000.0,),
                                                 impact_mm=(0.0, 0.0), seed=7)),
              ("circle", lambda: circle(n_points=8 if a.quick else 72)),
              ("Table 9, Gold SNR sweep", lambda: gold_sweep(n_grid=2 if a.quick else 9))]
    results = []
    for k, (name, fn) in enumerate(stages, 1):
        # a line at least every 20 s while a stage runs (elapsed; the stages are not timed
        # ahead, so no ETA), and one when it is done
        say = lambda line: print(f"[model-report] {line}", flush=True)  # noqa: E731
        with heartbeat(say, lambda el, name=name: f"{name}: running for {el:.0f} s"):
            t_s = time.perf_counter()
            results.append(fn())
        say(f"{k} of {len(stages)} done: {name} in {time.perf_counter() - t_s:.0f} s")
    t6, t6c, circ, g9 = results
    elapsed = time.perf_counter() - t0
    _plots(out, t6, circ, g9)
    (out / "model_report.md").write_text(_markdown(t6, t6c, circ, g9, trials, elapsed))
    circ_j = {k: v for k, v in circ.items() if k not in ("uv_est", "uv_true")}
    (out / "model_report.json").write_text(json.dumps(dict(table6=t6, table6_centre=t6c, circle=circ_j, gold=g9),
                                                      indent=1))
    print(f"wrote {out / 'model_report.md'} ({elapsed:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
