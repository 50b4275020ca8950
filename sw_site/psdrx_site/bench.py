"""bench-site: receivers x agents at a set rate through a real Mosquitto broker into one fusion
process -> build/bench/site.json (+ site.md, a table).

Feeder processes (P of them, each owning receivers/P receivers) write pre-formatted messages
of the `psdrx run --mqtt` schema (4 agents a set, each with its covariance) on the receiver's
period into one `mosquitto_pub -l` per receiver (Mosquitto's own C client); this process runs the fusion (psdrx_site.fusion, paho-mqtt network thread)
exactly as `psdrx-site serve` does. Measured over the steady part of each step: messages and
positions fused per second, fusion latency (publisher's wall clock in the message to the end of
its fusion; same host), CPU of the fusion process, the broker and the publishers (/proc).
Steps: the target rate first, then lower rates to find what one fusion process sustains.
The fusion is the compiled path (psdrx_site.cfusion) with its own libmosquitto subscriber, as
in `psdrx-site serve`; `--subscriber paho` feeds it batches from paho-mqtt instead, `--fusion
python` measures the reference. The feeders run at niceness 10 (`--nice-publishers`):
on a shared machine the process measured is the fusion.
"""

import argparse
import collections
import json
import math
import multiprocessing as mp
import os
import random
import threading
import time

import paho.mqtt.client as mqtt

from . import layout
from .broker import Broker
from .cfusion import make_fusion

USERS = {"rx": "bench-rx", "site": "bench-site"}


def clk_tck():
    return os.sysconf("SC_CLK_TCK")


def proc_cpu_s(pid, children=False):
    """CPU seconds of a process (with its waited-for children when asked)."""
    try:
        f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
        v = int(f[11]) + int(f[12]) + ((int(f[13]) + int(f[14])) if children else 0)
        return v / clk_tck()
    except (OSError, IndexError):
        return 0.0


def tree_cpu_s(pid):
    """CPU seconds of a process and its live children (the mosquitto_pub clients)."""
    tot = proc_cpu_s(pid)
    try:
        for c in open(f"/proc/{pid}/task/{pid}/children").read().split():
            tot += proc_cpu_s(int(c))
    except OSError:
        pass
    return tot


def publisher_proc(port, rids, site_json, rate, seconds, agents, q, nice=0):
    """Feeds one `mosquitto_pub -l` per receiver (a C client: one message per stdin line) with
    pre-formatted sets on the receiver period; only t, msg and wall change per message."""
    import subprocess
    from . import publisher, site as site_mod
    if nice:
        os.nice(nice)          # the feeders yield to the fusion (the process measured)
    s = site_mod.parse(site_json)
    rng = random.Random(os.getpid())
    session = rng.randrange(1 << 31)
    pubs, pre = {}, {}
    for rid in rids:
        r = s.receivers[rid]
        base = (int(rid[1:]) - 1) * agents                       # agent ids unique per receiver
        variants = []
        spots = [(r.tt[0] + rng.uniform(-400, 400), r.tt[1] + rng.uniform(-400, 400))
                 for _ in range(agents)]
        for v in range(16):
            ents = []
            for a, (xw, yw) in enumerate(spots):
                p = publisher.to_receiver(r, xw, yw)
                ents.append(f'{{"t": @T, "agent": {base + a + 1}, "x": {p[0] + rng.gauss(0, 1):.6f}, '
                            f'"y": {p[1] + rng.gauss(0, 1):.6f}, "z": {p[2]:.6f}, "theta_x": 0.1, '
                            f'"theta_y": -0.1, "impact": [1.0, -1.0], "status": "ok", '
                            f'"cov": [1.0, 0.0, 0.0, 1.0, 0.0, 0.0]}}')
            variants.append(", ".join(ents))
        pre[rid] = variants
        pubs[rid] = subprocess.Popen(
            ["mosquitto_pub", "-h", "127.0.0.1", "-p", str(port), "-u", "rx", "-P", USERS["rx"],
             "-q", "0", "-t", f"psdrx/{rid}/positions", "-l", "-i", f"bench-{rid}",
             "--nodelay"],                   # as psdrx run --mqtt (MOSQ_OPT_TCP_NODELAY)
            stdin=subprocess.PIPE)
    time.sleep(0.5)
    period = 1.0 / rate
    t0 = time.monotonic()
    n = late = k = 0
    while True:
        due = t0 + k * period
        now = time.monotonic()
        if now - t0 > seconds:
            break
        if due > now:
            time.sleep(due - now)
        elif now - due > 0.05:
            late += 1
        t = repr(k * period)
        wall = repr(time.time())
        for rid in rids:
            pos = pre[rid][k & 15].replace("@T", t)
            line = (f'{{"receiver": "{rid}", "session": {session}, "msg": {k + 1}, "t": {t}, '
                    f'"wall": {wall}, "positions": [{pos}]}}\n')
            pubs[rid].stdin.write(line.encode())
            pubs[rid].stdin.flush()
            n += 1
        k += 1
    for p in pubs.values():
        p.stdin.close()
    for p in pubs.values():
        p.wait(timeout=30)
    q.put((n, late))


