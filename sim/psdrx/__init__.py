"""psdrx reference model: scenario simulator, float reference receiver, CRLB and reports.

Modules
-------
psd        corner-electrode (bilinear) PSD model and its exact inverse (seed eq 1-2)
geometry   lens (pinhole + radial distortion), AoA (eq 3-4), plane intersection (eq 14-17)
gold       Gold code family (docs/architecture.md), ``python -m psdrx.gold N``
scenario   ADC sample stream simulator with ground truth, ``quick_record``
receiver   float reference receiver (tone band-pass + RMS, Gold correlation, solve)
calib      electrical calibration and plane calibration from a template (eq 6-12)
crlb       Cramer-Rao bounds for the impact point and the 3-D position
report     ``make model-report`` (Markdown + PNG in build/report/)

Units: lengths in mm, angles in rad, times in s, frequencies in Hz, ADC values in LSB.
Channel order is always [X1, X2, Y1, Y2].
"""

CHANNELS = ("X1", "X2", "Y1", "Y2")
