"""make bench-gold (python -m psdrx.bench.gold): the seed's Table 9 analogue through the
bit-exact Gold path.

For n = 9 and 10 and SNR -20 ... +30 dB (10 dB steps, docs/model.md definition): ADC records
from the scenario simulator (psdrx.scenario, one static agent, measured impact point
(1.0, -0.5) mm, random code phase and carrier phase per record, 60 ppm clock offset) go
through the bit-exact integer model of psdrx_gold_path (psdrx.hw.gold, identical
word for word to the RTL), and for n = 9 the same at the sensor's diagonal periphery
(PERIPHERY).  Per code period: impact point from the four electrode magnitudes by eq 1-2
and by the ML estimator of the bilinear model (psdrx.psd.impact_ml), detection (detect flag and the peak lag within +-1 half chip of the
true phase); three slots listening to codes nobody sends give the false-alarm rate.
CRLB: known-waveform bound of the impact point (psdrx.crlb, sum g^2 = samples/2), of eq 1-2
(impact_crlb) and of the bilinear model (impact_crlb_bilinear).
Latency: measured on the RTL (Verilator, product timing SPH = 100, n = 10 and n = 9) from
the acceptance of a period's last sample to its last result word, unless --no-rtl.

Writes JSON (--out) and a Markdown table next to it.
"""
import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import crlb, psd, scenario
from ..hw import gold as G
from . import BENCH_DIR, TOP

IMPACT = (1.0, -0.5)
# the sensor's diagonal periphery (n = 9 only), where the bilinear model's bound lies lowest
# below eq 1-2's
PERIPHERY = (3.6, -3.6)
SNRS = (-20, -10, 0, 10, 20, 30)
CODE = 3
UNUSED = (7, 11, 19)


def make_scenario(n, snr_db, ppm, impact=IMPACT):
    """The quick_record scene (2.5 m, f = 16 mm, sum-of-four amplitude 800 LSB, ambient)."""
    return scenario.quick_scenario("gold", snr_db, codes=((n, CODE),), impact_mm=(impact,),
                                   clock_ppm=ppm)


def bench_point(n, snr_db, periods, records, seed0, impact=IMPACT):
    p = G.Params()
    cfg = G.Config(n=n, codes=(CODE,) + UNUSED, acq_shift=10)
    N = G.length(n)
    per = 2 * N * p.sph
    err2, err2_ml, det, fa, trials, fa_trials = [], [], 0, 0, 0, 0
    crlb_sr = crlb_bl = None
    for r in range(records):
        sc = make_scenario(n, snr_db, 60.0, impact)
        # + the next period's first half chips: the last period is published after them
        rec = scenario.simulate(sc, n_samples=periods * per + G.tail_samples(p) + 10,
                                seed=seed0 + r)
        tr = rec.truth[0]
        if crlb_sr is None:
            amp = tr.amp_lsb[0]
            crlb_sr = float(crlb.impact_crlb(amp, rec.sigma_lsb, per, kind="known")["sr"])
            crlb_bl = float(crlb.impact_crlb_bilinear(amp, rec.sigma_lsb, per,
                                                      kind="known")["sr"])
        res = G.run(rec.adc, p, cfg)
        off = tr.code_offset_chips
        for e in res:
            s0 = e.slots[0]
            # true lag: code phase at the period's middle (the clock offset moves it slowly)
            t_mid = (e.g0 + N) * p.sph
            te = off + t_mid * (1 + 60e-6) / (2 * p.sph)
            want = G.expected_lag(te - t_mid / (2 * p.sph), p.sph, n, e.g0)
            dl = abs(s0.lag - want)
            ok_phase = min(dl, 2 * N - dl) <= 1
            trials += 1
            if s0.detect and ok_phase:
                det += 1
            v = np.asarray(s0.mag, dtype=float)
            if v.sum() > 0:
                xy = psd.impact_point(v)
                err2.append((xy[0] - impact[0]) ** 2 + (xy[1] - impact[1]) ** 2)
                xm = psd.impact_ml(v)
                err2_ml.append((xm[0] - impact[0]) ** 2 + (xm[1] - impact[1]) ** 2)
            for s in e.slots[1:]:
                fa_trials += 1
                fa += int(s.detect)
    rmse = float(np.sqrt(np.mean(err2))) if err2 else float("nan")
    rmse_ml = float(np.sqrt(np.mean(err2_ml))) if err2_ml else float("nan")
    return dict(n=n, snr_db=snr_db, impact_mm=list(impact), rmse_um=1000 * rmse,
                crlb_um=1000 * crlb_sr, ratio=rmse / crlb_sr, p_detect=det / trials,
                p_false=fa / fa_trials, periods=trials, rmse_ml_um=1000 * rmse_ml,
                crlb_bilinear_um=1000 * crlb_bl, ratio_ml=rmse_ml / crlb_bl)