def step(broker, site, receivers, agents, rate, seconds, nproc, impl="c", nice=0,
         subscriber="c"):
    # the path of `psdrx-site serve`: the network thread queues, the fusion thread fuses batches
    os.environ["PSDRX_SITE_FUSION"] = impl
    fusion = make_fusion(site, late_s=10.0)       # latency is measured, not cut off
    lock = threading.Lock()
    inbox = collections.deque()
    stop = threading.Event()

    def on_message(cl, u, m):
        inbox.append((m.topic.split("/")[1], m.payload, time.monotonic()))

    def fuse_loop():
        while not stop.is_set() or inbox:
            n = len(inbox)
            if not n:
                time.sleep(0.001)
                continue
            items = [inbox.popleft() for _ in range(n)]
            with lock:
                fusion.handle_batch(items)

    def counters():
        with lock:
            c = fusion.c
        return c["messages"], c["fused"]

    fth = threading.Thread(target=fuse_loop, daemon=True)
    fth.start()
    if subscriber == "c":
        fusion.mqtt_start("127.0.0.1", broker.port, "site", USERS["site"], None, "bench-fusion")
    else:
        c = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id="bench-fusion")
        c.username_pw_set("site", USERS["site"])
        c.on_message = on_message
        c.connect("127.0.0.1", broker.port)
        c.subscribe("psdrx/+/positions", 0)
        c.loop_start()
    time.sleep(0.3)
    rids = list(site.receivers)[:receivers]
    q = mp.Queue()
    sj = site.to_json()
    procs = [mp.Process(target=publisher_proc,
                        args=(broker.port, rids[i::nproc], sj, rate, seconds, agents, q, nice))
             for i in range(nproc)]
    for p in procs:
        p.start()
    # steady part: from 1 s after the start to 0.5 s before the end
    t_start = time.monotonic()
    window = (t_start + 1.0, t_start + seconds - 0.5)
    time.sleep(1.0)
    m0, f0 = counters()
    cpu0 = time.process_time()
    b0 = proc_cpu_s(broker.proc.pid)
    p0 = sum(tree_cpu_s(p.pid) for p in procs)
    w0 = time.monotonic()
    time.sleep(max(seconds - 1.5, 0.5))
    w1 = time.monotonic()
    m1, f1 = counters()
    cpu1 = time.process_time()
    b1 = proc_cpu_s(broker.proc.pid)
    p1 = sum(tree_cpu_s(p.pid) for p in procs)
    sent = late = 0
    for p in procs:
        n, lt = q.get(timeout=60)
        sent += n
        late += lt
    for p in procs:
        p.join(timeout=30)
    time.sleep(1.0)
    if subscriber == "c":
        fusion.mqtt_stop()
    else:
        c.disconnect()
        c.loop_stop()
    stop.set()
    fth.join(timeout=60)
    dt = w1 - w0
    with lock:
        if hasattr(fusion, "latencies"):
            lat = sorted(d for a, d in fusion.latencies() if window[0] <= a < window[1])
        else:
            lat = sorted(fusion.latency)

    def pct(p):
        return round(1e3 * lat[min(len(lat) - 1, int(p * (len(lat) - 1)))], 3) if lat else None

    return {"receivers": len(rids), "agents": agents, "rate_per_receiver": rate,
            "offered_msgs_per_s": round(len(rids) * rate, 1),
            "published_msgs_per_s": round(sent / seconds, 1),
            "fusion": impl, "subscriber": subscriber,
            "msgs_per_s": round((m1 - m0) / dt, 1),
            "positions_per_s": round((f1 - f0) / dt, 1),
            "fusion_latency_ms": {"p50": pct(0.5), "p99": pct(0.99)},
            "cpu_pct": round(100 * (cpu1 - cpu0) / dt, 1),
            # CPU of the fusion process per message it handled (network thread included)
            "fusion_cpu_us_per_msg": (round(1e6 * (cpu1 - cpu0) / (m1 - m0), 1)
                                      if m1 > m0 else None),
            "cpu_pct_broker": round(100 * (b1 - b0) / dt, 1),
            "cpu_pct_publishers": round(100 * (p1 - p0) / dt, 1),
            "publisher_ticks_late": late, "counters": dict(fusion.c)}


