"""Fusion without a broker: message checks, filter accuracy, covariance weighting, handover,
late measurements (each for the Python reference psdrx_site.fusion and the compiled path
psdrx_site.cfusion), the compiled path equal to the reference on a recorded stream, pose
estimation (psdrx_site.poses)."""

import json
import math
import random
import subprocess
import sys

import numpy as np
import pytest

from psdrx_site import layout, poses, publisher, site as site_mod
from psdrx_site.cfusion import CFusion
from psdrx_site.fusion import Fusion
from psdrx_site.site import in_polygon


def msg(rid, session, n, t, positions, **extra):
    d = {"receiver": rid, "session": session, "msg": n, "t": t, "positions": positions}
    d.update(extra)
    return json.dumps(d).encode()


def world_entry(recv, a, xw, yw, t, sigma=1.0, noise=(0.0, 0.0)):
    p = publisher.to_receiver(recv, xw, yw)
    return publisher.position_entry(t, a, (p[0] + noise[0], p[1] + noise[1], p[2]), sigma)


@pytest.fixture
def site():
    return layout.grid_site()


@pytest.fixture(params=["python", "c"])
def F(request):
    return Fusion if request.param == "python" else CFusion


def test_bad_messages_are_counted_and_never_fused(site, F):
    f = F(site)
    r1 = site.receivers["r1"]
    ok = msg("r1", 7, 1, 0.0, [world_entry(r1, 1, 800.0, 800.0, 0.0)])
    assert f.handle_positions("r1", ok, 100.0) == 1
    x0 = list(f.tracks[1].x)
    far = [world_entry(r1, 1, 1500.0, 1500.0, 0.01)]        # 1 m away: would move the track
    bad = [b"not json", b"[1, 2]", b"{}", msg("r2", 7, 2, 0.01, far),            # topic != receiver
           msg("r1", "7", 2, 0.01, far), msg("r1", 7, 2, "0.01", far),
           msg("r1", 7, 2, 0.01, "nope"), msg("r1", 7, 2, float("nan"), far).replace(b"NaN", b"1e999")]
    for b in bad:
        assert f.handle_positions("r1", b, 100.01) == 0
    assert f.c["malformed"] == len(bad)
    assert f.handle_positions("r9", msg("r9", 1, 1, 0.0, far), 100.0) == 0
    assert f.c["unknown_receiver"] == 1
    # malformed entries inside a good message: the message counts, the entries do not
    entries = [{"agent": 1, "status": "ok", "x": "a", "y": 0, "z": 0},
               {"agent": True, "status": "ok", "x": 0, "y": 0, "z": 0}, 5,
               {"agent": 1, "status": "ok", "x": 0.0, "y": 0.0, "z": 4000.0, "cov": [1, 2]}]
    assert f.handle_positions("r1", msg("r1", 7, 2, 0.002, entries), 100.002) == 0
    assert f.c["malformed"] == len(bad) + 4
    assert f.tracks[1].x == x0
    # duplicate, out of order (lower msg; same msg number with a new t is a duplicate too)
    good3 = msg("r1", 7, 3, 0.003, [world_entry(r1, 1, 800.0, 800.0, 0.003)])
    assert f.handle_positions("r1", good3, 100.003) == 1
    x1 = list(f.tracks[1].x)
    assert f.handle_positions("r1", good3, 100.004) == 0
    assert f.handle_positions("r1", msg("r1", 7, 2, 0.0025, far), 100.004) == 0
    assert f.handle_positions("r1", msg("r1", 7, 4, 0.003, far), 100.004) == 0   # t not increasing
    assert (f.c["duplicate"], f.c["out_of_order"]) == (1, 2)
    # late: measured at 0.004 s but arriving 0.5 s later than the receiver's usual delay
    assert f.handle_positions("r1", msg("r1", 7, 5, 0.004, far), 100.504) == 0
    assert f.c["late"] == 1
    assert f.tracks[1].x == x1
    # a new session (the receiver restarted) is accepted from its first message
    assert f.handle_positions("r1", msg("r1", 8, 1, 0.0, [world_entry(r1, 1, 800.0, 800.0, 0.0)]),
                              100.6) == 1
    assert f.c["sessions"] == 2
    assert f.c["fused"] == 3


