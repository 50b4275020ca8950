"""make demo-site: four receivers over a 4 x 4 m floor, agents crossing their footprints, one
Mosquitto broker with password auth, the fusion service, its live view, and the faults
(broker restart, a receiver dropping off and back, a malformed publisher) -> build/site/report.md.

Two phases:
1. measure: every receiver's ADC record is simulated (psdrx.scenario) with the agents' world
   paths seen from its pose; receiver r1 runs through the RTL co-simulation (Verilator model of
   psdrx_top driven by `psdrx run`, positions written by the C application), r2..r4 through the
   bit-exact model chain (psdrx.demo.modelchain, the integer models of the tone and Gold paths)
   and `psdrx solve`. The co-simulation runs far slower than real time, so this phase records.
2. live: the result sets of all four receivers are published on the broker in the schema of
   `psdrx run --mqtt` by replay publishers, slowed by --slowdown (sim time x N = wall time),
   while `psdrx-site serve` fuses them and Chromium shows the live view; the faults happen on
   the wall clock. The tracks and counters then give the report.
"""

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from . import layout, publisher
from .broker import Broker

USERS = {"rx": "demo-rx", "site": "demo-site", "bad": "demo-bad"}


def world_agents(duration):
    """(id, name, kind, world start, world end): each crosses an overlap of two footprints."""
    return [(1, "tone 100 kHz", "tone", (1700.0, 1250.0), (2300.0, 1350.0)),    # r1 -> r2
            (2, "Gold n=9 #200", "gold", (2800.0, 1700.0), (2900.0, 2300.0)),   # r2 -> r4
            (3, "Gold n=9 #7", "gold", (1250.0, 2300.0), (1300.0, 1700.0)),     # r3 -> r1
            (4, "tone 100 kHz", "tone", (2300.0, 2700.0), (1700.0, 2650.0))]    # r4 -> r3

# The band plan beside Gold agents (docs/tone_path.md, "Tones beside Gold codes"): the tone
# on the Gold carrier's second harmonic, 100 kHz, the noise reference on its third, 150 kHz,
# where the codes' BPSK spectrum has its nulls and one carrier period of the correlators'
# windows integrates a tone to zero. Agents 1 and 4 share the 100 kHz band as cells share a
# frequency: no receiver sees both (agent 1 stays below y = 1400 mm, outside r3's and r4's
# field of view, agent 4 above y = 2600 mm, outside r1's and r2's), and each receiver's
# config names the one it can see. The two codes are never in one receiver's view either
# (agent 2 stays right of x = 2800 mm, agent 3 left of x = 1300 mm), so no receiver sees
# their cross-correlation (docs/gold_path.md, "Several codes at once").
TONES, NOISE_HZ = (100e3, 50e3, 60e3, 80e3), 150e3   # RunSettings tones: bands 1..3 unused
TONE_HZ = {1: 100e3, 4: 100e3}
BAND = {1: 0, 4: 0}
BAND0_AGENT = {"r1": 1, "r2": 1, "r3": 4, "r4": 4}
CODE = {2: 200, 3: 7}
SLOT = {3: 0, 2: 1}
POWER = {1: 16000.0, 2: 16000.0, 3: 16000.0, 4: 16000.0}
# what a position averages over, ending at its t: the 10 ms tone window, the n = 9 Gold
# period (511 chips of 20 us)
SPAN_S = {1: 0.010, 2: 511 * 2e-5, 3: 511 * 2e-5, 4: 0.010}


def truth_xy(agents, duration, a, t_sim):
    for aid, _, _, p0, p1 in agents:
        if aid == a:
            u = min(max(t_sim / duration, 0.0), 1.0)
            return p0[0] + u * (p1[0] - p0[0]), p0[1] + u * (p1[1] - p0[1])
    raise KeyError(a)


