"""Coefficient designer of the tone path (psdrx_tone_path, bit-exact model psdrx.hw.tone):
band-pass words per band, the noise gains and delays the application needs, and the command
that writes them into a psdrx CONFIG.json.

Functions: design_bandpass_float / design_bandpass (one band: Butterworth poles as
normal-form sections, quantised, limit-cycle check), bank_coefs (the tone bands plus the
noise-reference band), noise_k (run.noise_k), tone_leak (run.tone_leak), tone_delay
(run.tone_delay), run_coefs (the four run keys of a config), gold_leak (run.gold_leak, for a
config with tone and Gold agents), report (Markdown table of the default bank).

``python -m psdrx.design CONFIG.json [-o OUT.json | --in-place] [--tones HZ ...] [--noise HZ]
[--bw HZ] [--nsec N] [--decim R]`` completes a config (main; the config goes to stdout
without -o or --in-place); ``python -m psdrx.design --report`` prints the default bank.
Band b of the PL gets tones[b]; the last band is the noise reference (CAPS2.NOISE_BAND).  The words of run.tone_coefs are in TONE_COEF_ADDR order
b * COEFS_PER_BAND + (s * 4 + k), k = alpha, beta, g1, g2 (docs/tone_path.md), as unsigned
CW-bit integers.  `psdrx run` refuses a config whose tone bands in use have no coefficient
words (a PL reset clears them).
"""

import argparse
import json
import sys
from typing import Sequence

import numpy as np

from .hw.tone import ToneHwParams, coef_writes
from .plan import BW_HZ, FS_HZ, NOISE_HZ, SAMPLES_PER_CHIP, TONES_HZ


# --------------------------------------------------------------------------- coefficients
def _section_sos(alpha, beta, g1, g2):
    """Transfer function of one normal-form section (output = old s1) as sos rows (.., 6)."""
    alpha, beta, g1, g2 = (np.asarray(v, dtype=np.float64) for v in (alpha, beta, g1, g2))
    z = np.zeros_like(alpha)
    return np.stack([z, g1, -(alpha * g1 + beta * g2), z + 1.0, -2 * alpha,
                     alpha ** 2 + beta ** 2], axis=-1)


def _state2_sos(alpha, beta, g1, g2):
    """Transfer function from the section input to its second state s2 (for headroom)."""
    alpha, beta, g1, g2 = (np.asarray(v, dtype=np.float64) for v in (alpha, beta, g1, g2))
    z = np.zeros_like(alpha)
    return np.stack([z, g2, beta * g1 - alpha * g2, z + 1.0, -2 * alpha,
                     alpha ** 2 + beta ** 2], axis=-1)