def run_path(f, site, path, duration, rate, sigma, rng, bias=None, receivers=None):
    """Feed every receiver that sees the agent; returns [(t, truth, track estimate)]."""
    out = []
    n = int(duration * rate)
    counters = {rid: 0 for rid in site.receivers}
    for k in range(n):
        t = k / rate
        xw, yw = path(t)
        for rid, r in site.receivers.items():
            if receivers and rid not in receivers:
                continue
            if not in_polygon(r.footprint, xw, yw):
                continue
            bx, by = (bias or {}).get(rid, (0.0, 0.0))
            e = world_entry(r, 1, xw + bx, yw + by, t, sigma,
                            (rng.gauss(0, sigma), rng.gauss(0, sigma)))
            counters[rid] += 1
            f.handle_positions(rid, msg(rid, 1, counters[rid], t, [e]), 1000.0 + t)
        tr = f.tracks.get(1)
        if tr is not None:
            out.append((t, (xw, yw), (tr.x[0], tr.x[1]), len([1 for v in tr.rx_seen.values()
                                                                  if t - (v - 1000.0) < 0.01])))
    return out


def test_track_accuracy_and_handover_without_jump(site, F):
    rng = random.Random(3)
    f = F(site)
    sigma = 2.0
    line = lambda t: (300.0 + 700.0 * t, 1000.0)                 # r1 -> r2 at 0.7 m/s
    res = run_path(f, site, line, 4.0, 500.0, sigma, rng)
    err = np.array([math.hypot(e[0] - tr[0], e[1] - tr[1]) for _, tr, e, _ in res[100:]])
    assert np.sqrt((err ** 2).mean()) < sigma, "the filter must beat one measurement"
    # handover: positions where the set of receivers seeing the agent changes
    est = np.array([e for _, _, e, _ in res])
    steps = np.hypot(*np.diff(est, axis=0).T)
    expected = 700.0 / 500.0                                     # motion per step [mm]
    assert steps[100:].max() < expected + 3 * sigma
    # the 99.9 % gate rejects about 1 in 1000 good measurements, never a run of them
    assert f.c["gated"] <= 0.005 * f.c["positions"] and f.c["track_restarts"] == 0


def test_covariance_weighting(site, F):
    f = F(site)
    r1, r2 = site.receivers["r1"], site.receivers["r2"]
    x, y = 2000.0, 1000.0                                        # in both footprints
    f.handle_positions("r1", msg("r1", 1, 1, 0.0, [world_entry(r1, 1, x, y, 0.0, 1.0)]), 10.0)
    # r2 reports 20 mm off with sigma 10: the fused track moves by 20 * 1 / (1 + 100) mm
    f.handle_positions("r2", msg("r2", 1, 1, 0.0, [world_entry(r2, 1, x + 20.0, y, 0.0, 10.0)]),
                       10.0)
    assert f.tracks[1].x[0] - x == pytest.approx(20.0 / 101.0, rel=1e-6)


def test_late_measurement_within_window_uses_the_motion_model(site, F):
    f = F(site, accel_mm_s2=1e-3)
    r1 = site.receivers["r1"]
    v = 1000.0                                                   # mm/s along x
    for k in range(200):
        t = k * 0.002
        f.handle_positions("r1", msg("r1", 1, k + 1, t, [world_entry(r1, 1, 300 + v * t, 800.0, t)]),
                           5.0 + t)
    tr = f.tracks[1]
    assert tr.x[2] == pytest.approx(v, rel=1e-3)
    # r2 sees the agent 30 ms in the past of the track: exactly where it was then
    t_old = tr.ts - 5.0 - 0.03
    r2 = site.receivers["r2"]
    x_before = tr.x[0]
    f.handle_positions("r2", msg("r2", 1, 1, t_old, [world_entry(r2, 1, 300 + v * t_old, 800.0,
                                                                 t_old)]), 5.0 + t_old)
    assert f.tracks[1].x[0] == pytest.approx(x_before, abs=0.05)
    assert f.c["late"] == 0 and f.c["gated"] == 0


