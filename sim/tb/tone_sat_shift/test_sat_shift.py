"""cocotb test of hdl/common/psdrx_sat_shift.v (shared by the tone, Gold and ADC paths):
six configurations, every rounding mode and the toward-zero band, random and edge inputs, each
output word and saturation flag compared with an independent Python-integer reference."""

import random

import pytest

import cocotb
from cocotb.triggers import Timer

from tb.runner import SIMULATORS, run

# (in_w, out_w, shift, round, tz_below) in the order of sat_shift_tb.v
CONFIGS = [(45, 25, 16, 3, 12), (25, 18, 7, 3, 0), (28, 25, 2, 0, 0), (16, 12, 0, 0, 0),
           (12, 16, 3, 2, 0), (20, 8, 5, 1, 0)]


def ref(v, in_w, out_w, shift, rnd, tz):
    """Reference: exact rational v / 2**shift, rounded per mode, clamped."""
    if tz and -(1 << (shift + tz)) <= v < (1 << (shift + tz)):
        rnd = 1
    d = 1 << shift
    if rnd == 0:
        q = v // d
    elif rnd == 1:
        q = -((-v) // d) if v < 0 else v // d
    elif rnd == 2:
        q = (2 * v + d) // (2 * d)
    else:
        q = -((2 * (-v) + d) // (2 * d)) if v < 0 else (2 * v + d) // (2 * d)
    lo, hi = -(1 << (out_w - 1)), (1 << (out_w - 1)) - 1
    return min(max(q, lo), hi), int(q < lo or q > hi)


def signed(v, w):
    return v - (1 << w) if v >> (w - 1) else v


@cocotb.test()
async def run_sat_shift(dut):
    rng = random.Random(3)
    for trial in range(3000):
        vals = []
        for i, (in_w, out_w, shift, rnd, tz) in enumerate(CONFIGS):
            pick = rng.random()
            if pick < 0.3:
                v = rng.randrange(-(1 << (in_w - 1)), 1 << (in_w - 1))
            elif pick < 0.6:     # around the output range edges
                edge = (1 << (out_w - 1)) << shift
                v = rng.choice([edge, -edge]) + rng.randrange(-(4 << shift), 4 << shift)
            elif pick < 0.8:     # around zero and the toward-zero threshold
                t = (1 << (shift + tz)) if tz else (1 << shift)
                v = rng.choice([0, t, -t]) + rng.randrange(-(3 << max(shift, 1)), 3 << max(shift, 1))
            else:                # exact ties
                v = (rng.randrange(-(1 << 10), 1 << 10) << shift) + ((1 << (shift - 1)) if shift else 0)
            v = max(min(v, (1 << (in_w - 1)) - 1), -(1 << (in_w - 1)))
            getattr(dut, f"in{i}").value = v & ((1 << in_w) - 1)
            vals.append(v)
        await Timer(1, unit="ns")
        for i, (in_w, out_w, shift, rnd, tz) in enumerate(CONFIGS):
            got = signed(int(getattr(dut, f"out{i}").value), out_w)
            sat = int(getattr(dut, f"sat{i}").value)
            exp, exp_sat = ref(vals[i], in_w, out_w, shift, rnd, tz)
            assert (got, sat) == (exp, exp_sat), \
                f"trial {trial} config {CONFIGS[i]} in {vals[i]}: RTL ({got}, {sat}) expected ({exp}, {exp_sat})"


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_sat_shift(simulator):
    run(simulator, "sat_shift_tb", ["hdl/common/psdrx_sat_shift.v", "sim/tb/tone_sat_shift/sat_shift_tb.v"],
        __name__, name="sat_shift")
