"""Named end-to-end scenarios of the co-simulation and the demo (`make cosim SCENARIO=...`).

Each preset builds a `psdrx.scenario.Scenario`, the duration to simulate, and the receiver
settings the application programs into the PL (`run` section of the C application's
CONFIG.json: tone window/hop, bands, Gold family and slots). The seed's experiments
(Rodríguez-Navarro et al. 2017, section 5) are reproduced with the geometry the paper gives:

  spiral_tone     robot on a spiral, plane 4 m below the receiver, 50 kHz tone (seed 5.3)
  spiral_gold     the same with a 1023-chip Gold code (n = 10)
  triangle        three agents at 40/60/80 kHz on a right triangle with 400 mm legs at 2.7 m
  circle          agent on a circle r = 500 mm, plane 2.5 m away and tilted (seed 5.2)
  grid_tone       81-point 200 x 200 mm grid at 1 m, 50 kHz tone (seed Table 8)
  grid_gold       the same grid with a 511-chip Gold code (n = 9)
  short_tone      two tone agents, 25 ms   } the co-simulation test in `make test`
  short_gold      one Gold agent, 42 ms    }
  multi_gold      three Gold codes at once, one 10 dB weaker (multi-access)
  gold_leak_absent_tone  a configured tone agent absent beside a Gold agent (no_signal from
                  the code's leakage, run.gold_leak)

Fault cases (docs/faults.md), each short enough for `make test` (sim/cosim/test_faults.py):

  fault_fov            a tone agent steps out of the field of view and back (no_signal)
  fault_occlusion      a tone agent occluded for 25 ms (no_signal), a second one unaffected
  fault_occlusion_gold a Gold agent occluded for 33 ms (not_detected)
  fault_saturation     a 3 ms flash drives every lane to the rail (adc_saturated)
  fault_saturation_gold the same during a 511-chip Gold period
  fault_neighbour      agents on 50 and 40 kHz plus an unconfigured 45 kHz stranger 6 dB
                       stronger; the baselines with the same noise: fault_neighbour_pair (the
                       two agents, no stranger) and fault_neighbour_alone (the 50 kHz one)
  fault_restart        the PL is reset at 35 ms (pl_restart; the application reprograms it)

Lengths mm, times s, SNR per channel per sample at the ADC (docs/model.md).
"""

from dataclasses import dataclass, field, replace
from typing import Dict, List, Tuple

import numpy as np

from .. import scenario as sc
from ..geometry import Lens, Plane
from ..hw import gold as hw_gold
from ..plan import FS_HZ, NOISE_HZ, SAMPLES_PER_CHIP, TONES_HZ

# samples after a Gold period until the PL publishes it (psdrx.hw.gold.tail_samples)
GOLD_TAIL_SAMPLES = hw_gold.tail_samples(hw_gold.Params())

# The receiver every preset uses: the S5991-01 behind the 16 mm lens with a small optical
# centre offset and barrel distortion, TIA channels matched to 1 % with offsets, as after the
# geometric calibration of [30] (the intrinsics are known to the application).
LENS = Lens(f_mm=16.0, cx_mm=0.04, cy_mm=-0.03, k1=-0.01, k2=0.0)
RECEIVER = sc.Receiver(
    lens=LENS,
    tia_gain=(1.0, 1.0, 1.0, 1.0),
    imbalance=(0.006, -0.004, 0.009, -0.007),
    offset_lsb=(12.0, -7.0, 4.0, -15.0),
)
# Ambient light: DC plus 100 Hz mains flicker with harmonics (LSB at the ADC input).
AMBIENT = sc.Ambient(dc_lsb=(60.0, 55.0, 58.0, 62.0), flicker_lsb=(8.0, 7.0, 8.0, 9.0))


@dataclass(frozen=True)
class RunSettings:
    """What the application programs into the PL for a preset.

    tones: frequency per tone band (Hz); gold_n: code degree (9 or 10); agents: list of
    dicts for the config's run.agents (id + band or gold_slot/gold_code); window/hop in ms."""
    tones: Tuple[float, ...] = TONES_HZ
    noise_hz: float = NOISE_HZ
    window_ms: float = 10.0
    hop_ms: float = 1.0
    gold_n: int = 10
    agents: Tuple[Dict, ...] = ()


