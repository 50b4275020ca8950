"""psdrx-site: the site fusion service and its tools (docs/site.md).

  psdrx-site serve --site site.json --broker mqtt://user:pass@host:port/ [--http HOST:PORT]
  psdrx-site poses --site site.json --messages rec.jsonl --from A --to B [--write out.json]

Exit codes: 0 ok, 2 usage, 3 site.json error, 4 I/O, 5 pose estimation failed, 6 the broker
cannot be used (TLS verification failed, or it refused the service's credentials).
"""

import argparse
import json
import signal
import sys
import threading
import time

import numpy as np

from . import poses, site as site_mod


def cmd_serve(a):
    from .service import Service
    for name, v in (("--late-ms", a.late_ms), ("--lost-ms", a.lost_ms)):
        if not (v >= 0 if name == "--late-ms" else v > 0) or v == float("inf"):
            print(f"psdrx-site serve: {name} {v:g}: must be a finite number "
                  f"{'>= 0' if name == '--late-ms' else '> 0'}", file=sys.stderr)
            return 2
    s = site_mod.load(a.site)
    host, _, port = a.http.rpartition(":")
    try:
        svc = Service(s, a.broker, http=(host or "127.0.0.1", int(port)), tracks_hz=a.tracks_hz,
                      record_messages=a.record_messages, cafile=a.cafile,
                      fusion_opts={"late_s": a.late_ms / 1e3, "lost_s": a.lost_ms / 1e3},
                      record_tracks=a.record_tracks)
    except ValueError as e:                      # the broker URL
        print(f"psdrx-site serve: {e}", file=sys.stderr)
        return 2
    except OSError as e:                         # --cafile unreadable or not a certificate
        print(f"psdrx-site serve: --cafile {a.cafile}: {e}", file=sys.stderr)
        return 4
    svc.start()
    print(json.dumps({"http": f"http://{host or '127.0.0.1'}:{svc.http_port}/"}), flush=True)
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    deadline = time.monotonic() + a.seconds if a.seconds > 0 else None
    while not done.wait(0.05) and not svc.failed.is_set():
        if deadline is not None and time.monotonic() >= deadline:
            break
    svc.stop()
    snap = svc.snapshot()
    if a.state_out:
        with open(a.state_out, "w") as f:
            json.dump(snap, f)
    print(json.dumps({"counters": snap["counters"]}), file=sys.stderr)
    return 6 if svc.error else 0


def cmd_poses(a):
    s = site_mod.load(a.site)
    if a.frm not in s.receivers or a.to not in s.receivers:
        print(f"psdrx-site poses: receivers must be in {a.site}", file=sys.stderr)
        return 2
    try:
        R, t, n, rms = poses.estimate(a.messages, a.frm, a.to, a.max_dt)
    except OSError as e:
        print(f"psdrx-site poses: {e}", file=sys.stderr)
        return 4
    except ValueError as e:
        print(f"psdrx-site poses: {e}", file=sys.stderr)
        return 5
    A = s.receivers[a.frm]
    Rw, tw = A.R @ R, A.R @ t + A.t
    out = {"from": a.frm, "to": a.to, "matched": n, "rms_mm": rms, "R_to_from": R.tolist(),
           "t_to_from": t.tolist(), "R": Rw.tolist(), "t": tw.tolist()}
    print(json.dumps(out))
    if a.write:
        B = s.receivers[a.to]
        B.R, B.t = Rw, tw
        B.r = [[float(v) for v in row] for row in Rw]
        B.tt = [float(v) for v in tw]
        s.save(a.write)
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="psdrx-site", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("serve", help="fuse every receiver of the site, publish tracks, live view")
    p.add_argument("--site", required=True)
    p.add_argument("--broker", required=True, help="mqtt://user:pass@host:port/")
    p.add_argument("--cafile", default=None, help="CA file for mqtts://")
    p.add_argument("--http", default="127.0.0.1:0", help="live view address (port 0: any free)")
    p.add_argument("--tracks-hz", type=float, default=20.0)
    p.add_argument("--late-ms", type=float, default=100.0,
                   help="a message delayed this much more than its receiver's usual is late")
    p.add_argument("--lost-ms", type=float, default=1000.0,
                   help="a track not updated for this long starts again at its next position")
    p.add_argument("--record-messages", default=None, help="append every positions message")
    p.add_argument("--record-tracks", default=None,
                   help="at the end, write every track update (JSON lines: service time, agent, "
                        "receiver, its t, measurement x y, track time, track x y)")
    p.add_argument("--seconds", type=float, default=0, help="stop after S seconds (0: on signal)")
    p.add_argument("--state-out", default=None, help="write the final snapshot (JSON)")
    p.set_defaults(fn=cmd_serve)
    p = sub.add_parser("poses", help="pose of receiver TO from agents seen by FROM and TO")
    p.add_argument("--site", required=True)
    p.add_argument("--messages", required=True, help="file of serve --record-messages")
    p.add_argument("--from", dest="frm", required=True)
    p.add_argument("--to", required=True)
    p.add_argument("--max-dt", type=float, default=0.002, help="arrival-time match window [s]")
    p.add_argument("--write", default=None, help="write site.json with TO's estimated pose")
    p.set_defaults(fn=cmd_poses)
    a = ap.parse_args(argv)
    try:
        return a.fn(a)
    except site_mod.SiteError as e:
        print(f"psdrx-site: {e}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