def design_bandpass_float(f0_hz: float, bw_hz: float, fs_dec_hz: float, order: int = 4):
    """Band-pass with the Butterworth poles of `order`, as normal-form sections.

    Returns float array (order/2, 4) = [alpha, beta, g1, g2] per section: poles
    r*exp(+-j theta) of scipy's Butterworth band-pass (alpha = r cos theta, beta = r sin theta),
    one zero per section alternately at z = +1 and z = -1 (the output is the old state, so each
    section is strictly proper: numerator g1 (z^-1 -+ z^-2)). Section gains: every section but
    the last has a peak gain of 1, the last one makes the cascade's peak gain 1.
    """
    from scipy import signal

    if order < 2 or order % 2:
        raise ValueError("order must be even and >= 2")
    lo, hi = f0_hz - bw_hz / 2, f0_hz + bw_hz / 2
    if not (0 < lo < hi < fs_dec_hz / 2):
        raise ValueError(f"band {lo:.1f}..{hi:.1f} Hz outside (0, fs_dec/2 = {fs_dec_hz / 2:.1f})")
    _, p, _ = signal.butter(order // 2, [lo, hi], btype="bandpass", fs=fs_dec_hz, output="zpk")
    upper = p[np.imag(p) > 0]
    if len(upper) != order // 2:
        raise ValueError("band-pass design did not give complex-conjugate pole pairs")
    upper = upper[np.argsort(np.angle(upper))]
    nsec = len(upper)
    alpha, beta = upper.real.copy(), upper.imag.copy()
    sign = np.where(np.arange(nsec) % 2 == 0, 1.0, -1.0)     # zero at +1, -1, +1, ...
    g1 = np.ones(nsec)
    g2 = sign * (1 - sign * alpha) / beta
    w = np.linspace(0, np.pi, 16385)
    for s in range(nsec - 1):
        _, h = signal.sosfreqz(_section_sos(alpha[s], beta[s], g1[s], g2[s])[None], worN=w)
        k = 1.0 / np.max(np.abs(h))
        g1[s] *= k
        g2[s] *= k
    _, h = signal.sosfreqz(_section_sos(alpha, beta, g1, g2), worN=w)
    k = 1.0 / np.max(np.abs(h))
    g1[-1] *= k
    g2[-1] *= k
    return np.column_stack([alpha, beta, g1, g2])


def quantise_coefs(coefs: np.ndarray, cw: int = 18, cfrac: int = 16) -> np.ndarray:
    """Round float coefficients (nsec, 4) to integer words (nsec, 4) = round(c * 2**cfrac).

    Raises ValueError if a coefficient does not fit in cw signed bits.
    """
    words = np.rint(np.asarray(coefs, dtype=np.float64) * (1 << cfrac)).astype(np.int64)
    lo, hi = -(1 << (cw - 1)), (1 << (cw - 1)) - 1
    if words.min() < lo or words.max() > hi:
        raise ValueError(f"coefficient outside {cw}-bit range (Q{cw - cfrac}.{cfrac})")
    return words


def design_bandpass(f0_hz: float, bw_hz: float, order: int, fs_dec_hz: float,
                    cw: int = 18, cfrac: int = 16, lct_w: int = 12) -> np.ndarray:
    """Integer coefficient words (order/2, 4) = [alpha, beta, g1, g2] for one band.

    (f0, bw, order, fs_dec) -> words for cfg_coef_data; see design_bandpass_float.
    Raises ValueError if a quantised pole radius r does not satisfy the limit-cycle-free
    condition sqrt(2) / (1 - r) <= 2**lct_w of psdrx_iir_bank (band too narrow for LCT_W).
    """
    words = quantise_coefs(design_bandpass_float(f0_hz, bw_hz, fs_dec_hz, order), cw, cfrac)
    check_limit_cycle_free(words, cfrac, lct_w)
    return words


def check_limit_cycle_free(words: np.ndarray, cfrac: int = 16, lct_w: int = 12) -> float:
    """Largest sqrt(2)/(1 - r) over the sections of `words`; ValueError if above 2**lct_w."""
    w = np.asarray(words, dtype=np.float64).reshape(-1, 4) / (1 << cfrac)
    r = np.hypot(w[:, 0], w[:, 1])
    if np.any(r >= 1):
        raise ValueError(f"unstable section: pole radius {r.max():.6f} >= 1")
    bound = float(np.max(np.sqrt(2) / (1 - r)))
    if bound > (1 << lct_w):
        raise ValueError(f"band too narrow for LCT_W={lct_w}: sqrt(2)/(1-r) = {bound:.0f} > "
                         f"{1 << lct_w}")
    return bound


def words_to_sos(words: np.ndarray, cfrac: int = 16) -> np.ndarray:
    """Integer words (nsec, 4) to the float sos (nsec, 6) they realise (frequency checks)."""
    w = np.asarray(words, dtype=np.float64) / (1 << cfrac)
    return _section_sos(w[:, 0], w[:, 1], w[:, 2], w[:, 3])


def state_headroom(words: np.ndarray, cfrac: int = 16) -> float:
    """Largest peak gain from the band input to any state word (s1 or s2) of any section."""
    from scipy import signal

    w = np.asarray(words, dtype=np.float64) / (1 << cfrac)
    worst, prev = 0.0, None
    for s in range(len(w)):
        for f in (_section_sos, _state2_sos):
            sos = f(*w[s])[None]
            if prev is not None:
                sos = np.concatenate([prev, sos])
            _, h = signal.sosfreqz(sos, worN=8192)
            worst = max(worst, float(np.max(np.abs(h))))
        prev = words_to_sos(words[:s + 1], cfrac)
    return worst


def bank_coefs(p: ToneHwParams, tones_hz: Sequence[float] = TONES_HZ,
               noise_hz: float = NOISE_HZ, bw_hz: float = BW_HZ,
               fs: float = FS_HZ) -> np.ndarray:
    """Coefficient words (nbt, nsec, 4) for p.nbands tones plus the noise band (last)."""
    if len(tones_hz) != p.nbands:
        raise ValueError(f"need {p.nbands} tone frequencies, got {len(tones_hz)}")
    freqs = list(tones_hz) + [noise_hz]
    return np.stack([design_bandpass(f, bw_hz, 2 * p.nsec, p.fs_dec(fs), p.cw, p.cfrac, p.lct_w)
                     for f in freqs])


# --------------------------------------------------------------------------- float checks
def response_error_db(words: np.ndarray, f0_hz: float, bw_hz: float, fs_dec_hz: float,
                      order: int = 4, cfrac: int = 16, n: int = 4096) -> dict:
    """Quantised versus designed float response of one band.

    Returns max |dB difference| inside the pass band (f0 +- bw/2), and over the whole band
    0..fs/2 where the designed response is above -80 dB.
    """
    from scipy import signal

    cf = design_bandpass_float(f0_hz, bw_hz, fs_dec_hz, order)
    sos_f = _section_sos(cf[:, 0], cf[:, 1], cf[:, 2], cf[:, 3])
    sos_q = words_to_sos(words, cfrac)
    f = np.linspace(1.0, fs_dec_hz / 2 - 1.0, n)
    _, hf = signal.sosfreqz(sos_f, worN=f, fs=fs_dec_hz)
    _, hq = signal.sosfreqz(sos_q, worN=f, fs=fs_dec_hz)
    df = 20 * np.log10(np.abs(hf))
    dq = 20 * np.log10(np.abs(hq))
    pb = np.abs(f - f0_hz) <= bw_hz / 2
    sb = df > -80
    return {"passband_db": float(np.max(np.abs(dq - df)[pb])),
            "above_m80_db": float(np.max(np.abs(dq - df)[sb])),
            "peak_db": float(dq.max())}


def noise_gain(words: np.ndarray, cfrac: int = 16, n: int = 20000) -> float:
    """Sum of the squared impulse response of the quantised band (white-noise power gain)."""
    from scipy import signal

    imp = np.zeros(n)
    imp[0] = 1.0
    h = signal.sosfilt(words_to_sos(words, cfrac), imp)
    return float(np.sum(h * h))


def noise_k(p: ToneHwParams, coefs: np.ndarray, fs: float = FS_HZ,
            n: int = 1 << 14) -> np.ndarray:
    """Noise power of each tone band relative to the noise-reference band (index nbands) for
    white ADC noise, (nbands,): the CIC's aliased noise spectrum (order cic_order; its droop
    differs between, e.g., 40 and 70 kHz by 1.2x in power) weighted by each quantised
    band-pass.  The factor `psdrx run` applies to the reference band's sum of squares before
    subtracting it (CONFIG.json run.noise_k, written by run_coefs)."""
    from scipy import signal

    from .calib import band_noise_ratios, decimated_noise_psd

    fd = fs / p.decim
    f = (np.arange(n) + 0.5) * (fd / 2) / n
    psd = decimated_noise_psd(f, fs, p.decim, order=p.cic_order)
    resp = [signal.sosfreqz(words_to_sos(coefs[b], p.cfrac), worN=f, fs=fd)[1]
            for b in range(p.nbt)]
    return band_noise_ratios(resp, f, psd)


def tone_leak(p: ToneHwParams, coefs: np.ndarray, tones_hz: Sequence[float],
              fs: float = FS_HZ) -> np.ndarray:
    """Cross-band leakage of the bank, (nbt, nbands): entry [b, j] is the power gain of band
    b's quantised band-pass at band j's tone relative to band j's own gain there,
    |H_b(f_j)|^2 / |H_j(f_j)|^2 (1 on the diagonal; row nbands is the noise-reference band).
    The CIC's response at f_j is common to both and cancels.  With tones 10 kHz apart and
    2 kHz bands (order 4) a tone puts about 1e-4 of its power into the neighbouring band:
    for a tone at 30 dB SNR per sample that is some 300 times the white-noise floor of a
    2 kHz band, so the noise-reference band between two tones measures mostly them.  The
    application removes it (CONFIG.json run.tone_leak, written by run_coefs; docs/app.md)."""
    from scipy import signal

    if len(tones_hz) != p.nbands:
        raise ValueError(f"need {p.nbands} tone frequencies, got {len(tones_hz)}")
    fd = fs / p.decim
    g = np.array([[abs(signal.sosfreqz(words_to_sos(coefs[b], p.cfrac), worN=[f], fs=fd)[1][0])
                   ** 2 for f in tones_hz] for b in range(p.nbt)])
    own = np.diag(g[:p.nbands]).copy()
    if not np.all(own > 0):
        raise ValueError("tone_leak: a band-pass has no gain at its own tone")
    out = g / own[None, :]
    out[np.arange(p.nbands), np.arange(p.nbands)] = 1.0
    return out


def tone_delay(p: ToneHwParams, coefs: np.ndarray, tones_hz: Sequence[float],
               fs: float = FS_HZ) -> np.ndarray:
    """Delay from the ADC pins to each tone band's sum of squares [ADC samples], int (nbands,):
    the CIC's group delay cic_order (decim - 1) / 2 plus the quantised band-pass's group delay
    at the band's tone (decimated samples x decim), rounded.  The envelope of a tone reaches
    the window sums this much later, so `psdrx run` dates a tone set at its window end minus
    this delay (CONFIG.json run.tone_delay, written by run_coefs); 2311 ..
    2312 samples = 231 us for the default plan (2 kHz bands; sim/tests/test_tone_delay.py)."""
    from scipy import signal

    if len(tones_hz) != p.nbands:
        raise ValueError(f"need {p.nbands} tone frequencies, got {len(tones_hz)}")
    fd = fs / p.decim
    out = []
    for b, f0 in enumerate(tones_hz):
        gd = sum(float(signal.group_delay((row[:3], row[3:]), w=[f0], fs=fd)[1][0])
                 for row in words_to_sos(coefs[b], p.cfrac))
        out.append(int(round(p.cic_order * (p.decim - 1) / 2 + gd * p.decim)))
    return np.asarray(out, dtype=np.int64)


GOLD_LEAK_MARGIN = 2.0       # gold_leak: the largest leak seen, times this


def has_tone_and_gold(agents) -> bool:
    """A run.agents list with tone and Gold agents (the configs that need run.gold_leak)."""
    return (isinstance(agents, (list, tuple)) and all(isinstance(x, dict) for x in agents)
            and any("band" in x for x in agents) and any("gold_slot" in x for x in agents))


def gold_leak(run: dict, n_sets: int = 40, ppms: Sequence[float] = (-60.0, 60.0),
              seed: int = 1) -> list:
    """run.gold_leak for a config's run section with tone and Gold agents: per tone band b
    (rows, the PL's tone bands) and Gold slot s (columns, 0 .. the highest slot in use) the
    largest unmixed band power sum_c S_b,c that the slot's code alone puts into band b, per
    unit of its channel magnitudes' squares sum_c MAG_c^2, times GOLD_LEAK_MARGIN.  A code's
    BPSK spectrum reaches every band but the carrier's harmonics (docs/tone_path.md, "Tones
    beside Gold codes"); `psdrx run` counts a tone set whose power the detected codes' leakage
    could explain, sum_c S_b,c <= sum_s gold_leak[b][s] sum_c MAG_s,c^2, as no_signal.

    Measured on the bit-exact models (psdrx.demo.modelchain: the tone sets as the application
    unmixes them, the Gold magnitudes, the grid tracking loop off) with one noise-free agent
    per code on the optical axis
    (psdrx.scenario.quick_scenario, 4000 LSB sum-of-four amplitude), at each clock offset of
    ppms, over n_sets tone sets; run needs the keys psdrx run uses (tone_coefs, tone_leak,
    noise_k, noise_band, window_ms, hop_ms, gold_n, agents)."""
    from dataclasses import replace

    from . import scenario as sc
    from .demo import modelchain

    agents = run.get("agents", [])
    gold = {a["gold_slot"]: a["gold_code"] for a in agents if "gold_slot" in a}
    # the tone bands: tone_leak's columns, else the bank's words less the reference band's
    nb = len(run["tone_leak"][0]) if run.get("tone_leak") else len(run["tone_coefs"]) - 1
    n = int(run.get("gold_n", 10))
    if not gold:
        return []
    period = ((1 << n) - 1) * SAMPLES_PER_CHIP
    k = int(round(run["window_ms"] / run["hop_ms"]))
    hop = int(round(run["hop_ms"] * 1e-3 * FS_HZ))
    n_samples = max((n_sets + k) * hop, 3 * period) + period
    out = np.zeros((nb, max(gold) + 1))
    for slot, code in gold.items():
        for ppm in ppms:
            scen = sc.quick_scenario(kind="gold", snr_db=None, codes=((n, code),),
                                     impact_mm=((0.0, 0.0),), clock_ppm=ppm)
            a0 = scen.agents[0]
            scen = replace(scen, agents=(replace(a0, power_lsb=a0.power_lsb * 5.0),))
            rec = sc.simulate(scen, n_samples=n_samples, seed=seed)
            # the grid loop off: the magnitudes of a code at a random sub-chip offset, as in
            # the periods before psdrx run's loop has aligned the grid (aligned, they grow)
            one = dict(run, agents=[{"id": 1, "gold_slot": slot, "gold_code": code}]
                       + [{"id": 2 + b, "band": b} for b in range(nb)], gold_track=False)
            cfg = {"run": one}
            lines = [x for x in modelchain.gold_raw(rec.adc, cfg)[0] if x[3]]
            if not lines:
                raise ValueError(f"gold_leak: code {code} (slot {slot}) not detected alone")
            m2 = float(np.mean([sum(v * v for v in x[2]) for x in lines]))
            sets = modelchain.tone_sets(rec.adc, cfg)[k:]
            for b in range(nb):
                worst = max(sum(max(own[c][b], 0.0) for c in range(4)) for _, own in sets)
                out[b, slot] = max(out[b, slot], GOLD_LEAK_MARGIN * worst / m2)
    return [[float(x) for x in row] for row in out]


def report(p: ToneHwParams = ToneHwParams(), fs: float = FS_HZ) -> str:
    """Markdown table of the default bank: words, quantisation error, noise gain, LC bound."""
    coefs = bank_coefs(p, fs=fs)
    freqs = list(TONES_HZ) + [NOISE_HZ]
    lines = [f"fs_dec = {p.fs_dec(fs):.0f} Hz, bw = {BW_HZ:.0f} Hz, order {2 * p.nsec}, "
             f"coefficients Q{p.cw - p.cfrac}.{p.cfrac} in {p.cw} bits, state {p.sw} bits",
             "",
             "| band Hz | section words [alpha, beta, g1, g2] | pass-band dB err | >-80 dB err "
             "| peak dB | noise gain | sqrt(2)/(1-r) |",
             "|---:|---|---:|---:|---:|---:|---:|"]
    for b, f in enumerate(freqs):
        e = response_error_db(coefs[b], f, BW_HZ, p.fs_dec(fs), 2 * p.nsec, p.cfrac)
        words = "; ".join(str(list(map(int, w))) for w in coefs[b])
        lines.append(f"| {f:.0f} | {words} | {e['passband_db']:.2e} | {e['above_m80_db']:.2e} | "
                     f"{e['peak_db']:+.4f} | {noise_gain(coefs[b], p.cfrac):.6f} | "
                     f"{check_limit_cycle_free(coefs[b], p.cfrac, p.lct_w):.0f} |")
    return "\n".join(lines)


def run_coefs(tones_hz: Sequence[float] = TONES_HZ, noise_hz: float = NOISE_HZ,
              bw_hz: float = BW_HZ, nsec: int = ToneHwParams.nsec,
              decim: int = ToneHwParams.decim) -> dict:
    """The four keys of a config's run section for a band plan: tone_coefs (per band its
    nsec * 4 unsigned CW-bit words), noise_k (each tone band's noise-power gain relative to
    the noise-reference band for white ADC noise, CIC droop and band-pass shape included: the
    factor applied to the reference band's sum of squares before it is subtracted),
    tone_leak (each band's power gain at every tone band's tone, relative to that band's own:
    the cross-band leakage the application unmixes) and tone_delay (ADC samples from the pins to each tone band's sums, CIC + band-pass group
    delay at the tone: the application dates a tone set at its window end minus it)."""
    p = ToneHwParams(nbands=len(tones_hz), nsec=nsec, decim=decim)
    coefs = bank_coefs(p, tones_hz, noise_hz, bw_hz)
    words = [w for _, w in coef_writes(p, coefs)]
    per_band = p.nsec * 4
    return {"tone_coefs": [words[b * per_band:(b + 1) * per_band] for b in range(p.nbt)],
            "noise_k": [float(k) for k in noise_k(p, coefs)],
            "tone_leak": [[float(x) for x in row] for row in tone_leak(p, coefs, tones_hz)],
            "tone_delay": [int(d) for d in tone_delay(p, coefs, tones_hz)]}


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="python -m psdrx.design",
        description="Write the tone-path coefficient words (run.tone_coefs: band-pass per tone "
                    "+ the noise-reference band), run.noise_k, run.tone_leak and run.tone_delay into a psdrx "
                    "CONFIG.json, and run.gold_leak when its run.agents has tone and Gold agents.",
        epilog="Band b of the PL gets tones[b]; the last band is the noise reference.")
    ap.add_argument("config", nargs="?",
                    help="the psdrx CONFIG.json to complete (read; see -o, --in-place)")
    ap.add_argument("--report", action="store_true",
                    help="print the default bank as a Markdown table (words, quantisation error, "
                         "noise gain, limit-cycle bound) instead")
    ap.add_argument("--tones", type=float, nargs="+", default=list(TONES_HZ), metavar="HZ",
                    help="tone of each PL band in band order (default %(default)s)")
    ap.add_argument("--noise", type=float, default=NOISE_HZ, metavar="HZ",
                    help="noise-reference band centre (default %(default)g: 10 kHz from the "
                         "60 and 80 kHz tones, as far as the tone bands are from each other)")
    ap.add_argument("--bw", type=float, default=BW_HZ, metavar="HZ",
                    help="-3 dB bandwidth of every band-pass (default %(default)g)")
    ap.add_argument("--nsec", type=int, default=ToneHwParams.nsec,
                    help="biquad sections per band, as built into the PL (default %(default)s)")
    ap.add_argument("--decim", type=int, default=ToneHwParams.decim,
                    help="CIC decimation, CAPS2.DECIM of the PL (default %(default)s)")
    out = ap.add_mutually_exclusive_group()
    out.add_argument("-o", "--output", default=None, metavar="OUT.json",
                     help="write the completed config to OUT.json (default: stdout)")
    out.add_argument("--in-place", action="store_true", help="rewrite CONFIG.json")
    a = ap.parse_args(argv)
    if a.report:
        print(report())
        return 0
    if a.config is None:
        ap.error("CONFIG.json is required (or --report)")
    try:
        with open(a.config) as f:
            cfg = json.load(f)
    except (OSError, ValueError) as e:
        print(f"psdrx.design: {a.config}: {e}", file=sys.stderr)
        return 1
    if not isinstance(cfg, dict) or not isinstance(cfg.get("run", {}), dict):
        print(f"psdrx.design: {a.config}: not a psdrx config (an object with a \"run\" object)",
              file=sys.stderr)
        return 1
    try:
        run = run_coefs(a.tones, a.noise, a.bw, a.nsec, a.decim)
    except ValueError as e:
        print(f"psdrx.design: {e}", file=sys.stderr)
        return 1
    cfg.setdefault("run", {}).update(run)
    if has_tone_and_gold(cfg["run"].get("agents", [])):   # the codes' leakage into the bands
        try:
            cfg["run"]["gold_leak"] = gold_leak(cfg["run"])
        except (KeyError, TypeError, ValueError) as e:
            print(f"psdrx.design: run.gold_leak: {e}", file=sys.stderr)
            return 1
    text = json.dumps(cfg, indent=2) + "\n"
    dest = a.config if a.in_place else a.output
    if dest is None:
        sys.stdout.write(text)
        dest = "stdout"
    else:
        with open(dest, "w") as f:
            f.write(text)
    print(f"psdrx.design: {len(run['tone_coefs'])} bands x {len(run['tone_coefs'][0])} words "
          f"({a.tones} Hz + noise {a.noise} Hz, bw {a.bw} Hz) -> {dest}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
