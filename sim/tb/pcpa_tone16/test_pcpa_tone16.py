"""cocotb test of the tone path built for the 16-photodiode array (NCH = 16, DECIM = 5).

The same RTL as sim/tb/tone_path (hdl/tone/psdrx_tone_path.v), synthesis parameters
NCH = 16, NBANDS = 4, DECIM = 5 (1 MS/s per channel -> 200 kS/s filter rate), fed with the
multiplexed ADC samples of a PCPA scene (psdrx.pcpa.scene: four beacons at 40/50/60/80 kHz,
a reflecting panel, noise). Every band-pass output word (monitor port), every result word and
every res_seq is compared with the integer model psdrx.hw.tone.run_tone_path(NCH=16); the
first differing index is reported. Then the bearings computed from the RTL's window sums
(amplitude = sqrt(sum of squares)) are checked against the true bearings (FD and LS).
"""

import json
import os

import numpy as np
import pytest

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import ReadOnly, RisingEdge

from psdrx.hw import tone
from psdrx import design
from psdrx.pcpa import array, estimators, scene
from tb.common.tone_tb import assert_equal, send_samples, write_coefs
from tb.runner import SIMULATORS, run

#: run configurations: synthesis parameters and the run-time setup (rate, tones, window)
CONFIGS = {
    # our rate: 1 MS/s per channel, the 40..80 kHz tones, DECIM 5 -> 200 kS/s filter rate
    "own": {"params": {"nch": 16, "nbands": 4, "decim": 5}, "fs": 1e6,
            "tones": [40e3, 50e3, 60e3, 80e3], "noise_hz": 45e3, "bw_hz": 2000.0, "hop": 60, "k": 2},
    # the seed's multiplexed ADC: 40 kS/s per channel, tones below 20 kHz, DECIM 2 -> 20 kS/s
    "seed": {"params": {"nch": 16, "nbands": 4, "decim": 2}, "fs": 40e3,
             "tones": [4e3, 5e3, 6e3, 8e3], "noise_hz": 4.5e3, "bw_hz": 400.0, "hop": 60, "k": 2},
}


def run_cfg() -> dict:
    return json.loads(os.environ["PCPA_TONE_CFG"])


def hw_params() -> tone.ToneHwParams:
    return tone.ToneHwParams(**run_cfg()["params"])


def pcpa_scene(n_samples, fs, tones, seed=3):
    """Multiplexed 16-channel samples (n, 16) at fs per channel, true bearings (4,), the array."""
    rng = np.random.default_rng(seed)
    arr = array.make_array(16, seed=1)
    pose = scene.Pose(2.0, 1.5, heading_deg=37.0)
    beacons = [scene.Beacon(0.05, 1.0, freq_hz=tones[0]), scene.Beacon(4.9, 0.6, freq_hz=tones[1]),
               scene.Beacon(3.5, 3.9, freq_hz=tones[2]), scene.Beacon(0.4, 3.6, freq_hz=tones[3])]
    panel = [scene.Surface(3.0, 1.0, 3.0, 2.0, 0.2)]
    amps = scene.amplitudes(arr, pose, beacons, panel)
    lsb = 1500.0 / amps.sum(axis=0).max()
    x = scene.adc_samples(amps, tones, fs, n_samples, lsb, mux=True, noise_lsb=3.0, rng=rng)
    return x, scene.true_bearings(pose, beacons), arr


class TB:
    """Clock, reset, coefficient writer, stream driver, monitor and result reader."""

    def __init__(self, dut):
        self.dut = dut
        self.p = hw_params()
        self.mon = []
        self.results = []
        for s, v in (("s_axis_tdata", 0), ("s_axis_tvalid", 0), ("cfg_enable", 0), ("cfg_hop", 1),
                     ("cfg_win_hops", 1), ("cfg_coef_we", 0), ("cfg_coef_addr", 0),
                     ("cfg_coef_data", 0), ("cfg_commit", 0), ("res_lock", 0), ("res_rd_addr", 0),
                     ("flags_clear", 0), ("rst", 1)):
            getattr(dut, s).value = v
        cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())

    async def edges(self, n):
        for _ in range(n):
            await RisingEdge(self.dut.clk)

    async def reset(self):
        await self.edges(4)
        self.dut.rst.value = 0
        await self.edges(2)
        cocotb.start_soon(self._monitor())
        cocotb.start_soon(self._reader())

    async def _monitor(self):
        p, dut = self.p, self.dut
        mask = (1 << p.dw) - 1
        while True:
            await RisingEdge(dut.clk)
            await ReadOnly()
            if int(dut.mon_valid.value):
                v = int(dut.mon_data.value)
                lanes = [(v >> (i * p.dw)) & mask for i in range(p.nch)]
                self.mon.append((int(dut.mon_band.value),
                                 [w - (1 << p.dw) if w >> (p.dw - 1) else w for w in lanes]))

    async def _reader(self):
        """On each res_valid: lock, read every {lane, band} word, unlock."""
        p, dut = self.p, self.dut
        while True:
            await RisingEdge(dut.clk)
            await ReadOnly()
            if not int(dut.res_valid.value):
                continue
            seq = int(dut.res_seq.value)
            await RisingEdge(dut.clk)
            dut.res_lock.value = 1
            vals = np.zeros((p.nch, p.nbt), dtype=np.int64)
            for c in range(p.nch):
                for b in range(p.nbt):
                    dut.res_rd_addr.value = (c << p.bw) | b
                    await self.edges(3)
                    await ReadOnly()
                    vals[c, b] = int(dut.res_rd_data.value)
                    await RisingEdge(dut.clk)
            dut.res_lock.value = 0
            self.results.append((seq, vals))

    async def write_coefs(self, coefs):
        await write_coefs(self.dut, self.p, coefs)
        await self.edges(1)

    async def start(self, hop, k):
        self.dut.cfg_hop.value = hop
        self.dut.cfg_win_hops.value = k
        await self.edges(3)
        self.dut.cfg_enable.value = 1
        await self.edges(2)

    async def send(self, x, pause, rng):
        await send_samples(self.dut, x, pause, rng)


