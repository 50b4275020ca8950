#!/usr/bin/env python3
"""Robustness tests of the `psdrx` command line (docs/faults.md, "Hostile input and devices").

Usage: python sw_arm/tests/check_faults_cli.py PSDRX_BINARY FAKE_PL [--emulator "qemu-arm ..."]

Every case is a reproducer with a defined outcome (exit code, message, time bound):
hostile sock: servers (fake_pl modes: a WAIT_IRQ that never answers + SIGTERM/SIGINT, a
server trickling one byte per second, interrupts without news, a SCRATCH that stays 0),
strict integer options, probe's JSON escaping, a replay line over 255 characters, config
ranges and messages (duplicate key position, plane behind the receiver, band 7, /dev/zero,
a missing file), calibration inputs (flat field of +-1e308, a capture without newlines).
Exits 1 with the first failure.
"""

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time


class Fail(Exception):
    pass


def run(cmd, inp=None, timeout=60):
    t0 = time.monotonic()
    try:
        p = subprocess.run(cmd, input=inp, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise Fail(f"{' '.join(cmd[-6:])}: no exit within {timeout} s")
    return p.returncode, p.stdout, p.stderr, time.monotonic() - t0


def expect(cmd, code, msg, inp=None, timeout=60, max_s=None, what=""):
    rc, out, err, dt = run(cmd, inp, timeout)
    if rc != code or msg not in err:
        raise Fail(f"{what or ' '.join(cmd[-4:])}: exit {rc} (want {code}), stderr "
                   f"{err[-400:]!r} (want {msg!r})")
    if max_s is not None and dt > max_s:
        raise Fail(f"{what}: took {dt:.1f} s, bound {max_s} s")
    return out, err, dt


CFG = {"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
       "lens": {"f_mm": 16.0, "cx_mm": 0.0, "cy_mm": 0.0, "k1": 0.0, "k2": 0.0},
       "plane": [0, 0, 1, -2500],
       "electrical": {"gain": [1, 1, 1, 1], "offset": [0, 0, 0, 0]},
       "run": {"window_ms": 10, "hop_ms": 1, "agents": [{"id": 1, "band": 0}],
               # band-pass words for the fake PL (CAPS2.COEFS_PER_BAND = 6): its 4 tone bands
               # and the noise reference (on by default where the PL has one)
               "tone_coefs": [[b * 6 + k for k in range(6)] for b in range(5)]}}


def write_cfg(tmp, name, cfg=None, text=None):
    p = os.path.join(tmp, name)
    with open(p, "w") as f:
        f.write(text if text is not None else json.dumps(cfg if cfg is not None else CFG))
    return p


class Server:
    """fake_pl in a hostile mode on a fresh socket; stopped by pid."""

    def __init__(self, fake_pl, tmp, mode):
        self.sock = os.path.join(tmp, f"{mode.replace(':', '_')}.sock")
        self.p = subprocess.Popen([fake_pl, self.sock, "0", mode], stdout=subprocess.PIPE,
                                  text=True)
        if self.p.stdout.readline().strip() != "ready":
            raise Fail(f"fake_pl {mode} did not start")

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self.p.kill()
        self.p.wait()


def check_signals(exe, fake_pl, tmp, cfg):
    """SIGTERM and SIGINT end `run` while it waits on a device that never answers."""
    for sig in (signal.SIGTERM, signal.SIGINT):
        with Server(fake_pl, tmp, "silent-wait") as s:
            p = subprocess.Popen(exe + ["run", "--device", "sock:" + s.sock, "--config", cfg],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            time.sleep(1.5)  # configured, blocked in WAIT_IRQ (the server never answers)
            if p.poll() is not None:
                raise Fail(f"run on a silent server ended early: {p.communicate()[1]}")
            t0 = time.monotonic()
            p.send_signal(sig)
            try:
                _, err = p.communicate(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.communicate()
                raise Fail(f"run ignores {sig.name} while waiting on a silent sock: device")
            if p.returncode != 0 or "result sets" not in err:
                raise Fail(f"run after {sig.name}: exit {p.returncode}: {err[-300:]}")
            print(f"  {sig.name} -> exit 0 after {time.monotonic() - t0:.2f} s")


def check_hostile(exe, fake_pl, tmp, cfg):
    # one deadline per response: a server trickling 1 byte/s (8 s per answer) hits the 5 s
    # limit of the first answer; per recv() it held probe for 8 s per register
    with Server(fake_pl, tmp, "trickle:1000") as s:
        _, err, dt = expect(exe + ["probe", "--device", "sock:" + s.sock], 7,
                            "no complete response from the simulator within 5000 ms",
                            timeout=30, max_s=8, what="probe on a trickling server")
        print(f"  trickle 1 byte/s: probe exit 7 after {dt:.1f} s")
    # interrupts with IRQ_STATUS and SEQ unchanged: a bounded number, then exit 7
    with Server(fake_pl, tmp, "empty-irq") as s:
        out, _, dt = expect(exe + ["run", "--device", "sock:" + s.sock, "--config", cfg,
                                   "--count", "1"], 7,
                            "1000 interrupts in a row without a new result set", timeout=60,
                            what="run on empty interrupts")
        if out:
            raise Fail(f"run on empty interrupts printed {out!r}")
        print(f"  empty interrupts: exit 7 after {dt:.1f} s")
    # SCRATCH always 0: a bounded restart storm, then exit 7
    with Server(fake_pl, tmp, "scratch0") as s:
        out, _, dt = expect(exe + ["run", "--device", "sock:" + s.sock, "--config", cfg,
                                   "--count", "1"], 7,
                            "lost its configuration 9 times in a row", timeout=60,
                            what="run on a restart storm")
        st = [json.loads(l)["status"] for l in out.splitlines()]
        if st != ["pl_restart"] * 8:
            raise Fail(f"restart storm: output statuses {st}")
        print(f"  restart storm: 8 pl_restart lines, exit 7 after {dt:.1f} s")


def check_options(exe, tmp, cfg):
    for opt, val in (("--count", "-1"), ("--count", "0"), ("--count", "18446744073709551617"),
                     ("--count", "1x"), ("--count", ""), ("--timeout-ms", "4294967297"),
                     ("--timeout-ms", "0"), ("--timeout-ms", "-5"), ("--timeout-ms", " 5"),
                     ("--timeout-ms", "+5")):
        expect(exe + ["run", "--device", "replay:/nonexistent", "--config", cfg, opt, val], 2,
               f"{opt} needs a whole number in", what=f"run {opt} {val!r}")


def replay_trace(path, extra=""):
    # the reads of the open (MAGIC, VERSION), then probe's, with these values (others 0)
    regs = [(0x0000, 0x50534452), (0x0004, 0x00010000)]
    value = {**dict(regs), 0x0018: 0x000a0064}
    probe = [0x0000, 0x0004, 0x000c, 0x0010, 0x0014, 0x0018, 0x0020, 0x0024, 0x0030]
    with open(path, "w") as f:
        f.write("# psdrx register trace v1\n" + extra)
        for a, v in regs:
            f.write(f"R 0x{a:04x} 0x{v:08x}\n")
        for a in probe:
            f.write(f"R 0x{a:04x} 0x{value.get(a, 0):08x}\n")


def check_probe_and_replay(exe, tmp):
    # probe prints the device spec JSON-escaped (quote, backslash, control character)
    name = os.path.join(tmp, 'tr"a\\ce\x01\u00e9.txt')
    replay_trace(name)
    rc, out, err, _ = run(exe + ["probe", "--device", "replay:" + name])
    if rc != 0:
        raise Fail(f"probe replay: exit {rc}: {err}")
    try:
        d = json.loads(out)
    except ValueError:
        raise Fail(f"probe prints invalid JSON: {out!r}")
    if d["device"] != "replay:" + name or d["magic"] != "0x50534452":
        raise Fail(f"probe: device {d['device']!r}")
    if d.get("caps3") != "0x000a0064":
        raise Fail(f"probe: caps3 {d.get('caps3')!r}, the trace has 0x000a0064")
    # a replay line over 255 characters is an error naming the line, not split in two
    long_t = os.path.join(tmp, "long.txt")
    replay_trace(long_t, "#" + "x" * 300 + "\n")
    expect(exe + ["probe", "--device", "replay:" + long_t], 7,
           "trace line 2: longer than 255 characters", what="replay line of 301 characters")


def check_config(exe, tmp):
    bad = {
        "dup": ('{"psd": {"lx_mm": 9.0,\n  "lx_mm": 9.0, "ly_mm": 9.0}}',
                'invalid JSON at line 2 column 3: duplicate object key "lx_mm"'),
    }
    for name, (text, msg) in bad.items():
        expect(exe + ["solve", "--config", write_cfg(tmp, name + ".json", text=text)], 3, msg,
               "", what=f"config {name}")
    cases = [
        (("plane",), [0, 0, 1, 2500], "lies behind the receiver"),
        (("plane",), [1e308, 0, 1, -1], 'key "plane"[0] must be in'),
        (("psd", "lx_mm"), 1e308, 'key "psd.lx_mm" must be in 0.01 .. 1000 mm'),
        (("run", "hop_ms"), 5e-324, 'key "run.hop_ms" must be in'),
        (("electrical", "gain"), [1, 0, 1, 1], 'key "electrical.gain"[1] must be in'),
        (("electrical", "gain"), [1, 1, -1, 1], 'key "electrical.gain"[2] must be in'),
        (("run", "agents"), [{"id": 1, "band": 7}], '"run.agents[0].band" must be an integer'
                                                    ' in 0 .. 4'),
    ]
    for path, val, msg in cases:
        c = json.loads(json.dumps(CFG))
        d = c
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = val
        p = write_cfg(tmp, "case.json", c)
        expect(exe + ["solve", "--config", p], 3, msg, "", what=f"config {path}={val}")
    # bounded input: /dev/zero as a config or template fails at the size limit, fast
    expect(exe + ["solve", "--config", "/dev/zero"], 3, "larger than 16777216 bytes", "",
           max_s=20, what="--config /dev/zero")
    good = write_cfg(tmp, "good.json")
    expect(exe + ["calibrate-plane", "--config", good, "--template", "/dev/zero"], 4,
           "larger than 16777216 bytes", max_s=20, what="--template /dev/zero")
    # a missing file says so, without a position
    _, err, _ = expect(exe + ["calibrate-plane", "--config", good, "--template",
                              "/nonexistent.json"], 4,
                       "/nonexistent.json: cannot read: No such file or directory")
    _, err2, _ = expect(exe + ["solve", "--config", "/nonexistent.json"], 3,
                        "/nonexistent.json: cannot read: No such file or directory", "")
    _, err3, _ = expect(exe + ["bearing", "--config", "/nonexistent.json"], 3,
                        "/nonexistent.json: cannot read: No such file or directory", "")
    expect(exe + ["bearing", "--config", "/dev/zero"], 3, "larger than 16777216 bytes", "",
           max_s=20, what="bearing --config /dev/zero")
    if "line 0" in err + err2 or ":0:" in err3:
        raise Fail(f"missing file with a bogus position: {err} {err2} {err3}")


def check_calibration(exe, tmp):
    dark = os.path.join(tmp, "dark.jsonl")
    flat = os.path.join(tmp, "flat.jsonl")
    with open(dark, "w") as f:
        for i in range(10):
            f.write(json.dumps({"v": [0.01 * (i % 3)] * 4}) + "\n")
    with open(flat, "w") as f:
        for i in range(10):
            s = 1e308 if i % 2 else -1e308
            f.write(json.dumps({"v": [s, -s, s, -s]}) + "\n")
    for mode in ("adc", "linear", "rms"):
        expect(exe + ["calibrate-electrical", "--dark", dark, "--flat", flat, "--mode", mode],
               6, "psdrx calibrate-electrical: ", what=f"flat field of +-1e308 ({mode})")
    expect(exe + ["calibrate-electrical", "--dark", "/dev/zero", "--flat", flat], 4,
           "line 1: longer than 4096 bytes", max_s=20, what="--dark /dev/zero")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("exe")
    ap.add_argument("fake_pl")
    ap.add_argument("--emulator", default="")
    a = ap.parse_args()
    exe = shlex.split(a.emulator) + [a.exe]
    try:
        with tempfile.TemporaryDirectory(prefix="psdrx-faults-") as tmp:
            cfg = write_cfg(tmp, "run.json")
            check_options(exe, tmp, cfg)
            check_probe_and_replay(exe, tmp)
            check_config(exe, tmp)
            check_calibration(exe, tmp)
            check_signals(exe, a.fake_pl, tmp, cfg)
            check_hostile(exe, a.fake_pl, tmp, cfg)
    except Fail as e:
        print(f"check_faults_cli: FAIL: {e}", file=sys.stderr)
        return 1
    print(f"check_faults_cli: OK (signals, hostile sock: servers, options, probe escaping, "
          f"replay bounds, config ranges and messages, calibration inputs) [{' '.join(exe)}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