#: the cocotb test that measures the latency (run by the simulator, not imported here)
LATENCY_MODULE, LATENCY_TEST = "tb.gold_path.test_gold_path", "test_real_timing"


def rtl_latency(n):
    """Latency [fabric cycles] measured on the RTL: psdrx_gold_path with the product
    parameters (G.Params(), SPH = 100) under Verilator, the testbench's test_real_timing on
    one period of code degree n, built and run by the testbenches' runner (tb.runner); the
    testbench runs inside the simulator, the benchmark does not import it."""
    from tb.runner import rtl, run

    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "lat.json"
        env = {"GOLD_CFG": f"real{n}", "GOLD_LATENCY_FILE": str(out), "GOLD_N": str(n),
               "GOLD_PERIODS": "1"}
        try:
            run("verilator", "psdrx_gold_path", rtl("gold") + ["hdl/common/psdrx_sat_shift.v"],
                LATENCY_MODULE, name=f"gold_path-real{n}", parameters=G.Params().verilog_params(),
                testcases=[LATENCY_TEST], env=env)
        except AssertionError as e:
            raise RuntimeError(f"bench-gold: the RTL latency run failed: {e}") from None
        return json.loads(out.read_text())["latency_cycles"]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m psdrx.bench.gold",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(BENCH_DIR / "gold.json"))
    ap.add_argument("--periods", type=int, default=8, help="code periods per record")
    ap.add_argument("--records", type=int, default=6, help="records per (n, SNR) point")
    ap.add_argument("--no-rtl", action="store_true", help="skip the RTL latency run")
    a = ap.parse_args(argv)
    t0 = time.time()
    results = []
    for n, impact in ((9, IMPACT), (10, IMPACT), (9, PERIPHERY)):
        for i, snr in enumerate(SNRS):
            r = bench_point(n, snr, a.periods, a.records,
                            1000 * n + 17 * i + (0 if impact == IMPACT else 500), impact)
            results.append(r)
            print(f"n={n} {impact} snr={snr:+d} dB rmse={r['rmse_um']:.2f} um "
                  f"crlb={r['crlb_um']:.2f} um ratio={r['ratio']:.2f} pd={r['p_detect']:.3f} "
                  f"pfa={r['p_false']:.3f}; ML {r['rmse_ml_um']:.2f} um, bilinear crlb "
                  f"{r['crlb_bilinear_um']:.2f} um, ratio {r['ratio_ml']:.2f}", flush=True)
    lat = {}
    if not a.no_rtl:
        for n in (10, 9):
            lat[n] = rtl_latency(n)
            print(f"latency n={n}: {lat[n]} cycles", flush=True)
    out = dict(results=results, latency_cycles=max(lat.values()) if lat else None,
               latency_by_n={str(k): v for k, v in lat.items()},
               config=dict(params=G.Params().__dict__, code=CODE, unused=UNUSED, acq_shift=10,
                           thr_ps=G.Config().thr_ps, thr_pm=G.Config().thr_pm,
                           impact_mm=IMPACT, clock_ppm=60.0, periods=a.periods,
                           records=a.records), seconds=round(time.time() - t0, 1))
    path = Path(a.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    lines = ["| n | impact mm | SNR dB | eq 1-2 RMSE um | CRLB (eq 1-2) um | RMSE/CRLB | P_detect "
             "| P_false | ML RMSE um | CRLB (bilinear) um | ML/bilinear CRLB |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        lines.append(f"| {r['n']} | {tuple(r['impact_mm'])} | {r['snr_db']:+d} | "
                     f"{r['rmse_um']:.2f} | {r['crlb_um']:.2f} | {r['ratio']:.2f} | "
                     f"{r['p_detect']:.3f} | {r['p_false']:.3f} | {r['rmse_ml_um']:.2f} | "
                     f"{r['crlb_bilinear_um']:.2f} | {r['ratio_ml']:.2f} |")
    lines.append("\nlatency (RTL, cycles from a period's last sample to its last result word): "
                 f"{lat}")
    table = "\n".join(lines)
    path.with_suffix(".md").write_text(table + "\n")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