@dataclass(frozen=True)
class Preset:
    name: str
    title: str
    scenario: sc.Scenario
    duration_s: float
    run: RunSettings
    # how the report evaluates it: "track" (moving agents), "circle", "grid", "triangle"
    kind: str = "track"
    seed_reference: str = ""
    extra: Dict = field(default_factory=dict)


def _tone_agent(freq, traj, power, name, ppm=0.0):
    return sc.Agent(emission=sc.tone(freq), trajectory=traj, power_lsb=power, clock_ppm=ppm,
                    name=name)


def _gold_agent(n, index, traj, power, name, ppm=0.0):
    return sc.Agent(emission=sc.gold(n, index), trajectory=traj, power_lsb=power,
                    clock_ppm=ppm, name=name)


def spiral_tone(duration_s=1.0, snr_db=30.0):
    plane = Plane.tilted(4000.0, 3.0, -2.0)
    traj = sc.Spiral(r0_mm=20.0, r1_mm=600.0, turns=1.25, duration_s=duration_s)
    agent = _tone_agent(50e3, traj, 16000.0, "robot", ppm=35.0)
    s = sc.Scenario(receiver=RECEIVER, plane=plane, agents=(agent,), ambient=AMBIENT,
                    noise=sc.Noise(snr_db=snr_db))
    run = RunSettings(agents=({"id": 1, "band": 1},))
    return Preset("spiral_tone", "Robot on a spiral at 4 m, 50 kHz tone", s, duration_s, run,
                  "track", "seed 5.3: 50 kHz tone, 10 ms windows, compared with Kinect")


def spiral_gold(duration_s=1.0, snr_db=30.0):
    plane = Plane.tilted(4000.0, 3.0, -2.0)
    traj = sc.Spiral(r0_mm=20.0, r1_mm=600.0, turns=1.25, duration_s=duration_s)
    agent = _gold_agent(10, 3, traj, 16000.0, "robot", ppm=-40.0)
    s = sc.Scenario(receiver=RECEIVER, plane=plane, agents=(agent,), ambient=AMBIENT,
                    noise=sc.Noise(snr_db=snr_db))
    run = RunSettings(gold_n=10, agents=({"id": 1, "gold_slot": 0, "gold_code": 3},))
    return Preset("spiral_gold", "Robot on a spiral at 4 m, 1023-chip Gold code", s, duration_s,
                  run, "track", "seed 5.3: GOLD sequence of 1023 chirps")


def triangle(duration_s=0.06, snr_db=30.0):
    plane = Plane.tilted(2700.0)
    legs = [(-200.0, -200.0), (200.0, -200.0), (-200.0, 200.0)]
    freqs = (40e3, 60e3, 80e3)
    agents = tuple(_tone_agent(f, sc.Static(p), 8000.0, f"ired{k + 1}", ppm=ppm)
                   for k, (f, p, ppm) in enumerate(zip(freqs, legs, (20.0, -55.0, 80.0))))
    s = sc.Scenario(receiver=RECEIVER, plane=plane, agents=agents, ambient=AMBIENT,
                    noise=sc.Noise(snr_db=snr_db))
    run = RunSettings(tones=(40e3, 60e3, 80e3, 50e3),
                      agents=({"id": 1, "band": 0}, {"id": 2, "band": 1}, {"id": 3, "band": 2}))
    return Preset("triangle", "Three agents at 40/60/80 kHz, right triangle, 400 mm legs, 2.7 m",
                  s, duration_s, run, "triangle", "seed 5.3: leg errors 7.7 and 5.2 mm",
                  extra={"legs_mm": 400.0})


def circle(n_points=24, dwell_s=0.014, snr_db=30.0):
    plane = Plane.tilted(2500.0, 8.0, -5.0)
    a = 2 * np.pi * np.arange(n_points) / n_points
    traj = sc.Points(tuple((500.0 * np.cos(x), 500.0 * np.sin(x)) for x in a), dwell_s)
    duration_s = n_points * dwell_s
    agent = _tone_agent(50e3, traj, 7000.0, "ired", ppm=-20.0)
    s = sc.Scenario(receiver=RECEIVER, plane=plane, agents=(agent,), ambient=AMBIENT,
                    noise=sc.Noise(snr_db=snr_db))
    run = RunSettings(agents=({"id": 1, "band": 1},))
    return Preset("circle", f"{n_points} static points on a circle r = 500 mm at 2.5 m (tilted "
                  "plane), 50 kHz tone", s, duration_s, run, "circle",
                  "seed 5.2: radius 496.6 mm, RMSE 2.21 mm, max 3.43 mm",
                  extra={"radius_mm": 500.0, "dwell_s": dwell_s})


