"""Bit-exact models of hdl/adc: ADC capture format conversion and the PL test source.

Lanes are signed 16-bit integers (int64 arrays), shape (n_beats, nch), channel order
[X1, X2, Y1, Y2].
"""

import numpy as np

MODE_OFF, MODE_CONST, MODE_RAMP, MODE_PRBS, MODE_REPLAY = 0, 1, 2, 3, 4


def _sext(v, w):
    v = np.asarray(v, dtype=np.int64) & ((1 << w) - 1)
    return np.where(v >> (w - 1), v - (1 << w), v)


def capture_lanes(codes, adc_w=12, offset_binary=False):
    """ADC output codes (n, nch) (unsigned pin values) -> 16-bit lanes (two's complement).

    offset_binary: the ADC's DFS pin selects offset binary; the MSB is inverted.
    """
    c = np.asarray(codes, dtype=np.int64) & ((1 << adc_w) - 1)
    if offset_binary:
        c = c ^ (1 << (adc_w - 1))
    return _sext(c, adc_w)


def lfsr_seeds(nch):
    """Per-lane PRBS seeds: 0xACE1 ^ (0x1111 * c) (16 bits)."""
    return [(0xACE1 ^ (0x1111 * c)) & 0xFFFF for c in range(nch)]


def test_source(mode, n, nch=4, value=None, record=None, rec_len=None, rec_depth=1024):
    """First n beats of psdrx_test_source after a restart into `mode`.

    value: (nch,) signed 16-bit constants (CONST) or ramp steps (RAMP, low 12 bits used);
    record: (depth, nch) lanes for REPLAY, rec_len its length (clamped to 1..rec_depth).
    Returns int64 (n, nch). MODE_OFF (or an unknown mode) raises ValueError: no beats.
    """
    value = np.zeros(nch, dtype=np.int64) if value is None else np.asarray(value, dtype=np.int64)
    k = np.arange(n, dtype=np.int64)[:, None]
    if mode == MODE_CONST:
        return np.broadcast_to(_sext(value, 16), (n, nch)).copy()
    if mode == MODE_RAMP:
        return _sext(k * (value & 0xFFF)[None, :], 12)
    if mode == MODE_PRBS:
        out = np.empty((n, nch), dtype=np.int64)
        for c, s in enumerate(lfsr_seeds(nch)):
            for i in range(n):
                out[i, c] = s & 0xFFF
                bit = ((s >> 15) ^ (s >> 13) ^ (s >> 12) ^ (s >> 10)) & 1
                s = ((s << 1) | bit) & 0xFFFF
        return _sext(out, 12)
    if mode == MODE_REPLAY:
        if record is None:
            raise ValueError("replay needs a record")
        length = rec_depth if rec_len is None else int(rec_len)
        length = 1 if length == 0 else min(length, rec_depth)
        rec = _sext(np.asarray(record, dtype=np.int64), 16)
        return rec[np.arange(n) % length]
    raise ValueError(f"mode {mode} produces no beats")