def fusion_alone(site, receivers, agents, sets=1000):
    """CPU per message of the fusion alone (no broker, no network: the bytes of the feeders'
    messages handed over in batches of 200), compiled and reference: what one core would
    carry. Returns {impl: {"cpu_us_per_msg", "positions_per_cpu_s"}}."""
    from . import publisher
    rng = random.Random(1)
    rids = list(site.receivers)[:receivers]
    items = []
    spots = {rid: [(site.receivers[rid].tt[0] + rng.uniform(-400, 400),
                    site.receivers[rid].tt[1] + rng.uniform(-400, 400)) for _ in range(agents)]
             for rid in rids}
    for k in range(sets):
        t = k * 1e-3
        for i, rid in enumerate(rids):
            r = site.receivers[rid]
            ents = []
            for a, (xw, yw) in enumerate(spots[rid]):
                p = publisher.to_receiver(r, xw + 0.5 * k, yw)
                ents.append({"t": t, "agent": i * agents + a + 1, "x": p[0] + rng.gauss(0, 1),
                             "y": p[1] + rng.gauss(0, 1), "z": p[2], "theta_x": 0.1,
                             "theta_y": -0.1, "impact": [1.0, -1.0], "status": "ok",
                             "cov": [1.0, 0.0, 0.0, 1.0, 0.0, 0.0]})
            items.append((rid, json.dumps({"receiver": rid, "session": 7, "msg": k + 1, "t": t,
                                           "wall": time.time(), "positions": ents}).encode(),
                          100.0 + t))
    out = {}
    for impl in ("c", "python"):
        os.environ["PSDRX_SITE_FUSION"] = impl
        f = make_fusion(site, late_s=10.0)
        use = items if impl == "c" else items[:4000]
        c0 = time.process_time()
        for i in range(0, len(use), 200):
            f.handle_batch(use[i:i + 200])
        dt = time.process_time() - c0
        out[impl] = {"messages": len(use), "cpu_us_per_msg": round(1e6 * dt / len(use), 2),
                     "positions_per_cpu_s": round(f.c["fused"] / dt)}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--receivers", type=int, default=20)
    ap.add_argument("--agents", type=int, default=4)
    ap.add_argument("--rate", type=float, default=1000.0, help="sets/s per receiver (target)")
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--procs", type=int, default=2, help="feeder processes")
    ap.add_argument("--sweep", default="500,250,100,50", help="lower rates tried after the target")
    ap.add_argument("--fusion", default="c", choices=("c", "python"),
                    help="the compiled fusion (psdrx_site.cfusion) or the Python reference")
    ap.add_argument("--subscriber", default="c", choices=("c", "paho"),
                    help="with the compiled fusion: its own libmosquitto subscriber (as `serve`) "
                         "or paho-mqtt queueing batches for it")
    ap.add_argument("--nice-publishers", type=int, default=10,
                    help="niceness of the feeders and their mosquitto_pub clients")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    nx = math.ceil(math.sqrt(a.receivers))
    site = layout.grid_site(nx=nx, ny=math.ceil(a.receivers / nx), floor=1700.0 * nx + 300.0)
    rows = []
    load0 = os.getloadavg()
    alone = fusion_alone(site, a.receivers, a.agents)
    print(json.dumps({"fusion_alone": alone}), flush=True)
    with Broker(USERS) as broker:
        for rate in [a.rate] + [float(x) for x in a.sweep.split(",") if x]:
            r = step(broker, site, a.receivers, a.agents, rate, a.seconds, a.procs, a.fusion,
                     a.nice_publishers, a.subscriber if a.fusion == "c" else "paho")
            rows.append(r)
            print(json.dumps({k: v for k, v in r.items() if k != "counters"}), flush=True)
    target = rows[0]
    ok = [r for r in rows if r["fusion_latency_ms"]["p99"] is not None and
          r["fusion_latency_ms"]["p99"] < 20.0 and r["msgs_per_s"] > 0.95 * r["offered_msgs_per_s"]]
    best = max(ok, key=lambda r: r["positions_per_s"]) if ok else None
    out = {k: target[k] for k in ("receivers", "agents", "msgs_per_s", "positions_per_s",
                                  "fusion_latency_ms", "cpu_pct")}
    out.update({"target": {"receivers": a.receivers, "agents": a.agents,
                           "sets_per_s_per_receiver": a.rate,
                           "positions_per_s": a.receivers * a.agents * a.rate,
                           "p99_ms": 20.0},
                "met": bool(best is target), "offered_msgs_per_s": target["offered_msgs_per_s"],
                "sustained": ({k: best[k] for k in ("rate_per_receiver", "msgs_per_s",
                                                    "positions_per_s", "fusion_latency_ms",
                                                    "cpu_pct")} if best else None),
                "fusion": a.fusion, "fusion_alone": alone, "steps": rows, "host_cpus": os.cpu_count(),
                "loadavg_at_start": load0,
                "loadavg_at_end": os.getloadavg()})
    with open(os.path.join(a.out, "site.json"), "w") as f:
        json.dump(out, f, indent=1)
    with open(os.path.join(a.out, "site.md"), "w") as f:
        f.write(f"fusion: {a.fusion}, subscriber: {rows[0]['subscriber']}; load average at start {load0[0]:.1f}, at end "
                f"{out['loadavg_at_end'][0]:.1f} ({os.cpu_count()} CPUs)\n\n")
        f.write("fusion alone (no broker; CPU time per message of the feeders' bytes): "
                + "; ".join(f"{k}: {v['cpu_us_per_msg']} us, {v['positions_per_cpu_s']} "
                            f"positions per CPU second" for k, v in alone.items()) + "\n\n")
        f.write("| sets/s per receiver | offered msgs/s | fused msgs/s | positions/s | "
                "latency p50 ms | p99 ms | fusion CPU % | broker CPU % | publishers CPU % |\n"
                "|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['rate_per_receiver']:g} | {r['offered_msgs_per_s']:g} | "
                    f"{r['msgs_per_s']:g} | {r['positions_per_s']:g} | "
                    f"{r['fusion_latency_ms']['p50']} | {r['fusion_latency_ms']['p99']} | "
                    f"{r['cpu_pct']} | {r['cpu_pct_broker']} | {r['cpu_pct_publishers']} |\n")
    print(open(os.path.join(a.out, "site.md")).read())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