def grid_tone(dwell_s=0.014, snr_db=40.0, n=9):
    plane = Plane.tilted(1000.0)
    traj = sc.Grid(spacing_mm=200.0 / (n - 1), nx=n, ny=n, dwell_s=dwell_s)
    agent = _tone_agent(50e3, traj, 1500.0, "ired", ppm=10.0)
    s = sc.Scenario(receiver=RECEIVER, plane=plane, agents=(agent,), ambient=AMBIENT,
                    noise=sc.Noise(snr_db=snr_db))
    run = RunSettings(agents=({"id": 1, "band": 1},))
    return Preset("grid_tone", f"{n * n}-point 200 x 200 mm grid at 1 m, 50 kHz tone", s,
                  n * n * dwell_s, run, "grid", "seed Table 8: 1.30 / 2.28 / 0.49 mm (avg/max/std)",
                  extra={"dwell_s": dwell_s})


def grid_gold(dwell_s=0.0225, snr_db=40.0, n=9):
    plane = Plane.tilted(1000.0)
    traj = sc.Grid(spacing_mm=200.0 / (n - 1), nx=n, ny=n, dwell_s=dwell_s)
    agent = _gold_agent(9, 5, traj, 1500.0, "ired", ppm=-10.0)
    s = sc.Scenario(receiver=RECEIVER, plane=plane, agents=(agent,), ambient=AMBIENT,
                    noise=sc.Noise(snr_db=snr_db))
    run = RunSettings(gold_n=9, agents=({"id": 1, "gold_slot": 0, "gold_code": 5},))
    return Preset("grid_gold", f"{n * n}-point 200 x 200 mm grid at 1 m, 511-chip Gold code", s,
                  n * n * dwell_s, run, "grid", "seed Table 8: 1.37 / 2.66 / 0.61 mm (avg/max/std)",
                  extra={"dwell_s": dwell_s})


def short_tone(duration_s=0.025, snr_db=30.0):
    """A short tone run: two tone agents at once (the co-simulation test in `make test`)."""
    plane = Plane.tilted(2500.0, 4.0, 0.0)
    a1 = _tone_agent(50e3, sc.Static((120.0, -80.0)), 8000.0, "tone50", ppm=25.0)
    a2 = _tone_agent(80e3, sc.Static((-300.0, 220.0)), 6000.0, "tone80", ppm=-60.0)
    s = sc.Scenario(receiver=RECEIVER, plane=plane, agents=(a1, a2), ambient=AMBIENT,
                    noise=sc.Noise(snr_db=snr_db))
    run = RunSettings(agents=({"id": 1, "band": 1}, {"id": 2, "band": 3}))
    return Preset("short_tone", "Short run: two tone agents (50 and 80 kHz) at 2.5 m", s,
                  duration_s, run, "track")


def short_gold(duration_s=0.042, snr_db=30.0):
    """A short Gold run: one n = 9 code (the co-simulation test in `make test`)."""
    plane = Plane.tilted(2500.0, 4.0, 0.0)
    a1 = _gold_agent(9, 7, sc.Static((-150.0, 60.0)), 8000.0, "gold7", ppm=-30.0)
    s = sc.Scenario(receiver=RECEIVER, plane=plane, agents=(a1,), ambient=AMBIENT,
                    noise=sc.Noise(snr_db=snr_db))
    run = RunSettings(gold_n=9, agents=({"id": 1, "gold_slot": 0, "gold_code": 7},))
    return Preset("short_gold", "Short run: one 511-chip Gold code at 2.5 m", s, duration_s, run,
                  "track")