def measure(site, out, server, psdrx, duration, seed, rtl_receiver="r1", reuse=False):
    """Phase 1: positions.jsonl per receiver (r1 through the RTL, others the model chain)."""
    from psdrx import scenario as sc
    from psdrx.geometry import Plane
    from psdrx.demo import rtlchain, modelchain, scenarios
    agents = world_agents(duration)
    res = {}
    for k, (rid, r) in enumerate(site.receivers.items()):
        d = out / rid
        t0 = time.monotonic()
        sim_agents = []
        for aid, name, kind, p0, p1 in agents:
            a = publisher.to_receiver(r, *p0)[:2]
            b = publisher.to_receiver(r, *p1)[:2]
            traj = sc.Line(tuple(a), tuple(b), duration)
            em = sc.tone(TONE_HZ[aid]) if kind == "tone" else sc.gold(9, CODE[aid])
            sim_agents.append(sc.Agent(emission=em, trajectory=traj, power_lsb=POWER[aid],
                                       clock_ppm=(25.0, -40.0, -30.0, 15.0)[aid - 1], name=name))
        if reuse and (d / "chain.json").exists() and (d / "positions.jsonl").exists():
            res[rid] = json.loads((d / "chain.json").read_text())     # measured before
            continue
        # the noise: 30 dB SNR for a full-power agent, referred to the agent nearest the nadir
        # at the start
        ref = min(range(len(agents)), key=lambda i: math.hypot(agents[i][3][0] - r.tt[0],
                                                              agents[i][3][1] - r.tt[1]))
        snr = 30.0 - 20 * math.log10(max(POWER.values()) / POWER[agents[ref][0]])
        s = sc.Scenario(receiver=scenarios.RECEIVER,
                        plane=Plane.tilted(layout.HEIGHT_MM), agents=tuple(sim_agents),
                        ambient=scenarios.AMBIENT, noise=sc.Noise(snr_db=snr, ref_agent=ref))
        run = scenarios.RunSettings(tones=TONES, noise_hz=NOISE_HZ, gold_n=9, agents=tuple(
            {"id": aid, "band": BAND[aid]} if kind == "tone" else
            {"id": aid, "gold_slot": SLOT[aid], "gold_code": CODE[aid]}
            for aid, _, kind, _, _ in agents
            if not (kind == "tone" and BAND[aid] == 0 and aid != BAND0_AGENT[rid])))
        preset = scenarios.Preset(rid, f"site receiver {rid}", s, duration, run)
        rtlchain.write_inputs(preset, d, seed + k)
        if rid == rtl_receiver:
            rtlchain.run_chain(d, server, "host", raw=False)
            chain = "RTL co-simulation (Verilator psdrx_top + psdrx run)"
        else:
            cfg = json.loads((d / "config.json").read_text())
            beats = np.fromfile(d / "samples.bin", "<i2").reshape(-1, 4)
            g = modelchain.gold_raw(beats, cfg)
            glines = g[0] if g else []
            # the tone lines with psdrx run's status (no_signal: no power, under the noise
            # floor or within the codes' leakage); a Gold line carries its centroid offset,
            # as psdrx run --raw writes it, or not_detected
            rows = [(t, a, v, None, st) for t, a, v, st in
                    modelchain.tone_raw_status(beats, cfg, glines)]
            rows += [(t, a, v, dt, None if det else "not_detected")
                     for t, a, v, det, dt in glines]
            rows.sort(key=lambda x: x[0])
            raw = "".join(json.dumps({"t": t, "agent": a, "v": [float(x) for x in v],
                                      **({} if dt is None else {"dt": dt}),
                                      **({} if st is None else {"status": st})}) + "\n"
                          for t, a, v, dt, st in rows)
            lines = rtlchain.solve_lines(raw, d / "config.json")
            with open(d / "positions.jsonl", "w") as f:
                for ln in lines:
                    f.write(json.dumps(ln) + "\n")
            chain = ("bit-exact model chain (psdrx.hw tone + Gold models, psdrx run's statuses "
                     "in numpy, psdrx solve)")
        (d / "samples.bin").unlink(missing_ok=True)
        (d / "beats.bin").unlink(missing_ok=True)
        res[rid] = {"chain": chain, "seconds": round(time.monotonic() - t0, 1)}
        (d / "chain.json").write_text(json.dumps(res[rid]))
        print(f"[demo-site] {rid}: {chain}: {res[rid]['seconds']} s", flush=True)
    return res


def load_sets(path):
    """positions.jsonl -> [(t, [entries])] grouped by t (one result set per message)."""
    sets = {}
    for line in open(path):
        if not line.strip():
            continue
        p = json.loads(line)
        if p.get("agent") is None or p.get("t") is None:
            continue
        sets.setdefault(round(p["t"] * 1e5), []).append(p)
    return sorted((min(e["t"] for e in v), v) for v in sets.values())


