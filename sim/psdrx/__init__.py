"""psdrx reference model: scenario simulator, float reference receiver, CRLB and reports.

Modules
-------
plan         the signal plan, defined once: sample rate, default tone plan, Gold carrier
psd          corner-electrode (bilinear) PSD model and its exact inverse (seed eq 1-2)
geometry     lens (pinhole + radial distortion), AoA (eq 3-4), plane intersection (eq 14-17)
gold_codes   Gold code family and its LFSR taps (docs/architecture.md),
             ``python -m psdrx.gold_codes N``
scenario     ADC sample stream simulator with ground truth, ``quick_record``
reference    float reference receiver (tone band-pass + RMS, Gold correlation, solve)
calib        electrical calibration, plane and intrinsics calibration (eq 6-12)
workbench    bench error sources and calibration data of a real receiver
crlb         Cramer-Rao bounds for the impact point and the 3-D position
model_report ``make model-report`` (Markdown + PNG in build/report/)
design       tone-path coefficient designer, ``python -m psdrx.design CONFIG.json``
golden       golden vectors of the C application, ``python -m psdrx.golden OUTDIR``
hw           bit-exact integer models of the RTL blocks
ccompile     C sources -> a shared library for ctypes, built on first use (stdlib only)
bench        the benchmarks, ``python -m psdrx.bench.NAME`` (make bench-NAME)
demo         the seed's experiments through the RTL co-simulation (make demo)
pcpa         the 16-photodiode circular array

Units: lengths in mm, angles in rad, times in s, frequencies in Hz, ADC values in LSB.
Channel order is always [X1, X2, Y1, Y2].
"""

CHANNELS = ("X1", "X2", "Y1", "Y2")