def multi_gold(duration_s=0.0615, snr_db=30.0):
    """Multi-access: three n = 9 codes at once, the third 10 dB weaker (requirement: each found at
    the right phase and measured). Accuracy is limited by the codes' cross-correlation."""
    plane = Plane.tilted(2500.0, 4.0, 0.0)
    agents = (_gold_agent(9, 7, sc.Static((-150.0, 60.0)), 8000.0, "gold7", ppm=-30.0),
              _gold_agent(9, 200, sc.Static((250.0, 180.0)), 8000.0, "gold200", ppm=70.0),
              _gold_agent(9, 401, sc.Static((100.0, -250.0)), 8000.0 / np.sqrt(10.0), "gold401",
                          ppm=15.0))
    s = sc.Scenario(receiver=RECEIVER, plane=plane, agents=agents, ambient=AMBIENT,
                    noise=sc.Noise(snr_db=snr_db))
    run = RunSettings(gold_n=9, agents=({"id": 1, "gold_slot": 0, "gold_code": 7},
                                        {"id": 2, "gold_slot": 1, "gold_code": 200},
                                        {"id": 3, "gold_slot": 2, "gold_code": 401}))
    return Preset("multi_gold", "Three 511-chip Gold codes at once, one 10 dB weaker, 2.5 m", s,
                  duration_s, run, "track")


def gold_leak_absent_tone(duration_s=0.035, snr_db=50.0, leak=True, noise_band=True):
    """A receiver with a tone agent and a Gold agent configured, the tone agent absent: its
    band (100 kHz, noise reference 150 kHz, the Gold carrier's harmonics) holds only what the
    code leaks into it, which `psdrx run` must give as no_signal (run.gold_leak; leak=False:
    the same config without the key; noise_band=False: run.noise_band off, no noise floor)."""
    plane = Plane.tilted(2500.0, 4.0, 0.0)
    a1 = _gold_agent(9, 7, sc.Static((-150.0, 60.0)), 16000.0, "gold7", ppm=-30.0)
    s = sc.Scenario(receiver=RECEIVER, plane=plane, agents=(a1,), ambient=AMBIENT,
                    noise=sc.Noise(snr_db=snr_db))
    run = RunSettings(tones=(100e3, 50e3, 60e3, 80e3), noise_hz=150e3, gold_n=9,
                      agents=({"id": 1, "band": 0},
                              {"id": 2, "gold_slot": 0, "gold_code": 7}))
    return Preset("gold_leak_absent_tone" + ("" if leak else "_noleak")
                  + ("" if noise_band else "_nofloor"),
                  "A configured 100 kHz tone agent absent beside a 511-chip Gold agent", s,
                  duration_s, run, "track", extra={"gold_leak": leak, "noise_band": noise_band})


# --------------------------------------------------------------------------- fault cases
# The agents of the fault cases: 2.5 m plane, a 50 kHz agent near the axis and an 80 kHz one
# off axis (short_tone's), fixed carrier phases so that scenarios that differ only in one agent
# draw the same noise (the random generator is not used for the phases).
FAULT_PLANE = Plane.tilted(2500.0, 4.0, 0.0)
FAULT_TONE_RUN = RunSettings(agents=({"id": 1, "band": 1}, {"id": 2, "band": 3}))


def _fault_tone(freq, traj, power, name, ppm, phase, occlusions=()):
    return sc.Agent(emission=sc.tone(freq), trajectory=traj, power_lsb=power, clock_ppm=ppm,
                    name=name, phase_rad=phase, occlusions=tuple(occlusions))


def _fault_scenario(agents, flashes=()):
    return sc.Scenario(receiver=RECEIVER, plane=FAULT_PLANE, agents=tuple(agents),
                       ambient=AMBIENT, noise=sc.Noise(snr_db=30.0), flashes=tuple(flashes))


def fault_fov(dwell_s=0.03):
    """Agent 1 (50 kHz) stays 30 ms at a point, steps out of the field of view (1.1 m off
    axis at 2.5 m: the spot is off the sensor) for 30 ms, and comes back to another point for
    30 ms; agent 2 (80 kHz) stays in view."""
    traj = sc.Points(((120.0, -80.0), (1100.0, -80.0), (-200.0, 150.0)), dwell_s)
    a1 = _fault_tone(50e3, traj, 8000.0, "tone50", 25.0, 0.3)
    a2 = _fault_tone(80e3, sc.Static((-300.0, 220.0)), 6000.0, "tone80", -60.0, 1.1)
    return Preset("fault_fov", "Fault: a 50 kHz agent leaves the field of view for 30 ms",
                  _fault_scenario((a1, a2)), 3 * dwell_s, FAULT_TONE_RUN, "fault",
                  extra={"fault": "fov", "absent_s": ((dwell_s, 2 * dwell_s),)})


