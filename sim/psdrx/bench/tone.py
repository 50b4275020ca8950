"""make bench-tone (python -m psdrx.bench.tone): impact-point RMSE of the bit-exact tone path
versus the CRLB.

For SNR 0, 10, 20, 30, 40 dB (docs/model.md definition) and four spots on the sensor (SPOTS:
centre, the grid's corner, the diagonal periphery, an edge) it simulates static 50 kHz agents with psdrx.scenario (same set-up as quick_record:
sum-of-four AC amplitude 800 LSB, ambient DC + 100 Hz flicker, ideal lens and TIA), runs the
integer model of psdrx_tone_path (psdrx.hw.tone, bit-exact with the RTL: CIC R=25 order 3,
4 tone bands + the noise band (psdrx.plan.NOISE_HZ, 70 kHz), 4th-order normal-form band-pass,
window 10 ms = K 10 x hop 1 ms) and then the float math: mean square per window, noise floor
removed with the reference band (scaled by the quantised bands' noise gains), amplitude =
sqrt(2 ms) / gain, impact point by seed eq 1-2 (psdrx.psd.impact_point). The second published window (1 ms after the first) of
every record is used, so the filters' start-up transient is outside it. Every record is
also solved by the ML estimator of the bilinear model (psdrx.psd.impact_ml) and set beside
that model's bound (psdrx.crlb.impact_crlb_bilinear).

Output: build/bench/tone.json {"results": [{"snr_db", "spot", "rmse_um", "crlb_um", "bias_um",
"ratio", "bias_sigma", "trials", "rmse_ml_um", "crlb_bilinear_um", "ratio_ml"}, ...], "latency_cycles": n, ...} and a Markdown table next
to it (tone.md). Impact-point figures in um on the sensor.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .. import crlb, design, plan, psd, scenario
from ..calib import remove_noise_floor
from ..hw import tone
from . import BENCH_DIR

# the centre, the corner of the 81-point grid at 1 m (Table 8), the sensor's diagonal
# periphery and the middle of an edge
SPOTS = {"centre": (0.0, 0.0), "grid_corner": (1.6, 1.6), "periphery": (3.6, -3.6),
         "edge": (4.0, 0.0)}
SNRS = (0, 10, 20, 30, 40)
F_AGENT = 50e3


def make_scenario(x_mm, y_mm, snr_db):
    """Static 50 kHz agent whose measured impact point is (x_mm, y_mm), as in quick_record."""
    return scenario.quick_scenario("tone", snr_db, freqs=(F_AGENT,), impact_mm=((x_mm, y_mm),))


def band_gains(p, coefs, fs):
    """|H| of CIC (with its 2**-shift scaling) times |H| of each band at its own centre."""
    from scipy import signal

    freqs = list(plan.TONES_HZ) + [plan.NOISE_HZ]
    x = np.pi * np.asarray(freqs) / fs
    cic = (np.sin(p.decim * x) / np.sin(x)) ** p.cic_order / 2 ** p.cic_shift
    g = []
    for b, f in enumerate(freqs):
        _, h = signal.sosfreqz(design.words_to_sos(coefs[b], p.cfrac), worN=[f], fs=fs / p.decim)
        g.append(abs(h[0]))
    return np.abs(cic) * np.array(g)


def estimate(p, coefs, adc, hop, k):
    """Bit-exact chain on adc (n, trials, 4), then the float math -> (amp (trials, 4), out)."""
    out = tone.run_tone_path(adc, p, coefs, hop, k)
    res = out["res"][1].astype(np.float64)                               # (nbt, trials, 4)
    ms = res / (hop * k)
    band = list(plan.TONES_HZ).index(F_AGENT)
    floor = ms[-1] * design.noise_k(p, coefs)[band]
    ms_net = remove_noise_floor(ms[band], floor)
    gain = band_gains(p, coefs, plan.FS_HZ)[band]
    return np.sqrt(2 * ms_net) / gain, out


def noise_free_bias_um(p, coefs, spot, hop, k):
    """Impact-point error (um) of the chain on a noise-free record: its deterministic bias."""
    x_mm, y_mm = SPOTS[spot]
    rec = scenario.simulate(make_scenario(x_mm, y_mm, None), n_samples=hop * (k + 1) * p.decim, seed=1)
    amp, _ = estimate(p, coefs, rec.adc.astype(np.int64)[:, None, :], hop, k)
    xe, ye = psd.impact_point(amp[0])
    imp = rec.truth[0].impact_mm[0]
    return float(np.hypot(xe - imp[0], ye - imp[1]) * 1e3)


def run_point(p, coefs, snr_db, spot, trials, hop, k, seed0):
    """Returns dict of the figures for one (snr, spot)."""
    x_mm, y_mm = SPOTS[spot]
    sc = make_scenario(x_mm, y_mm, snr_db)
    n = (hop * (k + 1)) * p.decim
    recs = [scenario.simulate(sc, n_samples=n, seed=seed0 + t) for t in range(trials)]
    adc = np.stack([r.adc for r in recs], axis=1).astype(np.int64)      # (n, trials, 4)
    truth = recs[0].truth[0]
    amp_true = truth.amp_lsb[0]
    imp_true = truth.impact_mm[0]
    sigma = recs[0].sigma_lsb
    w = hop * k
    amp, out = estimate(p, coefs, adc, hop, k)
    ok = amp.sum(axis=-1) > 0
    xe, ye = psd.impact_point(amp[ok])
    err = np.stack([xe - imp_true[0], ye - imp_true[1]], axis=-1) * 1e3  # um
    rmse = float(np.sqrt(np.mean(np.sum(err ** 2, axis=-1))))
    bias_vec = err.mean(axis=0)
    bias = float(np.linalg.norm(bias_vec))
    cr = crlb.impact_crlb(amp_true, sigma, w * p.decim)
    crlb_um = float(cr["sr"]) * 1e3
    # the ML estimator under the bilinear model and that model's bound
    xm, ym = psd.impact_ml(amp[ok])
    err_ml = np.stack([xm - imp_true[0], ym - imp_true[1]], axis=-1) * 1e3
    rmse_ml = float(np.sqrt(np.mean(np.sum(err_ml ** 2, axis=-1))))
    crlb_bl_um = float(crlb.impact_crlb_bilinear(amp_true, sigma, w * p.decim)["sr"]) * 1e3
    # per-axis sigma of the estimate, for the bias criterion (bias < 0.1 sigma)
    sig_axis = err.std(axis=0, ddof=1)
    bias_sigma = float(np.max(np.abs(bias_vec) / np.maximum(sig_axis, 1e-12)))
    # the standard error of the mean bias with `trials` samples is sigma/sqrt(trials)
    return {"snr_db": snr_db, "spot": spot, "impact_mm": [x_mm, y_mm], "rmse_um": rmse,
            "crlb_um": crlb_um, "bias_um": bias, "ratio": rmse / crlb_um, "bias_sigma": bias_sigma,
            "rmse_ml_um": rmse_ml, "crlb_bilinear_um": crlb_bl_um, "ratio_ml": rmse_ml / crlb_bl_um,
            "eq12_over_bilinear_bound": rmse / crlb_bl_um,
            "bias_se_sigma": float(1 / np.sqrt(ok.sum())), "trials": int(ok.sum()),
            "amp_true_lsb": [float(v) for v in amp_true], "sigma_lsb": float(sigma),
            "overflow": bool(out["iir_ovf"].any()), "clipped_samples": int(out["clip"].sum())}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m psdrx.bench.tone",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(BENCH_DIR / "tone.json"))
    ap.add_argument("--trials", type=int, default=100, help="records per (SNR, spot)")
    ap.add_argument("--seed", type=int, default=1000)
    args = ap.parse_args(argv)
    if args.trials < 2:
        ap.error("--trials must be >= 2")
    p = tone.ToneHwParams()
    coefs = design.bank_coefs(p)
    hop, k = 400, 10      # 1 ms hop, 10 ms window at 400 kS/s
    t0 = time.time()
    results = []
    for spot in SPOTS:
        nf = noise_free_bias_um(p, coefs, spot, hop, k)
        for i, snr in enumerate(SNRS):
            r = run_point(p, coefs, snr, spot, args.trials, hop, k, args.seed + 7919 * i + (0 if spot == "centre" else 104729))
            r["bias_noise_free_um"] = nf
            r["bias_noise_free_sigma"] = nf / r["crlb_um"]
            results.append(r)
            print(f"  {spot:11s} SNR {snr:2d} dB: RMSE {r['rmse_um']:8.3f} um  CRLB {r['crlb_um']:8.3f} um  "
                  f"ratio {r['ratio']:.3f}  bias {r['bias_um']:.3f} um ({r['bias_sigma']:.3f} sigma); "
                  f"ML {r['rmse_ml_um']:8.3f} um, bilinear CRLB {r['crlb_bilinear_um']:8.3f} um, "
                  f"ratio {r['ratio_ml']:.3f}", flush=True)
    doc = {"results": results, "latency_cycles": p.latency_cycles,
           "latency_note": "clock edges from the last accepted ADC sample of a window to res_valid; "
                           "checked equal to the RTL by sim/tb/tone_path run_latency",
           "cycles_per_decimated_sample": p.cycles_per_dec_sample,
           "config": {"decim": p.decim, "cic_order": p.cic_order, "nbands": p.nbands, "nsec": p.nsec,
                      "bw_hz": plan.BW_HZ, "noise_hz": plan.NOISE_HZ, "hop_dec": hop,
                      "win_hops": k, "window_adc_samples": hop * k * p.decim, "agent_hz": F_AGENT,
                      "trials": args.trials, "seed": args.seed},
           "targets": {"ratio_max": 2.0, "ratio_aim": 1.2, "bias_sigma_max": 0.1, "latency_max": 100},
           "runtime_s": round(time.time() - t0, 1)}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=2) + "\n")
    lines = ["| spot | SNR dB | eq 1-2 RMSE um | CRLB (eq 1-2) um | RMSE/CRLB | bias um (MC) | "
             "bias/sigma (MC, +-SE) | noise-free bias / CRLB | ML RMSE um | CRLB (bilinear) um | "
             "ML/bilinear CRLB | eq 1-2 / ML |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        lines.append(f"| {r['spot']} | {r['snr_db']} | {r['rmse_um']:.3f} | {r['crlb_um']:.3f} | "
                     f"{r['ratio']:.3f} | {r['bias_um']:.3f} | {r['bias_sigma']:.3f} +- "
                     f"{r['bias_se_sigma']:.2f} | {r['bias_noise_free_sigma']:.4f} | "
                     f"{r['rmse_ml_um']:.3f} | {r['crlb_bilinear_um']:.3f} | {r['ratio_ml']:.3f} | "
                     f"{r['rmse_um'] / r['rmse_ml_um']:.3f} |")
    lines.append(f"\nlatency window end -> result ready: {p.latency_cycles} fabric cycles "
                 f"({p.latency_cycles * 10} ns at 100 MHz); {args.trials} records per point, "
                 f"runtime {doc['runtime_s']} s")
    table = "\n".join(lines)
    out.with_suffix(".md").write_text(table + "\n")
    print(table)
    worst = max(r["ratio"] for r in results)
    return 0 if worst <= 2.0 and p.latency_cycles <= 100 else 1


if __name__ == "__main__":
    sys.exit(main())
