"""Run one scenario end to end through the RTL: scenario simulator -> ADC samples -> Verilator
model of psdrx_top (sim/cosim/psdrx_cosim) <- sock: <- the psdrx application (host build or the
ARM build under qemu-arm) -> raw amplitudes and positions.

    python -m psdrx.demo.rtlchain --scenario short_tone --client host --server build/cosim/psdrx_cosim \
        --out build/cosim/short_tone

Writes into --out: samples.bin (int16 [X1,X2,Y1,Y2] quadruples), truth.npz, config.json (the
application's CONFIG.json with its run section), beats.bin (the sample beats the RTL consumed),
raw.jsonl (`psdrx run --raw`: per agent and result set the four amplitudes), positions.jsonl
(`psdrx solve` of raw.jsonl), server.log, client.log and summary.json.
"""

import argparse
import json
import shutil
import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .. import design, scenario as sc
from . import scenarios

TOP = Path(__file__).resolve().parents[3]
HOST_BIN = TOP / "build" / "host" / "psdrx"
ARM_BIN = TOP / "build" / "arm" / "psdrx"
QEMU = ["qemu-arm", "-cpu", "cortex-a9"]


class CosimError(RuntimeError):
    pass


def app_config(preset):
    """The application's CONFIG.json for a preset: intrinsics and electrical calibration of
    the simulated receiver (as after the calibrations of docs/app.md), the plane, and the run
    section without the tone-band words (write_inputs adds them from psdrx.design)."""
    rx = preset.scenario.receiver
    lens = rx.lens
    gains = rx.gains()
    r = preset.run
    agents = [dict(a) for a in r.agents]
    cfg = {
        "psd": {"lx_mm": rx.lx_mm, "ly_mm": rx.ly_mm},
        "lens": {"f_mm": lens.f_mm, "cx_mm": lens.cx_mm, "cy_mm": lens.cy_mm,
                 "k1": lens.k1, "k2": lens.k2},
        "plane": [float(v) for v in preset.scenario.plane.as_tuple()],
        # V = gain (V_raw - offset): the correction of the TIA gain imbalance; band-pass and
        # correlation outputs carry no offset.
        "electrical": {"gain": [float(1.0 / g) for g in gains], "offset": [0.0] * 4},
        "run": {"window_ms": r.window_ms, "hop_ms": r.hop_ms, "noise_band": True,
                "gold_n": r.gold_n, "agents": agents},
    }
    return cfg


def write_inputs(preset, out, seed):
    """Simulate the preset and write samples.bin, truth.npz and config.json."""
    out.mkdir(parents=True, exist_ok=True)
    rec = sc.simulate(preset.scenario, duration_s=preset.duration_s, seed=seed)
    rec.adc.astype("<i2").tofile(out / "samples.bin")
    truth = {}
    for k, t in enumerate(rec.truth):
        for f in ("t_s", "pos_mm", "uv_mm", "impact_mm", "impact_ideal_mm", "in_fov", "amp_lsb",
                  "visible"):
            truth[f"a{k}_{f}"] = getattr(t, f)
    np.savez(out / "truth.npz", sigma_lsb=rec.sigma_lsb, n_clipped=rec.n_clipped, **truth)
    cfg = app_config(preset)
    r = preset.run
    if any("gold_slot" in a for a in r.agents):
        cfg["run"]["gold_acq_shift"] = acq_shift_for(rec.adc)
    cfg["run"].update(design.run_coefs(r.tones, r.noise_hz))
    cfg["run"]["noise_band"] = preset.extra.get("noise_band", True)
    if design.has_tone_and_gold(r.agents) and preset.extra.get("gold_leak", True):
        cfg["run"]["gold_leak"] = design.gold_leak(cfg["run"])
    (out / "config.json").write_text(json.dumps(cfg, indent=2) + "\n")
    return rec