def fault_occlusion(t0_s=0.03, t1_s=0.055, duration_s=0.085):
    """Agent 1 (50 kHz, static) is occluded from 30 to 55 ms (1 ms fades at both ends);
    agent 2 (80 kHz) is not."""
    a1 = _fault_tone(50e3, sc.Static((120.0, -80.0)), 8000.0, "tone50", 25.0, 0.3,
                     occlusions=((t0_s, t1_s),))
    a2 = _fault_tone(80e3, sc.Static((-300.0, 220.0)), 6000.0, "tone80", -60.0, 1.1)
    return Preset("fault_occlusion", f"Fault: a 50 kHz agent occluded from {t0_s * 1e3:g} to "
                  f"{t1_s * 1e3:g} ms", _fault_scenario((a1, a2)), duration_s, FAULT_TONE_RUN,
                  "fault", extra={"fault": "occlusion", "absent_s": ((t0_s, t1_s),)})


def fault_occlusion_gold(t0_s=0.022, t1_s=0.055, periods=8):
    """A 511-chip Gold agent (10.22 ms periods) occluded from 22 to 55 ms."""
    ag = sc.Agent(emission=sc.gold(9, 7), trajectory=sc.Static((-150.0, 60.0)),
                  power_lsb=8000.0, clock_ppm=-30.0, name="gold7", phase_rad=0.7,
                  code_offset_chips=100.0, occlusions=((t0_s, t1_s),))
    run = RunSettings(gold_n=9, agents=({"id": 1, "gold_slot": 0, "gold_code": 7},))
    return Preset("fault_occlusion_gold", f"Fault: a 511-chip Gold agent occluded from "
                  f"{t0_s * 1e3:g} to {t1_s * 1e3:g} ms", _fault_scenario((ag,)),
                  (periods * 511 * SAMPLES_PER_CHIP + GOLD_TAIL_SAMPLES) / FS_HZ, run, "fault",
                  extra={"fault": "occlusion", "absent_s": ((t0_s, t1_s),)})


def fault_saturation(t0_s=0.04, t1_s=0.043, duration_s=0.08):
    """A 3 ms flash (+4000 LSB on every lane) drives the ADC to its upper rail."""
    a1 = _fault_tone(50e3, sc.Static((120.0, -80.0)), 8000.0, "tone50", 25.0, 0.3)
    a2 = _fault_tone(80e3, sc.Static((-300.0, 220.0)), 6000.0, "tone80", -60.0, 1.1)
    return Preset("fault_saturation", f"Fault: a {1e3 * (t1_s - t0_s):g} ms flash saturates the "
                  "ADC", _fault_scenario((a1, a2), flashes=(sc.Flash(t0_s, t1_s),)), duration_s,
                  FAULT_TONE_RUN, "fault", extra={"fault": "saturation"})


def fault_saturation_gold(t0_s=0.034, t1_s=0.037, periods=8):
    """A 3 ms flash during the fourth period of a 511-chip Gold agent."""
    ag = sc.Agent(emission=sc.gold(9, 7), trajectory=sc.Static((-150.0, 60.0)),
                  power_lsb=8000.0, clock_ppm=-30.0, name="gold7", phase_rad=0.7,
                  code_offset_chips=100.0)
    run = RunSettings(gold_n=9, agents=({"id": 1, "gold_slot": 0, "gold_code": 7},))
    return Preset("fault_saturation_gold", f"Fault: a {1e3 * (t1_s - t0_s):g} ms flash saturates "
                  "the ADC during a Gold period", _fault_scenario((ag,), (sc.Flash(t0_s, t1_s),)),
                  (periods * 511 * SAMPLES_PER_CHIP + GOLD_TAIL_SAMPLES) / FS_HZ, run, "fault",
                  extra={"fault": "saturation"})


