"""The site through a real Mosquitto broker (password file, no anonymous clients):

* `psdrx run --mqtt` (host build, and the ARM build under qemu-arm when PSDRX_ARM_MQTT names
  it) against the fake PL: one message per set with covariances, retained status, last will,
  wrong password, broker down at start and restarted mid-run (the run goes on, reconnects and
  counts what it dropped);
* the fusion service with four receivers' publishers, a malformed publisher, one receiver
  going offline and back and a broker restart, checked through its tracks topic, its counters
  and a headless Chromium loading the live view (agent markers along the simulated paths).
"""

import json
import math
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import paho.mqtt.client as mqtt
import pytest

from psdrx_site import layout, publisher
from psdrx_site.broker import Broker, Subscriber as Sub
from psdrx_site.site import Receiver

TOP = Path(__file__).resolve().parents[2]
PSDRX = os.environ.get("PSDRX_HOST", str(TOP / "build" / "host" / "psdrx"))
FAKE_PL = os.environ.get("PSDRX_FAKE_PL", str(TOP / "build" / "host" / "fake_pl"))
ARM = os.environ.get("PSDRX_ARM_MQTT", "")
QEMU = ["qemu-arm", "-cpu", "cortex-a9"]
USERS = {"rx": "rx-secret", "site": "site-secret", "viewer": "v"}

CFG = {"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
       "lens": {"f_mm": 16.0, "cx_mm": 0.05, "cy_mm": -0.02, "k1": -0.01, "k2": 0.001},
       "plane": [0.1, -0.05, 1.0, -2400.0],
       "electrical": {"gain": [1.0, 1.0, 1.0, 1.0], "offset": [0, 0, 0, 0]},
       "run": {"window_ms": 10, "hop_ms": 1, "noise_band": True,
               # band-pass words for the fake PL (CAPS2.COEFS_PER_BAND = 6): 4 bands + noise
               "tone_coefs": [[b * 6 + k for k in range(6)] for b in range(5)],
               "agents": [{"id": 10 + b, "band": b} for b in range(4)]},
       "output": {"receiver_id": "rx7", "amp_sigma": 100.0}}


@pytest.fixture
def broker(tmp_path):
    b = Broker(USERS, workdir=str(tmp_path / "broker")).start()
    yield b
    b.stop()


def wait_for(cond, timeout=10.0, step=0.02):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if cond():
            return True
        time.sleep(step)
    return cond()


def clients():
    out = [("host", [PSDRX])]
    if ARM:
        out.append(("arm", QEMU + [ARM]))
    return out


def start_fake_pl(tmp, nsets, period_us=0):
    sock = str(tmp / f"pl{time.monotonic_ns()}.sock")
    srv = subprocess.Popen([FAKE_PL, sock, str(nsets)] + ([f"period:{period_us}"] if period_us else []),
                           stdout=subprocess.DEVNULL)
    assert wait_for(lambda: os.path.exists(sock), 5)
    return srv, sock


def test_anonymous_clients_are_refused(broker):
    c = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2)
    rc = []
    c.on_connect = lambda cl, u, f, r, p=None: rc.append(r)
    c.connect("127.0.0.1", broker.port)
    c.loop_start()
    assert wait_for(lambda: rc, 5)
    c.loop_stop()
    assert rc[0].is_failure and "authori" in str(rc[0]).lower()