def acq_shift_for(adc, margin=0.75):
    """GOLD_CFG.ACQ_SHIFT for a site: the smallest right shift that keeps the summed half-chip
    words of this record inside the acquisition word (what an installer sets from a survey
    capture; saturation only costs detection margin, never the electrode values)."""
    from ..hw import gold as hw_gold
    p = hw_gold.Params()
    fe = hw_gold.front_end(adc, p)
    peak = int(np.abs(hw_gold.windows(fe.h).sum(axis=1)).max()) if fe.h.size else 0
    lim = margin * (1 << (hw_gold.YW - 1))
    for s in range(16):
        if (peak >> s) < lim:
            return s
    return 15


def solve_lines(raw_text, config_path):
    """`psdrx solve` (host build) on raw records (JSON lines text) -> list of result dicts."""
    p = subprocess.run(client_cmd("host") + ["solve", "--config", str(config_path)],
                       input=raw_text, capture_output=True, text=True, check=False)
    if p.returncode not in (0,):
        raise CosimError(f"psdrx solve exited {p.returncode}: {p.stderr[-1000:]}")
    return [json.loads(l) for l in p.stdout.splitlines() if l.strip()]


def client_cmd(client):
    if client == "host":
        if not HOST_BIN.is_file():
            raise CosimError(f"{HOST_BIN} missing: run `make sw-host`")
        return [str(HOST_BIN)]
    if client == "arm":
        if not ARM_BIN.is_file():
            raise CosimError(f"{ARM_BIN} missing: run `make sw-arm`")
        if not shutil.which(QEMU[0]):
            raise CosimError("qemu-arm not found: run `make setup`")
        return QEMU + [str(ARM_BIN)]
    raise CosimError(f"unknown client {client!r} (host or arm)")


PROGRESS_S = 20.0  # heartbeat period of a long step [s] (a line at least every 30 s)


@contextmanager
def heartbeat(report, status, every_s=PROGRESS_S):
    """While the body runs, call report(status(elapsed seconds)) every every_s seconds from a
    thread (report None: silent)."""
    if report is None:
        yield
        return
    stop = threading.Event()
    t0 = time.monotonic()

    def beat():
        while not stop.wait(every_s):
            report(status(time.monotonic() - t0))

    th = threading.Thread(target=beat, daemon=True)
    th.start()
    try:
        yield
    finally:
        stop.set()
        th.join()