@cocotb.test()
async def run_pcpa_scene(dut):
    """PCPA scene samples through the 16-channel path: every word vs the model, then bearings."""
    tb = TB(dut)
    p = tb.p
    cfg = run_cfg()
    hop, k = cfg["hop"], cfg["k"]
    assert p.nch == 16
    await tb.reset()
    coefs = design.bank_coefs(p, tones_hz=cfg["tones"], noise_hz=cfg["noise_hz"], bw_hz=cfg["bw_hz"],
                            fs=cfg["fs"])
    await tb.write_coefs(coefs)
    await tb.start(hop, k)
    n = hop * p.decim * (k + 3)
    x, truth, arr = pcpa_scene(n, cfg["fs"], cfg["tones"])
    await tb.send(x, pause=0.1, rng=np.random.default_rng(1))
    await tb.edges(4 * p.cycles_per_dec_sample + 400)
    model = tone.run_tone_path(x, p, coefs, hop, k)
    # every band-pass output word
    assert len(tb.mon) % p.nbt == 0
    bands = np.array([b for b, _ in tb.mon]).reshape(-1, p.nbt)
    assert_equal("mon_band", bands, np.tile(np.arange(p.nbt), (len(bands), 1)))
    y = np.array([v for _, v in tb.mon], dtype=np.int64).reshape(-1, p.nbt, p.nch)
    assert_equal("band-pass outputs (m, band, ch)", y, model["y"])
    # every result word and sequence number
    assert len(tb.results) == len(model["res"]) == 4, f"{len(tb.results)} result sets, model {len(model['res'])}"
    assert_equal("res_seq", [s for s, _ in tb.results], list(range(1, len(model["res"]) + 1)))
    got = np.stack([r.T for _, r in tb.results])
    assert_equal("window sums (set, band, ch)", got, model["res"])
    assert int(dut.flags.value) == 0, f"flags {int(dut.flags.value):#x}"
    # bearings from the RTL amplitudes of the last window
    amp = np.sqrt(got[-1, :4, :].astype(np.float64))          # (beacon, channel)
    ref = [scene.Beacon(2.0, 0.0)]
    cap_b, cap_v = [], []
    for th in np.arange(0.0, 360.0, 1.0):
        cap_b.append(-th)
        cap_v.append(scene.amplitudes(arr, scene.Pose(0, 0, heading_deg=th), ref)[0])
    cal = estimators.LsCalibration(estimators.build_calibration(cap_b, cap_v, 360))
    for kk in range(4):
        ls = estimators.bearing_ls(amp[kk], cal)["bearing_deg"]
        fd = estimators.bearing_fd(amp[kk])["bearing_deg"]
        e_ls, e_fd = array.wrap_deg(ls - truth[kk]), array.wrap_deg(fd - truth[kk])
        dut._log.info("beacon %d: true %.2f deg, LS %.2f (err %.2f), FD %.2f (err %.2f)",
                      kk, truth[kk], ls, e_ls, fd, e_fd)
        assert abs(e_ls) < 0.5 and abs(e_fd) < 3.0


# --------------------------------------------------------------------------- pytest entry
SOURCES = [f"hdl/tone/{f}" for f in ("psdrx_tone_path.v", "psdrx_cic_decim.v", "psdrx_iir_bank.v",
                                      "psdrx_sumsq.v")] + ["hdl/common/psdrx_sat_shift.v"]


@pytest.mark.parametrize("simulator", SIMULATORS)
@pytest.mark.parametrize("cfg_name", list(CONFIGS))
def test_pcpa_tone16(simulator, cfg_name):
    cfg = CONFIGS[cfg_name]
    params = tone.ToneHwParams(**cfg["params"])
    run(simulator, "psdrx_tone_path", SOURCES, __name__, name=f"pcpa_tone16-nch16-decim{params.decim}",
        parameters=params.verilog_params(), env={"PCPA_TONE_CFG": json.dumps(cfg)})