@pytest.mark.parametrize("name,exe", clients(), ids=[n for n, _ in clients()])
def test_psdrx_run_publishes_sets_status_and_will(tmp_path, broker, name, exe):
    cfgp = tmp_path / "cfg.json"
    cfgp.write_text(json.dumps(CFG))
    sub = Sub(broker)
    nsets = 40
    srv, sock = start_fake_pl(tmp_path, nsets)
    r = subprocess.run(exe + ["run", "--device", "sock:" + sock, "--config", str(cfgp), "--count",
                              str(nsets), "--mqtt", broker.url("rx")],
                       capture_output=True, text=True, timeout=120)
    srv.wait(timeout=30)
    assert r.returncode == 0, r.stderr
    lines = [json.loads(x) for x in r.stdout.splitlines()]
    mc = re.search(r"MQTT: (\d+) sets published, (\d+) dropped", r.stderr)
    assert mc, r.stderr
    # the run waited for the broker before its first set: nothing dropped
    assert mc.group(1) == str(nsets), r.stderr
    assert wait_for(lambda: len(sub.of("rx7/positions")) >= nsets, 5)
    time.sleep(0.3)
    pos = [m for m, _ in sub.of("rx7/positions")]
    # every set published is received (loopback, QoS 0), one message per set with all agents
    assert len(pos) == int(mc.group(1)) and int(mc.group(1)) + int(mc.group(2)) == nsets
    by_t = {}
    for ln in lines:
        by_t.setdefault(ln["t"], []).append(ln)
    for m in pos:
        assert m["receiver"] == "rx7" and isinstance(m["session"], int)
        assert [p["agent"] for p in m["positions"]] == [10, 11, 12, 13]
        for p in m["positions"]:
            ref = next(x for x in by_t[m["t"]] if x["agent"] == p["agent"])
            cov = p.pop("cov")
            assert p.pop("span") == 0.01, "a tone position averages over the 10 ms window"
            assert p == ref, "the same schema and numbers as the line output"
            assert len(cov) == 6 and cov[0] > 0 and cov[3] > 0 and cov[0] * cov[3] > cov[1] ** 2
    assert [m["msg"] for m in pos] == sorted(m["msg"] for m in pos)
    st = sub.of("rx7/status")
    assert st[0][0]["state"] == "online" and st[-1][0]["state"] == "offline"
    assert st[0][0]["pl"]["magic"] == "0x50534452" and len(st[0][0]["config_digest"]) == 16
    sub.close()
    # the retained status reaches a late subscriber
    late = Sub(broker, "psdrx/rx7/status")
    assert wait_for(lambda: late.of("status"), 5)
    assert late.of("status")[0][1] is True and late.of("status")[0][0]["state"] == "offline"
    late.close()

    # killed without a clean stop: the broker publishes the last will "offline"
    sub = Sub(broker)
    srv, sock = start_fake_pl(tmp_path, 100000, 2000)
    p = subprocess.Popen(exe + ["run", "--device", "sock:" + sock, "--config", str(cfgp),
                                "--output", "none", "--mqtt", broker.url("rx")],
                         stderr=subprocess.PIPE, text=True)
    assert wait_for(lambda: len(sub.of("rx7/positions")) > 20, 30)
    p.send_signal(signal.SIGKILL)
    p.wait()
    srv.kill()
    srv.wait()
    # keep-alive 10 s: the broker notices the closed socket at once on loopback
    assert wait_for(lambda: sub.of("rx7/status") and
                    sub.of("rx7/status")[-1][0]["state"] == "offline", 20)
    sub.close()