CHROMIUM = ["chromium", "--headless", "--no-sandbox", "--disable-gpu",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--no-first-run"]


def screenshot(url, path):
    with tempfile.TemporaryDirectory() as prof:
        p = subprocess.Popen(CHROMIUM + [f"--user-data-dir={prof}", "--window-size=1180,760",
                                         "--virtual-time-budget=2000", f"--screenshot={path}",
                                         url + "?poll=100"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
        try:
            p.wait(timeout=90)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def live(site, out, slowdown, duration):
    """Phase 2: broker, service, replay publishers with the faults, screenshot."""
    events = {}
    b = Broker(USERS, workdir=str(out / "broker")).start()
    sp = out / "site.json"
    site.save(sp)
    env = dict(os.environ)
    svc = subprocess.Popen([sys.executable, "-m", "psdrx_site", "serve", "--site", str(sp),
                            "--broker", b.url("site"),
                            # a track is lost after 50 ms of simulated time (5 Gold periods)
                            "--lost-ms", str(50.0 * slowdown), "--record-tracks",
                            str(out / "tracks.jsonl"), "--state-out", str(out / "state.json")],
                           stdout=subprocess.PIPE, text=True, env=env)
    url = json.loads(svc.stdout.readline())["http"]
    sets = {rid: load_sets(out / rid / "positions.jsonl") for rid in site.receivers}
    wall_len = duration * slowdown
    t0 = time.monotonic() + 1.0
    fault_rx = "r3"
    off = (0.45 * wall_len, 0.65 * wall_len)

    def run(rid):
        p = publisher.Publisher(b.url("rx"), rid)
        down = False
        for t, ents in sets[rid]:
            due = t0 + t * slowdown
            d = due - time.monotonic()
            if d > 0:
                time.sleep(d)
            now = time.monotonic() - t0
            if rid == fault_rx and off[0] <= now < off[1]:
                if not down:
                    p.close(clean=False)                 # dropped off: the broker sends its will
                    down = True
                continue
            if down:
                p = publisher.Publisher(b.url("rx"), rid)
                down = False
            # the receiver's clock runs at wall speed: t in the message = t_sim x slowdown;
            # each entry's span (its tone window or Gold period) as psdrx run --mqtt adds it
            p.send(t * slowdown, [dict(e, t=t * slowdown, span=SPAN_S[e["agent"]] * slowdown)
                                  for e in ents])
        p.close()

    th = [threading.Thread(target=run, args=(rid,)) for rid in site.receivers]
    for x in th:
        x.start()

    def at(frac):
        d = t0 + frac * wall_len - time.monotonic()
        if d > 0:
            time.sleep(d)

    # the malformed publisher
    at(0.15)
    import paho.mqtt.client as mqtt
    bad = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2)
    bad.username_pw_set("bad", USERS["bad"])
    bad.connect("127.0.0.1", b.port)
    bad.loop_start()
    for body in (b"garbage", b'{"receiver": "r1"}', b'{"receiver": "r2", "session": 1}',
                 json.dumps({"receiver": "r1", "session": 1, "msg": 1, "t": "x",
                             "positions": []}).encode()):
        bad.publish("psdrx/r1/positions", body, qos=1).wait_for_publish(5)
    bad.publish("psdrx/intruder/positions", b"{}", qos=1).wait_for_publish(5)
    bad.disconnect()
    bad.loop_stop()
    events["malformed_publisher"] = (0.15 * wall_len, 0.15 * wall_len)
    at(0.25)
    ta = time.monotonic() - t0
    b.restart(down_s=1.0)
    events["broker_restart"] = (ta, time.monotonic() - t0)
    events[f"{fault_rx}_offline"] = off
    at(0.72)
    screenshot(url, out / "live_view.png")
    events["screenshot"] = (time.monotonic() - t0,) * 2
    for x in th:
        x.join()
    time.sleep(0.5)
    svc.send_signal(signal.SIGTERM)
    svc.wait(timeout=30)
    b.stop()
    return events, t0


def evaluate(site, out, agents, duration, slowdown, events, t0, chains, report_path):
    rec = [json.loads(l) for l in open(out / "tracks.jsonl")]
    st = json.loads((out / "state.json").read_text())
    names = {a[0]: a[1] for a in agents}
    rows, handover, gaps = [], {}, {}
    per_rx_err = {}
    for a in sorted(names):
        r = [x for x in rec if x[1] == a]
        if not r:
            rows.append((a, 0, float("nan"), float("nan")))
            continue
        errs, merr = [], []
        prev = None
        jumps = []
        for ts, _, rid, t_rx, zx, zy, tts, x, y in r:
            # t_rx: the time the measurement stands for (receiver clock: the middle of its
            # window or period); the track after the update stands for tts (service clock),
            # later than ts when the measurement was a past one
            t_sim = t_rx / slowdown
            tx, ty = truth_xy(agents, duration, a, t_sim)
            t_trk = t_rx + tts - ts
            kx, ky = truth_xy(agents, duration, a, t_trk / slowdown)
            errs.append(math.hypot(x - kx, y - ky))
            merr.append(math.hypot(zx - tx, zy - ty))
            per_rx_err.setdefault(rid, []).append(math.hypot(zx - tx, zy - ty))
            if prev is not None and prev[0] != rid:
                # handover: the update from a receiver other than the last one; the jump is
                # the change of the track beyond the motion expected in between
                ptx, pty = truth_xy(agents, duration, a, prev[3] / slowdown)
                jump = math.hypot((x - prev[1]) - (kx - ptx), (y - prev[2]) - (ky - pty))
                jumps.append(jump)
            prev = (rid, x, y, t_trk)
        err = np.array(errs[20:] if len(errs) > 40 else errs)
        rows.append((a, len(r), float(np.sqrt((err ** 2).mean())),
                     float(np.sqrt((np.array(merr) ** 2).mean()))))
        handover[a] = (max(jumps) if jumps else None, len(jumps))
        # gap: the longest interval between two updates that overlaps the fault (from its
        # start to 1 s after its end)
        tsw = np.unique(np.array([x[0] for x in r]) - t0)
        gaps[a] = {}
        for ev, (e0, e1) in events.items():
            if ev == "screenshot":
                continue
            d = [b_ - a_ for a_, b_ in zip(tsw, tsw[1:]) if b_ >= e0 and a_ <= e1 + 1.0]
            gaps[a][ev] = float(max(d)) if d else None
    plot(site, agents, rec, out / "tracks.png", duration)
    c = st["counters"]
    L = ["# Site demo (`make demo-site`)", "",
         f"Four receivers at {layout.HEIGHT_MM / 1000:g} m over a 4 x 4 m floor, footprints "
         f"+-{layout.HALF_FOOTPRINT_MM:g} mm overlapping by 300 mm; four agents crossing from "
         f"one footprint into the next over {duration:g} s of simulated time (two tone agents "
         "sharing 100 kHz in cells no receiver sees together, noise reference 150 kHz: the Gold "
         "carrier's harmonics; two Gold n = 9 codes, 7 and 200); one Mosquitto broker on 127.0.0.1 with a password "
         "file and no anonymous clients; `psdrx-site serve` fusing; the result sets replayed "
         f"onto the broker {slowdown:g} x slower than simulated time (wall {duration * slowdown:g} s).",
         "", "## How each receiver was measured", "",
         "| receiver | chain | phase-1 time [s] |", "|---|---|---|"]
    for rid, v in chains.items():
        L.append(f"| {rid} | {v['chain']} | {v['seconds']} |")
    L += ["", "r1's positions are what `psdrx run` computed from the RTL (Verilator) of the PL; "
          "r2..r4's come from the bit-exact integer models of the PL and `psdrx solve`. All four "
          "are published by replay publishers in the `psdrx run --mqtt` schema, without "
          "covariance (`psdrx run --mqtt` computes it from `output.amp_sigma`; here the site's "
          "`default_sigma_mm` weighs every receiver alike).", "",
          "## Tracks", "", "| agent | updates | track RMSE [mm] | measurement RMSE [mm] | "
          "largest handover jump [mm] (handovers) |", "|---|---|---|---|---|"]
    for a, n, rm, mm in rows:
        j, nj = handover.get(a, (None, 0))
        L.append(f"| {a} {names[a]} | {n} | {rm:.2f} | {mm:.2f} | "
                 f"{'-' if j is None else f'{j:.2f}'} ({nj}) |")
    L += ["", "RMSE: world distance of each measurement to the simulated path at the time it "
          "stands for (the middle of its tone window or Gold period: `span`), and of the track "
          "after each update at the track's time, first 20 updates of each track left "
          "out (filter start). Handover jump: change of the track at an update from a different "
          "receiver than the previous one, minus the motion on the simulated path in between.",
          "", "Measurement RMSE per receiver (all agents): " +
          ", ".join(f"{rid} {math.sqrt(np.mean(np.square(v))):.2f} mm"
                    for rid, v in sorted(per_rx_err.items())), "",
          "## Faults (wall time from the start of the replay)", "",
          "| fault | from [s] | to [s] | " + " | ".join(f"gap agent {a} [s]" for a in sorted(names))
          + " |", "|---|---|---|" + "---|" * len(names)]
    for ev, (e0, e1) in events.items():
        if ev == "screenshot":
            continue
        g = " | ".join("-" if gaps[a].get(ev) is None else f"{gaps[a][ev]:.2f}"
                       for a in sorted(names))
        L.append(f"| {ev} | {e0:.2f} | {e1:.2f} | {g} |")
    L += ["", "Gap: the longest interval between two updates of the track that overlaps the fault "
          "(its start .. 1 s after its end); the broker restart includes the clients' reconnect "
          "back-off; a receiver dropping off leaves a gap only where no other receiver sees the "
          "agent. "
          f"(normal update interval: 1 ms of sim time = {slowdown:g} ms wall for tone sets).", "",
          "## Counters of the fusion service", "", "| counter | value |", "|---|---|"]
    for k, v in c.items():
        L.append(f"| {k} | {v} |")
    L += ["", "Receivers as the service saw them at the end:", "",
          "| receiver | state | messages | positions |", "|---|---|---|---|"]
    for r in st["receivers"]:
        L.append(f"| {r['id']} | {r['state']} | {r['msgs']} | {r['positions']} |")
    L += ["", "## Plots", "", "![tracks on the floor plan](tracks.png)", "",
          "![the live view in headless Chromium](live_view.png)", ""]
    report_path.write_text("\n".join(L))
    print("\n".join(L))


def plot(site, agents, rec, path, duration):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    for rid, r in site.receivers.items():
        fp = np.array(r.footprint + [r.footprint[0]])
        ax.plot(fp[:, 0], fp[:, 1], "-", color="#4a90d9", lw=1)
        ax.text(r.tt[0] + 30, r.tt[1] + 30, rid, color="#4a90d9")
    colors = {1: "#d62728", 2: "#2ca02c", 3: "#9467bd", 4: "#ff7f0e"}
    for aid, name, _, p0, p1 in agents:
        ax.plot([p0[0], p1[0]], [p0[1], p1[1]], "k--", lw=0.8)
        r = np.array([(x[7], x[8]) for x in rec if x[1] == aid])
        z = np.array([(x[4], x[5]) for x in rec if x[1] == aid])
        if len(z):
            ax.plot(z[:, 0], z[:, 1], ".", ms=1.5, color=colors[aid], alpha=0.3)
            ax.plot(r[:, 0], r[:, 1], "-", lw=1.5, color=colors[aid], label=f"{aid}: {name}")
    ax.set_xlim(0, 4000)
    ax.set_ylim(0, 4000)
    ax.set_aspect("equal")
    ax.set_xlabel("world x [mm]")
    ax.set_ylabel("world y [mm]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("fused tracks (lines), measurements (dots), paths (dashed)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    # a zoom on each handover
    fig, axs = plt.subplots(1, len(agents), figsize=(12, 4))
    for ax, (aid, name, _, p0, p1) in zip(axs, agents):
        r = np.array([(x[7], x[8]) for x in rec if x[1] == aid])
        z = np.array([(x[4], x[5]) for x in rec if x[1] == aid])
        if len(r):
            mid = np.array([(p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2])
            ax.plot(z[:, 0], z[:, 1], ".", ms=2, color="0.6")
            ax.plot(r[:, 0], r[:, 1], "-", color=colors[aid])
            ax.set_xlim(mid[0] - 200, mid[0] + 200)
            ax.set_ylim(mid[1] - 200, mid[1] + 200)
        ax.set_aspect("equal")
        ax.set_title(f"{aid}: {name}, overlap zoom", fontsize=9)
    fig.tight_layout()
    fig.savefig(path.with_name("handover.png"), dpi=100)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--server", required=True, help="build/cosim/psdrx_cosim")
    ap.add_argument("--psdrx", required=True, help="build/host/psdrx")
    ap.add_argument("--out", default="build/site")
    ap.add_argument("--duration", type=float, default=0.3, help="simulated seconds")
    ap.add_argument("--slowdown", type=float, default=100.0, help="wall seconds per sim second")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--reuse", action="store_true",
                    help="keep the receivers phase 1 already measured in OUT (rN/chain.json)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    site = layout.grid_site()
    agents = world_agents(a.duration)
    chains_p = out / "chains.json"
    chains = measure(site, out, a.server, a.psdrx, a.duration, a.seed, reuse=a.reuse)
    chains_p.write_text(json.dumps(chains))
    events, t0 = live(site, out, a.slowdown, a.duration)
    evaluate(site, out, agents, a.duration, a.slowdown, events, t0, chains, out / "report.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
