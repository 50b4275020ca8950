#!/usr/bin/env python3
"""End-to-end CLI test of `psdrx` against the numpy golden vectors (python -m psdrx.golden).

Usage: python sw_arm/tests/check_cli.py PSDRX_BINARY GOLDEN_DIR [--emulator "qemu-arm -cpu
cortex-a9 -L /usr/arm-linux-gnueabihf"]

Checks: solve output of every golden case (one line per input line, same order, status and
every number within 1e-9 relative), every bad-line status, calibrate-plane and
calibrate-electrical against the reference, --help of every command, documented exit codes.
Exits 1 with the first difference on failure.
"""

import argparse
import json
import math
import os
import re
import shlex
import subprocess
import sys
import tempfile

REL = 1e-9
ABS = 1e-12


class Fail(Exception):
    pass


def near(a, b, floor=ABS):
    return abs(a - b) <= REL * abs(b) + floor


def run(cmd, inp=None):
    p = subprocess.run(cmd, input=inp, capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def check_solve(exe, gdir):
    n = 0
    for name in sorted(f[6:-9] for f in os.listdir(gdir) if f.startswith("solve_")
                       and f.endswith(".cfg.json")):
        base = os.path.join(gdir, "solve_" + name)
        rc, out, err = run(exe + ["solve", "--config", base + ".cfg.json", "--input",
                                  base + ".jsonl", "--quiet"])
        if rc != 0:
            raise Fail(f"solve {name}: exit {rc}: {err}")
        got = out.splitlines()
        exp = open(base + ".expected.jsonl").read().splitlines()
        if len(got) != len(exp):
            raise Fail(f"solve {name}: {len(got)} output lines for {len(exp)} input lines")
        for i, (g, e) in enumerate(zip(got, exp)):
            g, e = json.loads(g), json.loads(e)
            if g["status"] != e["status"] or g["agent"] != e["agent"] or g["t"] != e["t"]:
                raise Fail(f"solve {name}: first difference at line {i}: {g} vs {e}")
            if e["status"] == "ok":
                for k in ("x", "y", "z", "theta_x", "theta_y"):
                    if not near(g[k], e[k]):
                        raise Fail(f"solve {name}: first difference at line {i} key {k}: "
                                   f"{g[k]!r} vs numpy {e[k]!r}")
                for j in range(2):
                    if not near(g["impact"][j], e["impact"][j]):
                        raise Fail(f"solve {name}: first difference at line {i} impact[{j}]")
            n += 1
    if n < 100:
        raise Fail(f"solve: only {n} golden lines checked")
    return n


BAD_LINES = [
    ('{"t": 0.01, "agent": 1, "v": [0.25, 0.25, 0.25, 0.25]}', "ok"),
    ("not json", "bad_json"),
    ("", "bad_json"),
    ('{"t": 1, "agent": 2, "v": [1, 1, 1]}', "bad_field"),
    ('{"t": 1, "agent": 2, "v": [1, 1, 1, "1"]}', "bad_field"),
    ('{"t": 1, "v": [1, 1, 1, 1]}', "missing_field"),
    ('{"t": 1, "agent": 2, "v": [1e999, 1, 1, 1]}', "non_finite"),
    ('{"t": 1, "agent": 2, "v": [0, 0, 0, 0]}', "sum_not_positive"),
    ('{"t": 1, "agent": 2, "v": [-1, 1, -1, -1]}', "sum_not_positive"),
    ('{"t": 1, "agent": 2, "v": [-0.5, 2.0, 0.0, 0.0]}', "off_sensor"),
    ('{"t": 1, "agent": 2, "v": [0.1, 0.4, 0.3, 0.2]}', "ok"),
]


def check_bad_lines(exe, tmp):
    # plane x = 0.2 Z + ... : a plane through the receiver's side, so rays miss or hit behind
    cfg = {"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
           "lens": {"f_mm": 16.0, "cx_mm": 0.0, "cy_mm": 0.0, "k1": -2.0, "k2": 0.0},
           "plane": [0, 0, 1, -2500], "electrical": {"gain": [1, 1, 1, 1],
                                                     "offset": [0, 0, 0, 0]}}
    p = os.path.join(tmp, "bad.cfg.json")
    json.dump(cfg, open(p, "w"))
    lines = BAD_LINES + [('{"t": 1, "agent": 2, "v": [0.0, 1.0, 0.0, 0.0]}',
                          "not_undistortable")]
    inp = "\n".join(l for l, _ in lines) + "\n"
    rc, out, err = run(exe + ["solve", "--config", p], inp)
    got = [json.loads(l)["status"] for l in out.splitlines()]
    want = [s for _, s in lines]
    if rc != 0 or got != want:
        raise Fail(f"bad lines: exit {rc}, statuses {got} vs {want}")
    nmsg = sum(1 for l in err.splitlines() if ": line " in l)
    if nmsg != sum(1 for s in want if s != "ok"):
        raise Fail(f"bad lines: {nmsg} stderr messages for {len(want) - 2} bad lines:\n{err}")
    rc, _, _ = run(exe + ["solve", "--config", p, "--strict"], inp)
    if rc != 5:
        raise Fail(f"solve --strict with bad lines: exit {rc}, expected 5")
    # planes: x = 500 (rays with tan_x = 0 are parallel; tan_x < 0 meet it behind)
    cfg["plane"] = [1, 0, 0, -500]
    cfg["lens"]["k1"] = 0.0
    json.dump(cfg, open(p, "w"))
    inp = ('{"t": 0, "agent": 1, "v": [0.25, 0.25, 0.25, 0.25]}\n'
           '{"t": 0, "agent": 1, "v": [0.4, 0.1, 0.1, 0.4]}\n'
           '{"t": 0, "agent": 1, "v": [0.1, 0.4, 0.4, 0.1]}\n')
    rc, out, err = run(exe + ["solve", "--config", p, "--input", "-", "--output", "-"], inp)
    got = [json.loads(l)["status"] for l in out.splitlines()]
    if got != ["ray_misses_plane", "plane_behind_receiver", "ok"]:
        raise Fail(f"plane statuses: {got}")


def check_calibrate(exe, gdir, tmp):
    for c in json.load(open(os.path.join(gdir, "plane.json")))["cases"]:
        cfg = {"psd": {"lx_mm": 9.0, "ly_mm": 9.0}, "lens": c["lens"], "plane": [0, 0, 1, -1],
               "electrical": {"gain": [1, 1, 1, 1], "offset": [0, 0, 0, 0]}}
        pc = os.path.join(tmp, "p.cfg.json")
        json.dump(cfg, open(pc, "w"))
        pt = os.path.join(tmp, "tpl.json")
        json.dump({"points": [{"template": t, "impact": i}
                              for t, i in zip(c["template"], c["impact"])]}, open(pt, "w"))
        newcfg = os.path.join(tmp, "new.cfg.json")
        rc, out, err = run(exe + ["calibrate-plane", "--config", pc, "--template", pt,
                                  "--write-config", newcfg])
        if rc != 0:
            raise Fail(f"calibrate-plane {c['name']}: exit {rc}: {err}")
        r = json.loads(out)
        for k in range(4):
            if not near(r["plane"][k], c["plane"][k], 1e-12 * abs(c["plane"][3]) + ABS):
                raise Fail(f"calibrate-plane {c['name']}: plane[{k}] {r['plane'][k]} vs "
                           f"{c['plane'][k]}")
        for i in range(3):
            for j in range(3):
                if not near(r["R"][i][j], c["R"][i][j], 1e-11):
                    raise Fail(f"calibrate-plane {c['name']}: R[{i}][{j}]")
            if not near(r["t"][i], c["t"][i], 1e-9):
                raise Fail(f"calibrate-plane {c['name']}: t[{i}]")
        if not near(r["rms_residual_mm"], c["rms_residual_mm"], 1e-9):
            raise Fail(f"calibrate-plane {c['name']}: rms_residual_mm {r['rms_residual_mm']} vs "
                       f"{c['rms_residual_mm']}")
        for key in ("sigma_centre_mm", "sigma_edge_mm"):
            if not abs(r[key] - c[key]) <= 1e-6 * c[key] + 1e-9:     # exact cases: ~1e-13
                raise Fail(f"calibrate-plane {c['name']}: {key} {r[key]} vs {c[key]}")
        if json.load(open(newcfg))["plane"] != r["plane"]:
            raise Fail("calibrate-plane --write-config: plane not written")
    # too few points -> exit 6
    json.dump({"points": [{"template": [0, 0], "impact": [0, 0]}] * 3}, open(pt, "w"))
    rc, _, err = run(exe + ["calibrate-plane", "--config", pc, "--template", pt])
    if rc != 6 or "too_few_points" not in err:
        raise Fail(f"calibrate-plane with 3 points: exit {rc} {err}")
    json.dump({"points": [{"template": [0, 0]}]}, open(pt, "w"))
    rc, _, err = run(exe + ["calibrate-plane", "--config", pc, "--template", pt])
    if rc != 4 or "impact" not in err:
        raise Fail(f"calibrate-plane malformed template: exit {rc} {err}")
    for k, c in enumerate(json.load(open(os.path.join(gdir, "electrical.json")))["cases"]):
        pd, pf = os.path.join(tmp, "dark.jsonl"), os.path.join(tmp, "flat.jsonl")
        with open(pd, "w") as f:
            f.writelines(json.dumps({"v": v}) + "\n" for v in c["dark"])
        with open(pf, "w") as f:
            f.writelines(json.dumps({"v": v}) + "\n" for v in c["flat"])
        rc, out, err = run(exe + ["calibrate-electrical", "--dark", pd, "--flat", pf])
        if rc != 0:
            raise Fail(f"calibrate-electrical {k}: exit {rc}: {err}")
        r = json.loads(out)
        for i in range(4):
            for key, ref in (("gain", c["gain"]), ("offset", c["offset"])):
                if not near(r["electrical"][key][i], ref[i], 1e-12):
                    raise Fail(f"calibrate-electrical {k}: {key}[{i}]")
    rc, _, err = run(exe + ["calibrate-electrical", "--dark", pd, "--flat", pd])
    if rc != 6:
        raise Fail(f"calibrate-electrical dark == flat: exit {rc}, expected 6")


def check_intrinsics(exe, gdir, tmp):
    """calibrate-intrinsics against the numpy reference (psdrx.calib.calibrate_intrinsics):
    every parameter within 1e-6 of its standard deviation, the standard deviations and the
    residuals within 1e-6 relative; --write-config; --template; bad input."""
    pc = os.path.join(tmp, "i.cfg.json")
    json.dump({"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
               "lens": {"f_mm": 16.0, "cx_mm": 0, "cy_mm": 0, "k1": 0, "k2": 0},
               "plane": [0, 0, 1, -2500], "electrical": {"gain": [1, 1, 1, 1],
                                                          "offset": [0, 0, 0, 0]}}, open(pc, "w"))
    pv = os.path.join(tmp, "views.json")
    newcfg = os.path.join(tmp, "i.new.json")
    cases = json.load(open(os.path.join(gdir, "intrinsics.json")))["cases"]
    for c in cases:
        json.dump(c["input"], open(pv, "w"))
        rc, out, err = run(exe + ["calibrate-intrinsics", "--config", pc, "--views", pv,
                                  "--write-config", newcfg])
        if rc != 0:
            raise Fail(f"calibrate-intrinsics {c['name']}: exit {rc}: {err}")
        r = json.loads(out)
        if [e["name"] for e in r["params"]] != c["names"]:
            raise Fail(f"calibrate-intrinsics {c['name']}: parameter names {r['params']}")
        for e, v, sd in zip(r["params"], c["values"], c["std"]):
            if not abs(e["value"] - v) <= 1e-6 * sd + 1e-12:
                raise Fail(f"calibrate-intrinsics {c['name']}: {e['name']} {e['value']} vs "
                           f"{v} (std {sd})")
            if not abs(e["std"] - sd) <= 1e-6 * sd:
                raise Fail(f"calibrate-intrinsics {c['name']}: std of {e['name']} {e['std']} "
                           f"vs {sd}")
        if not abs(r["rms_um"] - c["rms_um"]) <= 1e-6 * c["rms_um"]:
            raise Fail(f"calibrate-intrinsics {c['name']}: rms_um {r['rms_um']} vs "
                       f"{c['rms_um']}")
        for a, b in zip([v["rms_um"] for v in r["views"]], c["view_rms_um"]):
            if not abs(a - b) <= 1e-6 * b:
                raise Fail(f"calibrate-intrinsics {c['name']}: view rms {a} vs {b}")
        nc = json.load(open(newcfg))
        if nc["lens"]["f_mm"] != r["lens"]["f_mm"] or nc["lens"]["p2"] != r["lens"]["p2"] or \
                ("nonlin" in nc["psd"]) != c["input"]["nonlin"]:
            raise Fail(f"calibrate-intrinsics --write-config: {nc['lens']} {nc['psd']}")
        # the written config loads and solves
        rc, out, err = run(exe + ["solve", "--config", newcfg],
                           '{"t": 0, "agent": 1, "v": [0.3, 0.2, 0.25, 0.25]}\n')
        if rc != 0 or json.loads(out)["status"] != "ok":
            raise Fail(f"solve with the calibrated config: exit {rc} {out} {err}")
    # the new config keys are checked at load
    for psd_, lens_, word in (({"nonlin": [0.0] * 10 + [5000.0]}, {}, "psd.nonlin"),
                              ({"nonlin": [0.0] * 10}, {}, "psd.nonlin"),
                              ({}, {"fy_mm": -16.0}, "lens.fy_mm"),
                              ({}, {"p1": "x"}, "lens.p1")):
        cfg = json.load(open(pc))
        cfg["psd"].update(psd_)
        cfg["lens"].update(lens_)
        json.dump(cfg, open(newcfg, "w"))
        rc, _, err = run(exe + ["solve", "--config", newcfg], "")
        if rc != 3 or word not in err:
            raise Fail(f"config with bad {word}: exit {rc} {err!r}")
    rc, out, _ = run(exe + ["calibrate-intrinsics", "--template"])
    if rc != 0 or '"views"' not in out or '"template"' not in out:
        raise Fail(f"calibrate-intrinsics --template: exit {rc}")
    good = cases[0]["input"]

    def bad(inp, code, word, what):
        json.dump(inp, open(pv, "w")) if not isinstance(inp, str) else open(pv, "w").write(inp)
        rc, _, err = run(exe + ["calibrate-intrinsics", "--config", pc, "--views", pv])
        if rc != code or word not in err:
            raise Fail(f"calibrate-intrinsics {what}: exit {rc} (expected {code}), {err!r}")

    bad(dict(good, views=good["views"][:2]), 6, "at least 3 views", "two views")
    bad(dict(good, views=[good["views"][0]] * 3), 6, "parallel", "parallel views")
    line = [[float(i), 2.0 * i] for i in range(len(good["template"]))]
    bad(dict(good, template=line), 6, "collinear", "collinear template")
    bad(dict(good, views=[good["views"][0], {"impact": good["views"][1]["impact"][:-1]}]
             + good["views"][2:]), 4, "every LED", "a view missing an LED")
    txt = json.dumps(good).replace(str(good["views"][1]["impact"][3][0]), "1e999", 1)
    bad(txt, 4, "infinity", "a non-finite impact")
    bad(dict(good, template=good["template"][:4],
             views=[{"impact": v["impact"][:4]} for v in good["views"]]), 6,
        "at least 5 template points", "four LEDs")


def check_help_and_exits(exe, tmp):
    rc, out, _ = run(exe + ["--help"])
    if rc != 0 or "solve" not in out or "exit codes" not in out:
        raise Fail("psdrx --help")
    for cmd in ("solve", "calibrate-plane", "calibrate-electrical", "calibrate-intrinsics", "run",
                "probe"):
        rc, out, _ = run(exe + [cmd, "--help"])
        if rc != 0 or "usage: psdrx " + cmd not in out or "exit codes" not in out:
            raise Fail(f"psdrx {cmd} --help: exit {rc}")
    if run(exe + [])[0] != 2 or run(exe + ["nope"])[0] != 2 or \
            run(exe + ["solve"])[0] != 2 or run(exe + ["solve", "--bogus"])[0] != 2:
        raise Fail("usage errors must exit 2")
    rc, _, err = run(exe + ["solve", "--config", "/nonexistent.json"])
    if rc != 3 or "/nonexistent.json" not in err:
        raise Fail(f"missing config: exit {rc} {err}")
    p = os.path.join(tmp, "broken.json")
    open(p, "w").write('{"psd": {"lx_mm": 9}}')
    rc, _, err = run(exe + ["solve", "--config", p])
    if rc != 3 or 'missing section "lens"' not in err:
        raise Fail(f"malformed config: exit {rc} {err}")
    open(p, "w").write('{"psd": {"lx_mm": 9}, "lens": {"f_mm": 16, "cx_mm": 0, "cy_mm": 0, '
                       '"k1": 0, "k2": 0}, "plane": [0, 0, 1, -1], '
                       '"electrical": {"gain": [1, 1, 1, 1], "offset": [0, 0, 0, 0]}}')
    rc, _, err = run(exe + ["solve", "--config", p])
    if rc != 3 or "psd.ly_mm" not in err:
        raise Fail(f"config without psd.ly_mm: exit {rc} {err}")
    good = os.path.join(tmp, "good.json")
    json.dump({"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
               "lens": {"f_mm": 16.0, "cx_mm": 0.0, "cy_mm": 0.0, "k1": 0.0, "k2": 0.0},
               "plane": [0, 0, 1, -2500],
               "electrical": {"gain": [1, 1, 1, 1], "offset": [0, 0, 0, 0]}}, open(good, "w"))
    rc, _, _ = run(exe + ["solve", "--config", good, "--input", "/nonexistent.jsonl"])
    if rc != 4:
        raise Fail(f"missing input: exit {rc}, expected 4")


def check_block_io(exe, tmp):
    """solve's block reader: CRLF, a last line without newline, a line longer than the 1 MiB
    input block, many lines across block boundaries, --output to a file."""
    p = good_cfg(tmp)
    ok = '{"t": 0.5, "agent": 3, "v": [0.1, 0.4, 0.3, 0.2]}'
    longl = '{"t": 1, "agent": 4, "pad": "' + "x" * (3 << 20) + '", "v": [0.1, 0.4, 0.3, 0.2]}'
    inp = ok + "\r\n" + longl + "\n" + "\n".join([ok] * 30000) + "\n{bad\n" + ok
    fin, fout = os.path.join(tmp, "blk.jsonl"), os.path.join(tmp, "blk.out.jsonl")
    open(fin, "w").write(inp)
    rc, out, err = run(exe + ["solve", "--config", p, "--input", fin, "--output", fout,
                              "--max-line", str(8 << 20)])
    got = open(fout).read().splitlines() if os.path.exists(fout) else []
    if rc != 0 or out or len(got) != 30004:
        raise Fail(f"block I/O: exit {rc}, {len(got)} lines for 30004: {err[-300:]}")
    st = [json.loads(l)["status"] for l in got]
    if st[:2] != ["ok", "ok"] or st[-2:] != ["bad_json", "ok"] or st.count("ok") != 30003:
        raise Fail(f"block I/O: statuses {st[:3]} ... {st[-3:]}")
    if json.loads(got[1])["agent"] != 4 or "line 30003: bad_json" not in err:
        raise Fail(f"block I/O: long line or bad-line message wrong: {got[1]} {err[-300:]}")
    if len(set(got[2:-2])) != 1 or json.loads(got[0]) != json.loads(got[2]):
        raise Fail("block I/O: identical input lines give different output lines")
    # a full disk is an output error (exit 4), for a file and for a pipe as input
    if os.path.exists("/dev/full"):
        for args, inp in (([fin], None), (["-"], ok + "\n")):
            rc, _, err = run(exe + ["solve", "--config", p, "--output", "/dev/full",
                                    "--input"] + args, inp)
            if rc != 4 or 'write error on output "/dev/full"' not in err:
                raise Fail(f"solve to /dev/full: exit {rc}: {err[-200:]}")
    # a pipe streams: the answer to a line comes before the input ends (psdrx run --raw | solve)
    import select
    pr = subprocess.Popen(exe + ["solve", "--config", p], stdin=subprocess.PIPE,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        for k in range(2):
            pr.stdin.write((ok + "\n").encode())
            pr.stdin.flush()
            if not select.select([pr.stdout], [], [], 20)[0]:
                raise Fail(f"solve on a pipe: no output for line {k + 1} before the input ends")
            if json.loads(pr.stdout.readline())["status"] != "ok":
                raise Fail("solve on a pipe: wrong status")
        pr.stdin.close()
        if pr.wait(timeout=30) != 0 or pr.stdout.read():
            raise Fail("solve on a pipe: exit code or extra output")
    finally:
        if pr.poll() is None:
            pr.kill()


def check_line_bounds(exe, tmp):
    """solve's maximum line length: an over-long line is one bad_json line and the stream goes
    on (default 64 KiB, --max-line); a line that never ends (/dev/zero) gives its bad_json line
    and reading goes on in bounded memory; a long line within the limit through a pipe."""
    p = good_cfg(tmp)
    ok = '{"t": 0.5, "agent": 3, "v": [0.1, 0.4, 0.3, 0.2]}'
    big = '{"t": 1, "agent": 4, "pad": "' + "x" * (1 << 20) + '", "v": [0.1, 0.4, 0.3, 0.2]}'
    for args, want in (([], ["ok", "bad_json", "ok"]), (["--max-line", str(2 << 20)],
                                                        ["ok", "ok", "ok"])):
        rc, out, err = run(exe + ["solve", "--config", p] + args, ok + "\n" + big + "\n" + ok +
                           "\n")
        st = [json.loads(l)["status"] for l in out.splitlines()]
        if rc != 0 or st != want:
            raise Fail(f"solve {args}: over-long line: exit {rc}, statuses {st} for {want}")
        if not args and "line 2: bad_json: line longer than 65536 bytes" not in err:
            raise Fail(f"solve: over-long line message: {err[-300:]}")
    for bad in ("0", "63", "x", "-5", str((1 << 30) + 1)):
        rc, _, err = run(exe + ["solve", "--config", p, "--max-line", bad], "")
        if rc != 2 or "--max-line" not in err:
            raise Fail(f"solve --max-line {bad}: exit {rc}: {err}")
    # a 24 MiB line through a pipe within --max-line: completes, its position is right
    huge = '{"t": 2, "agent": 5, "pad": "' + "y" * (24 << 20) + '", "v": [0.1, 0.4, 0.3, 0.2]}'
    rc, out, err = run(exe + ["solve", "--config", p, "--max-line", str(32 << 20)],
                       huge + "\n" + ok + "\n")
    got = [json.loads(l) for l in out.splitlines()]
    if rc != 0 or [g["status"] for g in got] != ["ok", "ok"] or got[0]["agent"] != 5:
        raise Fail(f"solve: 24 MiB line through a pipe: exit {rc}: {err[-300:]}")
    # a line that never ends: one bad_json line, then solve keeps reading (killed here)
    import select
    pr = subprocess.Popen(exe + ["solve", "--config", p, "--input", "/dev/zero"],
                          stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    try:
        if not select.select([pr.stdout], [], [], 120)[0]:
            raise Fail("solve --input /dev/zero: no bad_json line")
        first = json.loads(pr.stdout.readline())
        if first["status"] != "bad_json" or pr.poll() is not None:
            raise Fail(f"solve --input /dev/zero: {first}, exit {pr.poll()}")
    finally:
        pr.kill()
        pr.wait()


WALL = re.compile(r'"wall": [^,]*, ')


def shortest(tok):
    """tok reads back to its double and has no more significant digits than Python's repr"""
    d = float(tok)
    r = repr(d)
    a = tok.lower().split("e")[0]
    b = r.lower().split("e")[0]
    da = a.lstrip("-").replace(".", "").strip("0")
    db = b.lstrip("-").replace(".", "").strip("0")
    return float(tok) == d and len(da) <= max(len(db), 1)


def check_run_pipeline(exe, fake_pl, tmp):
    """`run --raw | solve` keeps every status of run at its place (no_signal, adc_saturated,
    pl_restart from the fake PL's fault mode; not_detected and solver statuses as raw lines),
    and gives the same lines as run itself (positions mode replaying the session)."""
    import time
    cfg = json.load(open(os.path.join(tmp, "run.cfg.json")))
    pc = os.path.join(tmp, "run.cfg.json")
    sock = os.path.join(tmp, "plf.sock")
    trace = os.path.join(tmp, "trace_faults.txt")
    nsets = 12
    srv = subprocess.Popen([fake_pl, sock, str(nsets), "faults"], stdout=subprocess.PIPE,
                           text=True)
    try:
        for _ in range(100):
            if os.path.exists(sock):
                break
            time.sleep(0.05)
        rc, raw, err = run(exe + ["run", "--device", "sock:" + sock, "--config", pc, "--count",
                                  str(nsets + 2), "--record", trace, "--raw"])
        srv.communicate(timeout=60)
    finally:
        if srv.poll() is None:
            srv.kill()
    if rc != 0:
        raise Fail(f"run --raw with faults: exit {rc}: {err[-500:]}")
    rl = [json.loads(l) for l in raw.splitlines()]
    st_raw = [l.get("status", "ok") for l in rl]
    for want in ("no_signal", "adc_saturated", "pl_restart", "ok"):
        if want not in st_raw:
            raise Fail(f"run --raw with faults: no {want} line: {st_raw}")
    if any("agent" in l for l in rl if l.get("status") == "pl_restart"):
        raise Fail("run --raw: the pl_restart line has an agent")
    if [l["seq"] for l in rl] != list(range(1, len(rl) + 1)):
        raise Fail("run --raw: seq not 1, 2, ...")
    for line in raw.splitlines():
        for tok in re.findall(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?", line):
            if not shortest(tok):
                raise Fail(f"run --raw: {tok} is not the shortest round trip: {line}")
    extra = ('{"t": 0.5, "agent": 7, "status": "not_detected"}\n'
             '{"t": 0.5, "agent": 8, "status": "off_sensor"}\n'
             '{"t": 0.5, "agent": 9, "v": [1, 1, 1, 1], "status": "nonsense"}\n')
    rc2, solved, err2 = run(exe + ["solve", "--config", pc, "--quiet"], raw + extra)
    sl = [json.loads(l) for l in solved.splitlines()]
    if rc2 != 0 or [l["status"] for l in sl] != st_raw + ["not_detected", "off_sensor",
                                                          "bad_field"]:
        raise Fail(f"run --raw | solve: statuses {[l['status'] for l in sl]} for {st_raw}")
    for a, b in zip(rl, sl):
        if ("x" in b) != (b["status"] in ("ok", "adc_saturated")) or \
                any(a.get(k) != b.get(k) for k in ("seq", "set", "t", "wall", "agent")):
            raise Fail(f"run --raw | solve: {a} -> {b}")
    rc3, pos, err3 = run(exe + ["run", "--device", "replay:" + trace, "--config", pc])
    if rc3 != 0 or WALL.sub("", pos) != WALL.sub("", "".join(solved.splitlines(True)[:-3])):
        raise Fail(f"run (replay) and run --raw | solve differ: exit {rc3}: {err3[-300:]}")


def check_run(exe, fake_pl, tmp, native):
    """psdrx run against the fake PL (sock:), --record / replay:, --raw | solve, --udp."""
    import socket
    import numpy as np
    from psdrx import reference
    from psdrx.geometry import Lens, Plane
    import time
    nsets = 25
    cfg = {"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
           "lens": {"f_mm": 16.0, "cx_mm": 0.05, "cy_mm": -0.02, "k1": -0.01, "k2": 0.001},
           "plane": [0.1, -0.05, 1.0, -2400.0],
           "electrical": {"gain": [1.0, 1.0, 1.0, 1.0], "offset": [0, 0, 0, 0]},
           "run": {"window_ms": 10, "hop_ms": 1, "noise_band": True,
                   "noise_k": [1.0, 0.9, 1.1, 1.25],
                   # words for the fake PL (CAPS2.COEFS_PER_BAND = 6): 4 tone bands + noise
                   "tone_coefs": [[b * 6 + k for k in range(6)] for b in range(5)],
                   "agents": [{"id": 10 + b, "band": b} for b in range(4)]}}
    pc = os.path.join(tmp, "run.cfg.json")
    json.dump(cfg, open(pc, "w"))
    sock = os.path.join(tmp, "pl.sock")
    trace = os.path.join(tmp, "trace.txt")
    us = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    us.bind(("127.0.0.1", 0))
    us.settimeout(5)
    port = us.getsockname()[1]
    srv = subprocess.Popen([fake_pl, sock, str(nsets)], stdout=subprocess.PIPE, text=True)
    try:
        import time
        for _ in range(100):
            if os.path.exists(sock):
                break
            time.sleep(0.05)
        rc, out, err = run(exe + ["run", "--device", "sock:" + sock, "--config", pc, "--count",
                                  str(nsets), "--record", trace, "--udp", f"127.0.0.1:{port}"])
        pub = srv.communicate(timeout=30)[0]
    finally:
        if srv.poll() is None:
            srv.kill()
    if rc != 0:
        raise Fail(f"run: exit {rc}: {err}")
    if "warning" in err:    # tone agents only: no band to warn about (test_run.c: with Gold)
        raise Fail(f"run: unexpected warning: {err}")
    sets = [json.loads(l) for l in pub.splitlines()]
    lines = [json.loads(l) for l in out.splitlines()]
    if len(sets) != nsets or len(lines) != 4 * nsets:
        raise Fail(f"run: {len(lines)} lines for {len(sets)} sets")
    ss = np.array([s["sumsq"] for s in sets], float).reshape(nsets, 5, 4)
    k = np.array(cfg["run"]["noise_k"])[None, :, None]
    v = np.sqrt(np.maximum(ss[:, :4, :] - k * ss[:, 4:5, :], 0))
    sc = reference.SolveConfig(lens=Lens(16.0, 0.05, -0.02, -0.01, 0.001),
                              plane=tuple(cfg["plane"]))
    ref = reference.solve_full(v, sc)
    for i, ln in enumerate(lines):
        k, b = divmod(i, 4)
        # t = end of the set's window: (SEQ + K - 1) hops of 1 ms, K = 10 hops per window
        if ln["agent"] != 10 + b or not near(ln["t"], (sets[k]["seq"] + 9) * 1e-3) or \
                ln["status"] != "ok":
            raise Fail(f"run: line {i}: {ln}")
        for j, key in enumerate(("x", "y", "z")):
            if not near(ln[key], ref["pos"][k, b, j]):
                raise Fail(f"run: first difference at line {i} {key}: {ln[key]!r} vs numpy "
                           f"{ref['pos'][k, b, j]!r}")
        for j, key in enumerate(("theta_x", "theta_y")):
            if not near(ln[key], ref["theta"][k, b, j]):
                raise Fail(f"run: first difference at line {i} {key}")
    # seq 1, 2, ... per line; set k+1 and one t for the 4 agents of set k; wall = now
    for i, ln in enumerate(lines):
        if ln["seq"] != i + 1 or ln["set"] != i // 4 + 1 or ln["t"] != lines[i // 4 * 4]["t"] \
                or ln["wall"] != lines[i // 4 * 4]["wall"] or abs(ln["wall"] - time.time()) > 3600:
            raise Fail(f"run: line {i}: seq/set/t/wall {ln}")
    udp_seq = []
    for i in range(4 * nsets):
        d = json.loads(us.recv(1024).decode())
        if d != lines[i]:
            raise Fail(f"run --udp: datagram {i} differs: {d} vs {lines[i]}")
        udp_seq.append(d["seq"])
    if udp_seq != list(range(1, 4 * nsets + 1)):
        raise Fail(f"run --udp: seq values {udp_seq[:8]} ... not consecutive")
    # replay of the recorded session reproduces the output bit for bit (but the wall clock)
    rc, out2, err = run(exe + ["run", "--device", "replay:" + trace, "--config", pc])
    if rc != 0 or WALL.sub("", out2) != WALL.sub("", out):
        raise Fail(f"run replay: exit {rc}, output {'differs' if out2 != out else 'same'}: {err}")
    # CSV: a header, then the same fields as the JSON lines, number texts identical
    import csv
    rc, outc, err = run(exe + ["run", "--device", "replay:" + trace, "--config", pc,
                               "--format", "csv"])
    rows = list(csv.reader(outc.splitlines()))
    if rc != 0 or rows[0] != ["seq", "set", "t", "wall", "agent", "status", "x", "y", "z",
                              "theta_x", "theta_y", "impact_x", "impact_y"] or \
            len(rows) != 4 * nsets + 1:
        raise Fail(f"run --format csv: exit {rc}, header {rows[:1]}, {len(rows)} rows: {err}")
    for r, ln, txt in zip(rows[1:], lines, out.splitlines()):
        num = dict(re.findall(r'"(\w+)": (-?[\d.e+-]+)', txt))
        if r[5] != ln["status"] or r[0] != num["seq"] or r[2] != num["t"] or \
                r[4] != num["agent"] or r[6] != num["x"] or r[8] != num["z"]:
            raise Fail(f"run --format csv: {r} vs {txt}")
    rc, outr, err = run(exe + ["run", "--device", "replay:" + trace, "--config", pc,
                               "--format", "csv", "--raw"])
    rows = list(csv.reader(outr.splitlines()))
    if rc != 0 or rows[0][6:] != ["v_x1", "v_x2", "v_y1", "v_y2"] or len(rows) != 4 * nsets + 1:
        raise Fail(f"run --format csv --raw: exit {rc}: {rows[:2]}")
    rc, _, err = run(exe + ["run", "--device", "replay:" + trace, "--config", pc, "--format",
                            "xml"])
    if rc != 2 or "--format" not in err:
        raise Fail(f"run --format xml: exit {rc}")
    # --raw output through `psdrx solve` gives the same lines (seq, set, t, wall carried)
    rc, raw, err = run(exe + ["run", "--device", "replay:" + trace, "--config", pc, "--raw"])
    rc2, out3, _ = run(exe + ["solve", "--config", pc], raw)
    if rc or rc2 or WALL.sub("", out3) != WALL.sub("", out):
        raise Fail("run --raw | solve differs from run")
    check_run_pipeline(exe, fake_pl, tmp)
    # a trace that does not match the program is a device error (exit 7) naming the line
    bad = os.path.join(tmp, "bad.txt")
    open(bad, "w").write(open(trace).read().replace("W 0x0104 0x00000190", "W 0x0104 0x00000191"))
    rc, _, err = run(exe + ["run", "--device", "replay:" + bad, "--config", pc])
    if rc != 7 or "trace line" not in err:
        raise Fail(f"run with a mismatching trace: exit {rc}: {err}")
    rc, _, err = run(exe + ["run", "--device", "sock:" + sock, "--config", pc])
    if rc != 7 or "cannot connect" not in err:
        raise Fail(f"run without a server: exit {rc}: {err}")
    rc, _, err = run(exe + ["run", "--device", "devmem:0x43c00000", "--config", pc])
    if rc != 7 or "opt-in" not in err:
        raise Fail(f"run devmem without --allow-devmem: exit {rc}: {err}")
    # coefficient words from the bit-exact tone model load as run.tone_coefs
    tc = ["-m", "psdrx.design"]
    pcoef = os.path.join(tmp, "coef.cfg.json")
    subprocess.run([sys.executable, *tc, pc, "-o", pcoef], check=True, capture_output=True)
    cc = json.load(open(pcoef))["run"]
    if len(cc["tone_coefs"]) != 5 or len(cc["noise_k"]) != 4 or \
            not all(0.5 < k < 2.0 for k in cc["noise_k"]):
        raise Fail(f"psdrx.design: expected 5 bands and 4 noise_k near 1, got {cc['noise_k']}")
    rc, _, err = run(exe + ["solve", "--config", pcoef], "")
    if rc != 0:
        raise Fail(f"config with tone_coefs does not load: {err}")
    # psdrx.design writes to stdout by default and leaves its input alone
    before = open(pc).read()
    p = subprocess.run([sys.executable, *tc, pc], check=True, capture_output=True, text=True)
    if open(pc).read() != before or json.loads(p.stdout)["run"]["tone_coefs"] != cc["tone_coefs"]:
        raise Fail("psdrx.design without -o: expected the config on stdout, input unchanged")
    rc, _, err = run(exe + ["run", "--device", "replay:" + trace, "--config", good_cfg(tmp)])
    if rc != 3 or '"run"' not in err:
        raise Fail(f"run without a run section: exit {rc}: {err}")
    # tone agents without band-pass words (a reset PL has none): refused as a config error
    nocoef = os.path.join(tmp, "nocoef.cfg.json")
    c2 = json.loads(json.dumps(cfg))
    del c2["run"]["tone_coefs"]
    json.dump(c2, open(nocoef, "w"))
    rc, out4, err = run(exe + ["run", "--device", "replay:" + trace, "--config", nocoef])
    if rc != 3 or "run.tone_coefs" not in err or "psdrx.design" not in err or out4:
        raise Fail(f"run with tone agents and no run.tone_coefs: exit {rc}: {err}")


def good_cfg(tmp):
    p = os.path.join(tmp, "good.json")
    json.dump({"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
               "lens": {"f_mm": 16.0, "cx_mm": 0.0, "cy_mm": 0.0, "k1": 0.0, "k2": 0.0},
               "plane": [0, 0, 1, -2500],
               "electrical": {"gain": [1, 1, 1, 1], "offset": [0, 0, 0, 0]}}, open(p, "w"))
    return p


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("exe")
    ap.add_argument("golden")
    ap.add_argument("--emulator", default="")
    ap.add_argument("--fake-pl", default="", help="fake_pl server binary (enables run tests)")
    a = ap.parse_args()
    exe = shlex.split(a.emulator) + [a.exe]
    try:
        with tempfile.TemporaryDirectory(prefix="psdrx-cli-") as tmp:
            n = check_solve(exe, a.golden)
            check_bad_lines(exe, tmp)
            check_calibrate(exe, a.golden, tmp)
            check_intrinsics(exe, a.golden, tmp)
            check_help_and_exits(exe, tmp)
            check_block_io(exe, tmp)
            check_line_bounds(exe, tmp)
            if a.fake_pl:
                check_run(exe, a.fake_pl, tmp, not a.emulator)
    except Fail as e:
        print(f"check_cli: FAIL: {e}", file=sys.stderr)
        return 1
    print(f"check_cli: OK ({n} golden solve lines, statuses, calibrations, help, exit codes"
          f"{', run over sock/replay/udp' if a.fake_pl else ''})"
          f" [{' '.join(exe)}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