@pytest.mark.parametrize("name,exe", clients(), ids=[n for n, _ in clients()])
def test_broker_down_wrong_password_and_restart(tmp_path, broker, name, exe):
    cfgp = tmp_path / "cfg.json"
    cfgp.write_text(json.dumps(CFG))
    # wrong password: the run measures every set and drops them all, exit 0
    srv, sock = start_fake_pl(tmp_path, 30)
    r = subprocess.run(exe + ["run", "--device", "sock:" + sock, "--config", str(cfgp), "--count",
                              "30", "--output", "none", "--mqtt",
                              f"mqtt://rx:wrong@127.0.0.1:{broker.port}/"],
                       capture_output=True, text=True, timeout=120)
    srv.wait(timeout=30)
    assert r.returncode == 0, r.stderr
    assert "30 result sets" in r.stderr and "0 sets published, 30 dropped" in r.stderr
    assert "refused" in r.stderr

    # broker down at the start, started after 1 s, restarted mid-run: the run never stops
    broker.stop()
    sub = None
    n = 4000                                                     # >= 8 s at 2 ms per set
    srv, sock = start_fake_pl(tmp_path, n, 2000)                 # ~2 ms per set
    outf = open(tmp_path / "lines.jsonl", "w")
    p = subprocess.Popen(exe + ["run", "--device", "sock:" + sock, "--config", str(cfgp), "--count",
                                str(n), "--mqtt", broker.url("rx")],
                         stdout=outf, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    broker.start()
    sub = Sub(broker)
    assert wait_for(lambda: len(sub.of("rx7/positions")) > 50, 30)
    broker.restart(down_s=0.5)
    _, err = p.communicate(timeout=120)
    outf.close()
    srv.wait(timeout=30)
    assert p.returncode == 0, err
    assert len((tmp_path / "lines.jsonl").read_text().splitlines()) == 4 * n, "every set measured and written while the broker was away"
    m = re.search(r"MQTT: (\d+) sets published, (\d+) dropped, (\d+) connects", err)
    assert m, err
    published, dropped, connects = map(int, m.groups())
    assert published + dropped == n and dropped > 0 and connects >= 2
    assert wait_for(lambda: sub.of("rx7/status") and
                    sub.of("rx7/status")[-1][0]["state"] == "offline", 10)
    # after the restart, sets arrived again
    msgs = [x for x, _ in sub.of("rx7/positions")]
    assert msgs and msgs[-1]["msg"] > 0.6 * n
    sub.close()


# ---- the site: fusion service, publishers, faults, browser ----------------------------------

CHROMIUM = ["chromium", "--headless", "--no-sandbox", "--disable-gpu",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--no-first-run"]


def chromium_dom(url, extra):
    with tempfile.TemporaryDirectory() as prof:
        p = subprocess.Popen(CHROMIUM + [f"--user-data-dir={prof}"] + extra + ["--dump-dom", url],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                             start_new_session=True)
        try:
            out, _ = p.communicate(timeout=60)
        finally:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
    return out


def markers(dom):
    out = {}
    for c in re.findall(r'<circle class="agent"[^>]*>', dom):
        a = int(re.search(r'data-agent="(-?\d+)"', c).group(1))
        hist = re.search(r'data-hist="([^"]*)"', c).group(1).split()
        out[a] = sorted({tuple(map(float, h.split(","))) for h in hist})
    return out


def read_sse(url, n, timeout=20):
    """The first n events of a Server-Sent Events stream, as JSON."""
    import urllib.request
    out = []
    with urllib.request.urlopen(url, timeout=timeout) as r:
        assert r.headers["Content-Type"] == "text/event-stream"
        for line in r:
            if line.startswith(b"data: "):
                out.append(json.loads(line[6:]))
                if len(out) == n:
                    break
    return out


def until(t0, t):
    while time.monotonic() - t0 < t:
        time.sleep(0.05)


def test_site_live(tmp_path, broker):
    """Phases follow the browser (a Chromium load took 3 .. 40 s here, depending on the load): the
    live view while all is well, a broker restart, r2 dropping off (its last will) with the view
    loaded meanwhile, r2 back, the view again and the Server-Sent Events stream."""
    s = layout.grid_site()
    # r5: the receiver name the malformed publisher uses (it sends nothing else)
    s.receivers["r5"] = Receiver("r5", s.receivers["r1"].R, s.receivers["r1"].t)
    sp = tmp_path / "site.json"
    s.save(sp)
    paths = layout.crossing_paths(12.0)
    env = dict(os.environ, PYTHONPATH=f"{TOP / 'sw_site'}:{os.environ.get('PYTHONPATH', '')}")
    svc = subprocess.Popen([sys.executable, "-m", "psdrx_site", "serve", "--site", str(sp),
                            "--broker", broker.url("site"), "--late-ms", "500", "--state-out",
                            str(tmp_path / "state.json")], stdout=subprocess.PIPE, text=True,
                           env=env)
    url = json.loads(svc.stdout.readline())["http"]
    tracks = Sub(broker, "psdrx/site/tracks")
    sigma = 1.0
    rids = [r for r in s.receivers if r != "r5"]
    pubs = {rid: publisher.Publisher(broker.url("rx"), rid) for rid in rids}
    t0 = time.monotonic()
    stop, r2_away = threading.Event(), threading.Event()
    phases = {}

    def mark(name):
        phases[name] = time.monotonic() - t0

    def run(rid):
        rng = random.Random(int(rid[1:]))
        p, r = pubs[rid], s.receivers[rid]
        down = False
        while not stop.is_set():
            t = time.monotonic() - t0
            if rid == "r2" and r2_away.is_set():
                if not down:
                    p.close(clean=False)                         # the broker sends its will
                    down = True
                time.sleep(0.01)
                continue
            if down:
                pubs[rid] = p = publisher.Publisher(broker.url("rx"), rid)
                down = False
            p.send(t, publisher.synthetic_sets(r, paths, t, sigma, rng))
            time.sleep(0.005)

    th = [threading.Thread(target=run, args=(rid,)) for rid in pubs]
    for x in th:
        x.start()
    doms = {}

    def browse(key, query, extra):
        ta = time.monotonic() - t0
        doms[key] = (ta, chromium_dom(url + query, extra), time.monotonic() - t0)

    try:
        until(t0, 1.0)
        # the malformed publisher, as r5: one good message, then each kind of bad one
        bad = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2)
        bad.username_pw_set("rx", USERS["rx"])
        bad.connect("127.0.0.1", broker.port)
        bad.loop_start()
        wait_for(bad.is_connected, 5)

        def m5(n, t):
            return json.dumps({"receiver": "r5", "session": 5, "msg": n, "t": t, "positions": []})

        for body in (m5(1, 100.0), m5(1, 100.0), m5(3, 100.002), m5(2, 100.003),
                     b"\xff\xfe not json", b'{"receiver": "r3"}'):
            bad.publish("psdrx/r5/positions", body, qos=1).wait_for_publish(5)
        bad.publish("psdrx/ghost/positions", b"{}", qos=1).wait_for_publish(5)
        time.sleep(1.5)
        bad.publish("psdrx/r5/positions", m5(4, 100.004), qos=1).wait_for_publish(5)  # late
        bad.disconnect()
        bad.loop_stop()

        browse("poll", "?poll=100", ["--virtual-time-budget=2500"])   # polling, virtual time
        mark("broker_down")
        broker.restart(down_s=1.0)                               # clients reconnect by themselves
        mark("broker_up")
        until(t0, phases["broker_up"] + 2.0)
        r2_away.set()
        mark("r2_away")
        time.sleep(2.5)
        browse("offline", "?poll=100", ["--virtual-time-budget=800"])
        r2_away.clear()
        mark("r2_back")
        time.sleep(2.5)
        browse("sse", "?poll=100", ["--virtual-time-budget=800"])
        # the Server-Sent Events stream the page uses by default, read by a plain client
        # (Chromium's --dump-dom does not wait for a stream's first event)
        sse = read_sse(url + "events", 3)
        mark("end")
    finally:
        stop.set()
        for x in th:
            x.join()
        svc.send_signal(signal.SIGTERM)
        svc.wait(timeout=20)
        for p in pubs.values():
            p.close()
    print("phases:", {k: round(v, 1) for k, v in phases.items()})
    for name, (ta, dom, tb) in doms.items():
        (tmp_path / f"dom_{name}.html").write_text(dom)
        print(f"chromium {name}: {ta:.1f} .. {tb:.1f} s")
    dom1, dom_off, dom2 = (doms[k][1] for k in ("poll", "offline", "sse"))
    st = json.loads((tmp_path / "state.json").read_text())
    c = st["counters"]
    print("site test counters:", c)
    assert (c["malformed"], c["unknown_receiver"], c["duplicate"], c["out_of_order"]) == \
        (2, 1, 1, 1), c
    assert c["late"] >= 1
    assert c["fused"] > 0.9 * c["positions"] and c["positions"] > 3000

    # the browser: markers move along the simulated paths (the page's own history)
    for dom in (dom1, dom_off, dom2):
        assert set(markers(dom)) == {1, 2, 3}, dom[:2000]
    for a, hist in markers(dom1).items():
        for ts, x, y in hist:
            tx, ty = paths[a](ts - t0)
            assert math.hypot(x - tx, y - ty) < 40.0, (a, ts - t0, x, y, tx, ty)
        assert len(hist) >= 5 and math.hypot(hist[-1][1] - hist[0][1],
                                             hist[-1][2] - hist[0][2]) > 30.0, hist
    for a, hist in markers(dom2).items():
        ts, x, y = hist[-1]
        tx, ty = paths[a](ts - t0)
        assert math.hypot(x - tx, y - ty) < 40.0
        assert ts - t0 > phases["r2_back"], "the page shows the state after the faults"
    # the SSE stream: snapshots 0.1 s apart with every track moving along its path
    assert len(sse) == 3 and {t["agent"] for t in sse[-1]["tracks"]} == {1, 2, 3}
    for t in sse[-1]["tracks"]:
        tx, ty = paths[t["agent"]](t["t"] - t0)
        assert math.hypot(t["x"] - tx, t["y"] - ty) < 40.0
    assert sse[-1]["tracks"][0]["t"] > sse[0]["tracks"][0]["t"]
    # receiver r2 was shown offline while it was away, online again afterwards
    assert re.search(r'<tr class="offline" data-rx="r2"', dom_off), dom_off[-3000:]
    assert re.search(r'data-rx="r2" data-state="online"', dom2)

    # the tracks topic: a gap while the broker restarted, then tracks again
    tm = [m for m, _ in tracks.of("tracks")]
    tracks.close()
    assert len(tm) > 50 and {t["agent"] for m in tm for t in m["tracks"]} == {1, 2, 3}
    walls = [m["wall"] for m in tm]
    gaps = [b - a for a, b in zip(walls, walls[1:])]
    assert max(gaps) >= 0.8, "no message while the broker was down"