def test_span_dates_a_position_at_the_middle_of_its_window(site, F):
    f = F(site, accel_mm_s2=1e-3)
    r1 = site.receivers["r1"]
    v, S = 1000.0, 0.02                                          # mm/s along x; 20 ms windows
    # each position is the mean over the window [t - S, t]: the agent's place at t - S / 2
    for k in range(100):
        t = 0.1 + k * 0.002
        e = world_entry(r1, 1, 300 + v * (t - S / 2), 800.0, t)
        e["span"] = S
        assert f.handle_positions("r1", msg("r1", 1, k + 1, t, [e]), 5.0 + t) == 1
    tr = f.tracks[1]
    assert tr.ts == pytest.approx(5.0 + t - S / 2, abs=1e-12)
    assert tr.x[0] == pytest.approx(300 + v * (t - S / 2), abs=0.05)   # no lag of S / 2
    assert tr.x[2] == pytest.approx(v, rel=1e-3)
    # not a number in 0 .. 10 s: the entry is malformed; null is no span
    bad = [-0.001, "0.02", 10.5, True, [0.02]]
    for k, b in enumerate(bad):
        e = world_entry(r1, 1, 300 + v * t, 800.0, t)
        e["span"] = b
        t += 0.002
        assert f.handle_positions("r1", msg("r1", 1, 200 + k, t, [e]), 5.0 + t) == 0
    assert f.c["malformed"] == len(bad)
    e = world_entry(r1, 1, 300 + v * (t + 0.002), 800.0, t + 0.002)
    e["span"] = None
    assert f.handle_positions("r1", msg("r1", 1, 300, t + 0.002, [e]), 5.0 + t + 0.002) == 1
    assert f.tracks[1].ts == pytest.approx(5.0 + t + 0.002, abs=1e-12)


