#!/usr/bin/env python3
"""Fill run.tone_coefs of a psdrx CONFIG.json with the tone-path coefficient words designed by
the bit-exact model (psdrx.hw.tone.bank_coefs: band-pass per tone + the noise-reference band).

Usage (on the host, from the repository root):
  PYTHONPATH=sim .venv/bin/python sw_arm/tools/tone_coefs.py CONFIG.json \
      [--tones 40000 50000 60000 80000] [--noise 70000] [--bw 2000] [--nsec 2] [--decim 25] \
      [-o OUT.json]
Band b of the PL gets tones[b]; the last band is the noise reference (CAPS2.NOISE_BAND). The
words are written in TONE_COEF_ADDR order b * COEFS_PER_BAND + (s * 4 + k), k = alpha, beta,
g1, g2 (docs/tone_path.md), as unsigned CW-bit integers. Also writes run.noise_k: each tone
band's noise-power gain relative to the noise-reference band, and run.tone_delay: each tone
band's delay from the ADC pins to its sums [ADC samples].
"""

import argparse
import json
import sys

from psdrx.hw import tone


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--tones", type=float, nargs="+", default=list(tone.DEFAULT_TONES_HZ))
    ap.add_argument("--noise", type=float, default=tone.DEFAULT_NOISE_HZ,
                    help="noise-reference band centre [Hz] (default %(default)g: 10 kHz from the "
                         "60 and 80 kHz tones, as far as the tone bands are from each other)")
    ap.add_argument("--bw", type=float, default=tone.DEFAULT_BW_HZ)
    ap.add_argument("--nsec", type=int, default=2)
    ap.add_argument("--decim", type=int, default=25)
    ap.add_argument("-o", "--output", default=None, help="default: overwrite CONFIG")
    a = ap.parse_args(argv)
    cfg = json.load(open(a.config))
    p = tone.ToneHwParams(nbands=len(a.tones), nsec=a.nsec, decim=a.decim)
    coefs = tone.bank_coefs(p, a.tones, a.noise, a.bw)
    words = [w for _, w in tone.coef_writes(p, coefs)]
    per_band = p.nsec * 4
    cfg.setdefault("run", {})["tone_coefs"] = [words[b * per_band:(b + 1) * per_band]
                                                for b in range(p.nbt)]
    # noise power of each tone band relative to the noise-reference band for white ADC noise
    # (CIC droop and band-pass shape), the factor applied to the reference band's sum of
    # squares before it is subtracted
    cfg["run"]["noise_k"] = [float(k) for k in tone.noise_k(p, coefs)]
    # ADC samples from the pins to each tone band's sums (CIC + band-pass group delay at the
    # tone): the application dates a tone set at its window end minus it
    cfg["run"]["tone_delay"] = [int(d) for d in tone.tone_delay(p, coefs, a.tones)]
    with open(a.output or a.config, "w") as f:
        json.dump(cfg, f, indent=2)
        f.write("\n")
    print(f"tone_coefs: {p.nbt} bands x {per_band} words ({a.tones} Hz + noise {a.noise} Hz, "
          f"bw {a.bw} Hz) -> {a.output or a.config}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