def _neighbour_agents():
    # half short_tone's power: the three together stay inside the ADC range
    a1 = _fault_tone(50e3, sc.Static((120.0, -80.0)), 4000.0, "tone50", 25.0, 0.3)
    a2 = _fault_tone(40e3, sc.Static((-300.0, 220.0)), 4000.0, "tone40", -45.0, 1.1)
    stranger = _fault_tone(45e3, sc.Static((300.0, 300.0)), 8000.0, "stranger45", 60.0, 2.0)
    return a1, a2, stranger


def fault_neighbour(duration_s=0.06):
    """Agents on 50 kHz (band 1) and 40 kHz (band 0), and a stranger on an unconfigured 45 kHz
    tone with twice the amplitude (+6 dB) between them."""
    a1, a2, stranger = _neighbour_agents()
    run = RunSettings(agents=({"id": 1, "band": 1}, {"id": 2, "band": 0}))
    return Preset("fault_neighbour", "Fault: agents on 50 and 40 kHz and an unconfigured 45 kHz "
                  "stranger 6 dB stronger", _fault_scenario((a1, a2, stranger)), duration_s, run,
                  "fault", extra={"fault": "neighbour",
                                  "baselines": ("fault_neighbour_pair", "fault_neighbour_alone")})


def fault_neighbour_pair(duration_s=0.06):
    """fault_neighbour without the stranger: the 50 and 40 kHz agents (same noise)."""
    a1, a2, _ = _neighbour_agents()
    run = RunSettings(agents=({"id": 1, "band": 1}, {"id": 2, "band": 0}))
    return Preset("fault_neighbour_pair", "Baseline: the 50 and 40 kHz agents of fault_neighbour "
                  "without the stranger", _fault_scenario((a1, a2)), duration_s, run, "fault",
                  extra={"fault": "baseline"})


def fault_neighbour_alone(duration_s=0.06):
    """fault_neighbour's 50 kHz agent alone, with the same noise (the baseline)."""
    a1, _, _ = _neighbour_agents()
    run = RunSettings(agents=({"id": 1, "band": 1},))
    return Preset("fault_neighbour_alone", "Baseline: the 50 kHz agent of fault_neighbour alone",
                  _fault_scenario((a1,)), duration_s, run, "fault",
                  extra={"fault": "baseline"})


def fault_restart(reset_s=0.035, duration_s=0.1):
    """The PL is reset (every register to its default) at 35 ms; the application notices it
    when its 20 ms interrupt wait times out, reprograms the PL and goes on."""
    a1 = _fault_tone(50e3, sc.Static((120.0, -80.0)), 8000.0, "tone50", 25.0, 0.3)
    a2 = _fault_tone(80e3, sc.Static((-300.0, 220.0)), 6000.0, "tone80", -60.0, 1.1)
    return Preset("fault_restart", f"Fault: PL reset at {reset_s * 1e3:g} ms",
                  _fault_scenario((a1, a2)), duration_s, FAULT_TONE_RUN, "fault",
                  extra={"fault": "restart", "pl_reset_at_s": (reset_s,), "irq_timeout_ms": 20})


FAULTS = ("fault_fov", "fault_occlusion", "fault_occlusion_gold", "fault_saturation",
          "fault_saturation_gold", "fault_neighbour", "fault_restart")

PRESETS = {
    "spiral_tone": spiral_tone,
    "spiral_gold": spiral_gold,
    "triangle": triangle,
    "circle": circle,
    "grid_tone": grid_tone,
    "grid_gold": grid_gold,
    "short_tone": short_tone,
    "short_gold": short_gold,
    "multi_gold": multi_gold,
    "gold_leak_absent_tone": gold_leak_absent_tone,
    "fault_fov": fault_fov,
    "fault_occlusion": fault_occlusion,
    "fault_occlusion_gold": fault_occlusion_gold,
    "fault_saturation": fault_saturation,
    "fault_saturation_gold": fault_saturation_gold,
    "fault_neighbour": fault_neighbour,
    "fault_neighbour_pair": fault_neighbour_pair,
    "fault_neighbour_alone": fault_neighbour_alone,
    "fault_restart": fault_restart,
}


def get(name, **kw) -> Preset:
    try:
        return PRESETS[name](**kw)
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; known: {', '.join(sorted(PRESETS))}") from None