def test_umeyama_recovers_a_pose_from_recorded_messages(tmp_path, site):
    r1, r2 = site.receivers["r1"], site.receivers["r2"]
    rng = random.Random(5)
    rec = tmp_path / "rec.jsonl"
    with open(rec, "w") as fh:
        for k in range(60):
            xw, yw = 1700.0 + rng.uniform(-250, 250), 1000.0 + rng.uniform(-600, 600)
            for rid, r in (("r1", r1), ("r2", r2)):
                e = world_entry(r, 1, xw, yw, k * 0.01)
                fh.write(json.dumps({"arrival": 100.0 + k * 0.01 + (1e-4 if rid == "r2" else 0),
                                     "topic": f"psdrx/{rid}/positions",
                                     "payload": msg(rid, 1, k + 1, k * 0.01, [e]).decode()}) + "\n")
    R, t, n, rms = poses.estimate(str(rec), "r1", "r2")
    # truth: r2 -> r1 frame = R1^T (R2 p + t2 - t1)
    Rt = r1.R.T @ r2.R
    tt = r1.R.T @ (r2.t - r1.t)
    assert n == 60 and rms < 1e-6
    assert np.abs(R - Rt).max() < 1e-9 and np.abs(t - tt).max() < 1e-6
    # the command: writes site.json with r2's pose estimated from r1's
    bad = layout.grid_site()
    bad.receivers["r2"].t = bad.receivers["r2"].t + 50.0
    bad.save(tmp_path / "site.json")
    out = tmp_path / "site2.json"
    p = subprocess.run([sys.executable, "-m", "psdrx_site", "poses", "--site",
                        str(tmp_path / "site.json"), "--messages", str(rec), "--from", "r1",
                        "--to", "r2", "--write", str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    s2 = site_mod.load(out)
    assert np.abs(s2.receivers["r2"].t - r2.t).max() < 1e-6
    # collinear points: a clear error, exit 5
    with open(rec, "w") as fh:
        for k in range(10):
            for rid, r in (("r1", r1), ("r2", r2)):
                e = world_entry(r, 1, 1600.0 + 10 * k, 1000.0, k * 0.01)
                fh.write(json.dumps({"arrival": 100.0 + k * 0.01, "topic": "",
                                     "payload": msg(rid, 1, k + 1, k * 0.01, [e]).decode()}) + "\n")
    p = subprocess.run([sys.executable, "-m", "psdrx_site", "poses", "--site",
                        str(tmp_path / "site.json"), "--messages", str(rec), "--from", "r1",
                        "--to", "r2"], capture_output=True, text=True)
    assert p.returncode == 5 and "collinear" in p.stderr


@pytest.mark.parametrize("doc,needle", [
    ({"receivers": []}, "non-empty"),
    ({"receivers": [{"id": "a b", "R": np.eye(3).tolist(), "t": [0, 0, 0]}]}, "receivers[0].id"),
    ({"receivers": [{"id": "a", "R": [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "t": [0, 0, 0]}]},
     "rotation"),
    ({"receivers": [{"id": "a", "R": np.eye(3).tolist(), "t": [0, 0]}]}, "receivers[0].t"),
    ({"receivers": [{"id": "a", "R": np.eye(3).tolist(), "t": [0, 0, 0], "fov": 1}]},
     "unknown key \"fov\""),
])
def test_site_json_errors_name_the_key(tmp_path, doc, needle):
    p = tmp_path / "site.json"
    p.write_text(json.dumps(doc))
    r = subprocess.run([sys.executable, "-m", "psdrx_site", "serve", "--site", str(p), "--broker",
                        "mqtt://127.0.0.1:1/"], capture_output=True, text=True)
    assert r.returncode == 3 and needle in r.stderr, r.stderr


def record_stream(path, site, seconds=3.0, rate=500.0, seed=11):
    """A stream in the format of `serve --record-messages` ({"arrival", "topic", "payload"}):
    four agents crossing the receivers' footprints with noise, and every kind of fault the
    fusion counts: a receiver biased by 150 mm for a while (gated runs, track restarts), a
    receiver silent for 1.2 s (lost tracks), positions dated 30 ms and 300 ms in the past,
    duplicates, reordering, a receiver restart (new session), positions without covariance, with
    a degenerate one, with other statuses, with a span (r1, r4), and malformed messages and
    entries of every kind."""
    rng = random.Random(seed)
    paths = layout.crossing_paths(seconds)
    paths[4] = lambda t: (3400.0 + 100.0 * math.sin(t), 500.0)   # seen by r2 alone
    paths[5] = lambda t: (600.0, 3300.0 + 100.0 * t)             # seen by r3 alone
    sessions = {rid: 100 + i for i, rid in enumerate(site.receivers)}
    nmsg = {rid: 0 for rid in site.receivers}
    out = []

    def emit(arrival, rid, body):
        out.append({"arrival": arrival, "topic": f"psdrx/{rid}/positions",
                    "payload": body if isinstance(body, str) else body.decode("utf-8", "replace")})

    n = int(seconds * rate)
    for k in range(n):
        t = k / rate
        for rid, r in site.receivers.items():
            if rid == "r3" and 1.0 < t < 2.2:                   # silent: tracks get lost
                continue
            if rid == "r4" and k == n // 2:                     # restarted: a new session
                sessions[rid] += 1000
                nmsg[rid] = 0
            ents = publisher.synthetic_sets(r, paths, t, 1.5, rng)
            for e in ents:
                if rid == "r2" and 0.8 < t < 1.4:               # a bias beyond the gate
                    e["x"] += 150.0
                if rng.random() < 0.05:
                    del e["cov"]
                elif rng.random() < 0.02:
                    e["cov"] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # degenerate: default sigma
                if rng.random() < 0.02:
                    e["status"] = rng.choice(["no_signal", "adc_saturated", "not_detected"])
                if rid in ("r1", "r4"):                         # tone windows, Gold periods
                    e["span"] = 0.01 if e["agent"] % 2 else 0.02044
            if rng.random() < 0.02:                             # outside its footprint
                far = (3900.0, 3900.0) if rid != "r4" else (100.0, 100.0)
                ents.append(publisher.position_entry(t, 1, publisher.to_receiver(r, *far), 1.5))
            if rng.random() < 0.01:
                ents.append(rng.choice([5, {"agent": 1, "status": "ok", "x": "1", "y": 0, "z": 0},
                                        {"agent": True, "status": "ok", "x": 0, "y": 0, "z": 0},
                                        {"agent": 2 ** 70, "status": "ok", "x": 0, "y": 0, "z": 0},
                                        {"agent": 1, "status": "ok", "x": 0, "y": 0, "z": 0,
                                         "cov": [1, 2]},
                                        {"agent": 1, "status": "ok", "y": 0, "z": 0},
                                        {"agent": 1, "status": "ok", "x": 0, "y": 0, "z": 0,
                                         "span": -0.01},
                                        {"agent": 1, "status": "ok", "x": 0, "y": 0, "z": 0,
                                         "span": "0.01"}]))
            nmsg[rid] += 1
            dt_late = 0.03 if rng.random() < 0.02 else (0.3 if rng.random() < 0.003 else 0.0)
            if rid == "r1" and t > 2.5:                         # its network slows down: late
                dt_late = 0.3
            # r4's latency varies by up to 90 ms (late: never; its positions dated up to 90 ms
            # before the others': the exact past-position update)
            jitter = 0.09 * rng.random() if rid == "r4" else 0.002 * rng.random()
            arrival = 50.0 + t + jitter + dt_late
            body = msg(rid, sessions[rid], nmsg[rid], t, ents, wall=1.0e9 + t)
            emit(arrival, rid, body)
            u = rng.random()
            if u < 0.005:
                emit(arrival + 1e-4, rid, body)                # duplicate
            elif u < 0.01:
                emit(arrival + 1e-4, rid, msg(rid, sessions[rid], nmsg[rid] - 1, t - 0.001, ents))
            elif u < 0.02:
                emit(arrival, rid, rng.choice([
                    b"not json", b"[1, 2]", b"{}", b'{"receiver": "' + rid.encode() + b'"}',
                    msg(rid, "7", nmsg[rid] + 1, t, ents), msg(rid, True, nmsg[rid] + 1, t, ents),
                    msg(rid, sessions[rid], nmsg[rid] + 1, "1", ents),
                    msg("r9", sessions[rid], nmsg[rid] + 1, t, ents),
                    msg(rid, sessions[rid], 2 ** 64, t, ents),
                    msg(rid, sessions[rid], nmsg[rid] + 1, t, ents).replace(b'"t": ', b'"t": NaN, "u": ', 1),
                    msg(rid, sessions[rid], nmsg[rid] + 1, t, [{"agent": 1, "status": "ok",
                                                                "x": 0, "y": 0, "z": 0}]).replace(b'"x": 0', b'"x": 1e999'),
                    b'{"receiver": "' + rid.encode() + b'", "positions": [], "session": 1, "msg": 1, "t": 1,}',
                    b"\xff\xfe{}"]))
        if k == n // 3:
            emit(50.0 + t, "ghost", msg("ghost", 1, 1, t, []))
    # repeated keys: the last one counts (in both)
    emit(50.0 + seconds, "r1", b'{"receiver": "r9", "receiver": "r1", "session": 100, "msg": 1, '
                                b'"msg": 999999, "t": 99.0, "positions": []}')
    out.sort(key=lambda d: d["arrival"])
    with open(path, "w") as f:
        for d in out:
            f.write(json.dumps(d) + "\n")
    return len(out)


def track_state(f):
    return {a: (tr.x, tr.P, tr.ts, tr.n, tr.gated_run, tr.born, list(tr.trail), tr.rx_seen)
            for a, tr in f.tracks.items()}


def test_compiled_fusion_equals_the_reference_on_a_recorded_stream(tmp_path, site):
    rec = tmp_path / "rec.jsonl"
    n = record_stream(rec, site)
    msgs = []
    with open(rec) as fh:
        for line in fh:
            d = json.loads(line)
            msgs.append((d["topic"].split("/")[1], d["payload"].encode(), d["arrival"]))
    ref, cc = Fusion(site), CFusion(site)
    for i, (rid, body, now) in enumerate(msgs):
        assert ref.handle_positions(rid, body, now) == cc.handle_positions(rid, body, now), i
        if i % 97 == 0:
            assert ref.c == cc.c, i
            assert track_state(ref) == track_state(cc), i
    c = ref.c
    print("recorded stream:", n, "messages;", c)
    # the stream exercises every counter of the message checks
    for k in ("malformed", "unknown_receiver", "duplicate", "out_of_order", "late", "gated",
              "track_restarts", "sessions", "outside_footprint"):
        assert c[k] > 0, (k, c)
    assert c == cc.c and track_state(ref) == track_state(cc)
    a, b = ref.snapshot(60.0), cc.snapshot(60.0)
    for s in (a, b):
        s.pop("latency_ms")
    assert a == b
    # the same through batches of any size (the service's path)
    cb = CFusion(site)
    i = 0
    rng = random.Random(2)
    while i < len(msgs):
        k = rng.choice([1, 7, 64, 500])
        cb.handle_batch(msgs[i:i + k])
        i += k
    assert cb.c == c and track_state(cb) == track_state(ref)


@pytest.mark.parametrize("opt,val", [("--lost-ms", "0"), ("--lost-ms", "nan"),
                                     ("--lost-ms", "inf"), ("--late-ms", "-1")])
def test_serve_refuses_bad_time_options(tmp_path, opt, val):
    layout.grid_site().save(tmp_path / "site.json")
    p = subprocess.run([sys.executable, "-m", "psdrx_site", "serve", "--site",
                        str(tmp_path / "site.json"), "--broker", "mqtt://u:p@127.0.0.1:1/", opt,
                        val], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and opt in p.stderr, p.stderr


def test_lost_after_the_lost_time(site, F):
    f = F(site, lost_s=0.5)
    r1 = site.receivers["r1"]
    for k, t in enumerate((0.0, 0.4, 0.95)):                    # 0.4 s: kept; 0.55 s: lost
        f.handle_positions("r1", msg("r1", 1, k + 1, t, [world_entry(r1, 1, 800.0, 800.0, t)]),
                           10.0 + t)
    assert f.c["track_restarts"] == 1 and f.c["fused"] == 3


def test_positions_outside_the_footprint_are_counted_not_fused(site, F):
    f = F(site)
    r1 = site.receivers["r1"]
    inside = world_entry(r1, 1, 800.0, 800.0, 0.0)
    outside = world_entry(r1, 2, 2400.0, 800.0, 0.0)     # r1's footprint ends at x = 2150
    assert f.handle_positions("r1", msg("r1", 1, 1, 0.0, [inside, outside]), 10.0) == 1
    assert f.c["outside_footprint"] == 1 and f.c["positions"] == 2
    assert 1 in f.tracks and 2 not in f.tracks
    # the neighbour whose footprint holds the point fuses it
    r2 = site.receivers["r2"]
    assert f.handle_positions("r2", msg("r2", 1, 1, 0.0, [world_entry(r2, 2, 2400.0, 800.0,
                                                                     0.0)]), 10.0) == 1
    # no footprint in site.json: every position counts
    s2 = layout.grid_site()
    s2.receivers["r1"].footprint = None
    g = F(s2)
    assert g.handle_positions("r1", msg("r1", 1, 1, 0.0, [outside]), 10.0) == 1