def chain_status(out, el):
    """Progress of a running co-simulation from the beats the RTL consumed so far (beats.bin
    grows while the server runs) against the sample record: PL time done, wall time el [s],
    ETA."""
    total = (out / "samples.bin").stat().st_size // 8
    try:
        # past the record's end the server feeds zeros until the application stops
        done = min((out / "beats.bin").stat().st_size // 8, total)
    except OSError:
        done = 0
    f = done / total if total else 0.0
    eta = f" ETA {el * (1 - f) / f:.0f} s" if f > 0.01 else ""
    return (f"RTL chain {done / sc.FS * 1e3:.1f} of {total / sc.FS * 1e3:.1f} ms PL time "
            f"({100 * f:.0f} %) after {el:.0f} s;{eta}")


def _free_tcp_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_chain(out, server, client="host", timeout_s=3600, pl_reset_at_s=(), irq_timeout_ms=200,
              raw=True, progress=None, transport="unix"):
    """Start the co-simulation server on out/pl.sock, run `psdrx run --raw` against it until
    the sample record ends, then `psdrx solve` on the raw amplitudes.

    transport: "unix" (the server on out/pl.sock, `sock:PATH`) or "tcp" (the server on a free
    loopback port, `sock:tcp:127.0.0.1:PORT`, as the emulated board reaches it).

    pl_reset_at_s: record times [s] at which the server resets the whole PL (fault hook, the
    events go to out/events.jsonl); irq_timeout_ms: `psdrx run --timeout-ms` (PL time: after a
    PL reset the application notices the lost configuration when this wait times out).
    raw=False: `psdrx run` writes the positions itself (positions.jsonl, no raw.jsonl).
    progress: called with a progress line (PL time done, ETA) every PROGRESS_S seconds."""
    sock = out / "pl.sock"
    if sock.exists():
        sock.unlink()
    srv_log = open(out / "server.log", "w")
    t0 = time.monotonic()
    if transport == "unix":
        listen, device = ["--socket", str(sock)], f"sock:{sock}"
        ready = sock.exists
    elif transport == "tcp":
        port = _free_tcp_port()
        listen, device = ["--tcp", f"127.0.0.1:{port}"], f"sock:tcp:127.0.0.1:{port}"
        ready = lambda: "listening on" in (out / "server.log").read_text()
    else:
        raise CosimError(f"unknown transport {transport!r} (unix or tcp)")
    srv_cmd = [str(server), *listen, "--samples", str(out / "samples.bin"),
               "--beats", str(out / "beats.bin"), "--events", str(out / "events.jsonl")]
    if pl_reset_at_s:
        srv_cmd += ["--pl-reset-at-sample",
                    ",".join(str(int(round(t * sc.FS))) for t in sorted(pl_reset_at_s))]
    srv = subprocess.Popen(srv_cmd, stderr=srv_log)
    try:
        for _ in range(600):
            if ready() or srv.poll() is not None:
                break
            time.sleep(0.05)
        if not ready():
            raise CosimError(f"co-simulation server did not start (see {out / 'server.log'})")
        cmd = client_cmd(client) + ["run", "--device", device, "--config",
                                    str(out / "config.json"), "--timeout-ms",
                                    str(int(irq_timeout_ms)), "--output",
                                    str(out / ("raw.jsonl" if raw else "positions.jsonl"))]
        if raw:
            cmd.insert(-2, "--raw")
        with open(out / "client.log", "w") as log, \
                heartbeat(progress, lambda el: chain_status(out, el)):
            rc = subprocess.run(cmd, stderr=log, timeout=timeout_s).returncode
        if rc != 0:
            raise CosimError(f"psdrx run exited {rc}: {(out / 'client.log').read_text()[-2000:]}")
        srv.wait(timeout=60)
    finally:
        if srv.poll() is None:
            srv.kill()
            srv.wait()
        srv_log.close()
    wall = time.monotonic() - t0
    if srv.returncode != 0:
        raise CosimError(f"co-simulation server exited {srv.returncode}: {(out / 'server.log').read_text()[-2000:]}")
    if raw:
        with open(out / "raw.jsonl") as fin, open(out / "positions.jsonl", "w") as fout:
            subprocess.run(client_cmd("host") + ["solve", "--config", str(out / "config.json")],
                           stdin=fin, stdout=fout, stderr=subprocess.DEVNULL, check=False)
    return wall


def chain_args(preset):
    """run_chain keyword arguments a preset asks for (fault hooks: a scheduled PL reset and
    the application's interrupt timeout)."""
    kw = {}
    if preset.extra.get("pl_reset_at_s"):
        kw["pl_reset_at_s"] = tuple(preset.extra["pl_reset_at_s"])
    if preset.extra.get("irq_timeout_ms"):
        kw["irq_timeout_ms"] = preset.extra["irq_timeout_ms"]
    return kw


def read_jsonl(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def main(argv=None):
    ap = argparse.ArgumentParser(description="run one scenario end to end through the RTL")
    ap.add_argument("--scenario", default="short_tone", help=", ".join(sorted(scenarios.PRESETS)))
    ap.add_argument("--client", default="host", choices=["host", "arm"])
    ap.add_argument("--server", default=str(TOP / "build" / "cosim" / "psdrx_cosim"))
    ap.add_argument("--out", default=None)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    try:
        preset = scenarios.get(a.scenario)
        out = Path(a.out or TOP / "build" / "cosim" / a.scenario)
        t0 = time.monotonic()
        write_inputs(preset, out, a.seed)
        t_sim = time.monotonic() - t0
        wall = run_chain(out, Path(a.server), a.client, **chain_args(preset),
                         progress=lambda m: print(f"cosim {a.scenario}: {m}", flush=True))
    except (CosimError, ValueError) as e:
        print(f"cosim: error: {e}", file=sys.stderr)
        return 1
    raw = read_jsonl(out / "raw.jsonl")
    pos = read_jsonl(out / "positions.jsonl")
    print(f"cosim {a.scenario}: {len(raw)} result lines, {sum(p['status'] == 'ok' for p in pos)} ok "
          f"positions; scenario {t_sim:.1f} s, RTL chain {wall:.1f} s wall -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
