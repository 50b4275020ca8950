"""Site fusion: receiver messages -> world-frame measurements -> one track per agent.

No I/O here (the service feeds it bytes and the time). Per message (psdrx/<id>/positions,
schema docs/site.md):

* checked: JSON object with receiver (= the topic's), session, msg, t, positions[]; anything
  else is `malformed`; a receiver not in site.json is `unknown_receiver`;
* ordered per receiver and session: msg equal to the last one is `duplicate`, lower (or t not
  increasing) is `out_of_order`; a new session number starts the receiver afresh;
* dated on the service clock: receivers are not synchronised, so each receiver's clock offset
  is the lower envelope of (arrival - t) (allowing 1000 ppm drift); a message whose delay exceeds
  that by more than `late_s` is `late`. Counted messages are ignored, never fused.

Each position with status ok / adc_saturated is transformed into the world frame (site.json
pose), ignored (`outside_footprint`) outside the receiver's footprint when site.json gives one,
and taken with its covariance (message `cov`, else `default_sigma_mm`), and updates its agent's
track: a constant-velocity Kalman filter in world x, y (white acceleration `accel_mm_s2`), with
a chi-square gate (2 dof). Measurements of one agent from several receivers are sequential
updates of the same filter, each weighted by its covariance (the information-weighted fusion),
so a handover between receivers changes only the weights, not the track. A position with a
`span` (the seconds it averages over, ending at the message's t: the tone window, the Gold
period; 0 … MAX_SPAN_S) stands for the middle of that time and updates the track there,
t - span / 2. A message up to `late_s` older than the track is applied with the exact
constant-velocity measurement model (H = [I, dt I], dt < 0) instead of being dropped; older
ones are `late_positions`.
"""

import collections
import json
import math
import time

from .site import in_polygon

CHI2_2DOF_999 = 13.8155
MAX_SPAN_S = 10.0      # a position's "span" beyond this (or negative) is malformed
I64 = 1 << 63


def _float(s):
    v = float(s)
    if math.isinf(v):
        raise ValueError(f"number {s[:40]} out of range")
    return v


def _int(s):
    # integers beyond 64 bits are read as doubles (as yyjson does)
    v = int(s)
    return v if -I64 <= v < 2 * I64 else _float(s)


def _no_constant(s):
    raise ValueError(f"{s} is not JSON")


def loads_strict(payload):
    """Strict JSON (RFC 8259, UTF-8): no NaN/Infinity literals, no number out of double range;
    the reading of the compiled path (yyjson), so that both accept the same messages."""
    if isinstance(payload, (bytes, bytearray)):
        payload = payload.decode("utf-8")
    return json.loads(payload, parse_float=_float, parse_int=_int, parse_constant=_no_constant)


def _i64(v):
    return not isinstance(v, bool) and isinstance(v, int) and -I64 <= v < I64


def _num(v):
    """A JSON number as a finite float, else ValueError."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError
    v = float(v)
    if not math.isfinite(v):
        raise ValueError
    return v


class Track:
    __slots__ = ("agent", "x", "P", "ts", "n", "gated_run", "last_rx", "trail", "last_trail",
                 "rx_seen", "born")

    def __init__(self, agent, ts, z, R, v_sigma=1500.0):
        self.agent = agent
        self.x = [z[0], z[1], 0.0, 0.0]
        vs = v_sigma * v_sigma
        self.P = [[R[0][0], R[0][1], 0.0, 0.0], [R[1][0], R[1][1], 0.0, 0.0],
                  [0.0, 0.0, vs, 0.0], [0.0, 0.0, 0.0, vs]]
        self.ts = ts
        self.born = ts
        self.n = 1
        self.gated_run = 0
        self.trail = collections.deque(maxlen=600)
        self.trail.append((ts, z[0], z[1]))
        self.last_trail = ts
        self.rx_seen = {}

    def predict(self, dt, q):
        if dt <= 0:
            return
        x, P = self.x, self.P
        x[0] += dt * x[2]
        x[1] += dt * x[3]
        # P = F P F^T + Q, F = [[I, dt I], [0, I]]
        FP = [[P[i][j] + dt * P[i + 2][j] for j in range(4)] if i < 2 else list(P[i])
              for i in range(4)]
        for i in range(4):
            FP[i][0] += dt * FP[i][2]
            FP[i][1] += dt * FP[i][3]
        q4, q3, q2 = q * dt ** 4 / 4.0, q * dt ** 3 / 2.0, q * dt * dt
        FP[0][0] += q4
        FP[1][1] += q4
        FP[0][2] += q3
        FP[2][0] += q3
        FP[1][3] += q3
        FP[3][1] += q3
        FP[2][2] += q2
        FP[3][3] += q2
        self.P = FP
        self.ts += dt

    def update(self, z, R, d, gate):
        """Measurement z of the position at (track time + d), d <= 0. Returns the Mahalanobis
        distance squared, or None when outside the gate (state untouched)."""
        x, P = self.x, self.P
        PHt = [[P[i][0] + d * P[i][2], P[i][1] + d * P[i][3]] for i in range(4)]
        s00 = PHt[0][0] + d * PHt[2][0] + R[0][0]
        s01 = PHt[0][1] + d * PHt[2][1] + R[0][1]
        s11 = PHt[1][1] + d * PHt[3][1] + R[1][1]
        det = s00 * s11 - s01 * s01
        if not det > 0:
            return None
        i00, i01, i11 = s11 / det, -s01 / det, s00 / det
        y0 = z[0] - (x[0] + d * x[2])
        y1 = z[1] - (x[1] + d * x[3])
        m2 = y0 * (i00 * y0 + i01 * y1) + y1 * (i01 * y0 + i11 * y1)
        if m2 > gate:
            return None
        K = [(h0 * i00 + h1 * i01, h0 * i01 + h1 * i11) for h0, h1 in PHt]
        for i in range(4):
            x[i] += K[i][0] * y0 + K[i][1] * y1
        # P - K (P H^T)^T, symmetric
        self.P = [[Pi[j] - (k0 * PHt[j][0] + k1 * PHt[j][1]) for j in range(4)]
                  for Pi, (k0, k1) in zip(P, K)]
        return m2


class RxState:
    __slots__ = ("session", "msg", "t", "offset", "last_arrival", "msgs", "positions", "status",
                 "status_wall", "rate_n", "rate_t", "rate")

    def __init__(self):
        self.session = None
        self.msg = 0
        self.t = -math.inf
        self.offset = None
        self.last_arrival = None
        self.msgs = 0
        self.positions = 0
        self.status = None
        self.status_wall = None
        self.rate_n = 0
        self.rate_t = None
        self.rate = 0.0


COUNTERS = ("messages", "positions", "fused", "malformed", "unknown_receiver", "duplicate",
            "out_of_order", "late", "late_positions", "gated", "track_restarts", "sessions",
            "outside_footprint", "status_messages")


class Fusion:
    def __init__(self, site, gate=CHI2_2DOF_999, late_s=0.1, accel_mm_s2=3000.0, lost_s=1.0,
                 record=False):
        self.site = site
        self.gate = gate
        self.late_s = late_s
        self.q = accel_mm_s2 * accel_mm_s2
        self.lost_s = lost_s
        self.tracks = {}
        self.rx = {rid: RxState() for rid in site.receivers}
        self.c = dict.fromkeys(COUNTERS, 0)
        self.record = [] if record else None
        self._t_rx = None
        self.latency = collections.deque(maxlen=200000)
        d = site.default_sigma_mm ** 2
        self.default_R = ((d, 0.0), (0.0, d))

    # ---- messages -------------------------------------------------------------------------

    def handle_status(self, rid, payload, now):
        self.c["status_messages"] += 1
        try:
            st = loads_strict(payload)
            if not isinstance(st, dict) or not isinstance(st.get("state"), str):
                raise ValueError
        except (ValueError, RecursionError):
            self.c["malformed"] += 1
            return
        rs = self.rx.get(rid)
        if rs is None:
            self.c["unknown_receiver"] += 1
            return
        rs.status = st
        rs.status_wall = now

    def handle_positions(self, rid, payload, now):
        """One positions message (bytes) from topic receiver rid, arrived at now (service
        clock, s). Returns the number of positions fused."""
        self.c["messages"] += 1
        recv = self.site.receivers.get(rid)
        if recv is None:
            self.c["unknown_receiver"] += 1
            return 0
        try:
            m = loads_strict(payload)
            rec, ses, msg, t, pos = m["receiver"], m["session"], m["msg"], m["t"], m["positions"]
            if (rec != rid or not _i64(ses) or not _i64(msg) or not isinstance(pos, list)):
                raise ValueError
            t = _num(t)
        except (ValueError, KeyError, TypeError, RecursionError):
            self.c["malformed"] += 1
            return 0
        rs = self.rx[rid]
        if ses != rs.session:
            rs.session, rs.msg, rs.t, rs.offset = ses, msg - 1, -math.inf, None
            self.c["sessions"] += 1
        if msg == rs.msg:
            self.c["duplicate"] += 1
            return 0
        if msg < rs.msg or t <= rs.t:
            self.c["out_of_order"] += 1
            return 0
        # clock offset: lower envelope of arrival - t, drifting up by at most 1000 ppm
        off = now - t
        if rs.offset is None:
            rs.offset = off
        else:
            rs.offset = min(rs.offset + 1e-3 * (now - rs.last_arrival), off)
        rs.last_arrival = now
        if off - rs.offset > self.late_s:
            self.c["late"] += 1
            rs.msg, rs.t = msg, t
            return 0
        rs.msg, rs.t = msg, t
        rs.msgs += 1
        ts = t + rs.offset
        fused = 0
        for p in pos:
            if not isinstance(p, dict):
                self.c["malformed"] += 1
                continue
            st = p.get("status")
            if st != "ok" and st != "adc_saturated":
                continue
            try:
                a = p["agent"]
                xyz = (_num(p["x"]), _num(p["y"]), _num(p["z"]))
                if not _i64(a):
                    raise ValueError
                cov = p.get("cov")
                if cov is not None:
                    if not isinstance(cov, list) or len(cov) != 6:
                        raise ValueError
                    cov = [_num(v) for v in cov]
                span = p.get("span")
                span = 0.0 if span is None else _num(span)
                if not 0.0 <= span <= MAX_SPAN_S:
                    raise ValueError
            except (KeyError, ValueError, TypeError):
                self.c["malformed"] += 1
                continue
            self.c["positions"] += 1
            rs.positions += 1
            w = recv.to_world(xyz)
            if recv.footprint is not None and not in_polygon(recv.footprint, w[0], w[1]):
                self.c["outside_footprint"] += 1
                continue
            if cov is not None:
                xx, xy, yy = recv.cov_to_world_xy(cov)
                R = ((xx, xy), (xy, yy))
                if not (xx > 0 and yy > 0 and xx * yy - xy * xy > 0):
                    R = self.default_R
            else:
                R = self.default_R
            self._t_rx = t - 0.5 * span
            if self._update(a, ts - 0.5 * span, (w[0], w[1]), R, rid, ts):
                fused += 1
        wall = m.get("wall")
        if isinstance(wall, (int, float)) and not isinstance(wall, bool):
            self.latency.append(time.time() - wall)
        return fused

    def handle_batch(self, items):
        """[(receiver id, payload, arrival)] in arrival order -> positions fused."""
        return sum(self.handle_positions(rid, p, now) for rid, p, now in items)

    def _update(self, agent, ts, z, R, rid, ts_msg):
        """ts: the time the position stands for, ts_msg: its message's (service clock)."""
        tr = self.tracks.get(agent)
        if tr is None or ts - tr.ts > self.lost_s:
            if tr is not None:
                self.c["track_restarts"] += 1
            tr = self.tracks[agent] = Track(agent, ts, z, R)
            tr.rx_seen[rid] = ts
            self.c["fused"] += 1
            self._rec(ts, agent, rid, z, tr)
            return True
        if ts_msg - tr.ts < -self.late_s:
            self.c["late_positions"] += 1
            return False
        dt = ts - tr.ts
        if dt > 0:
            tr.predict(dt, self.q)
            d = 0.0
        else:
            d = dt
        if tr.update(z, R, d, self.gate) is None:
            self.c["gated"] += 1
            tr.gated_run += 1
            # a track that keeps missing its measurements is lost: start it again
            if tr.gated_run >= 20:
                self.c["track_restarts"] += 1
                tr = self.tracks[agent] = Track(agent, ts, z, R)
                tr.rx_seen[rid] = ts
                self._rec(ts, agent, rid, z, tr)
                return True
            return False
        tr.gated_run = 0
        tr.n += 1
        tr.rx_seen[rid] = ts
        self.c["fused"] += 1
        if tr.ts - tr.last_trail >= 0.05:
            tr.trail.append((tr.ts, tr.x[0], tr.x[1]))
            tr.last_trail = tr.ts
        self._rec(ts, agent, rid, z, tr)
        return True

    def _rec(self, ts, agent, rid, z, tr):
        if self.record is not None:
            # (service time, agent, receiver, its t, measurement x y, track time, track x y)
            self.record.append((ts, agent, rid, self._t_rx, z[0], z[1], tr.ts, tr.x[0], tr.x[1]))

    # ---- views ----------------------------------------------------------------------------

    def tracks_message(self, now, tracks=None):
        """psdrx/site/tracks payload (dict): every track's state and who sees it."""
        out = []
        for a, tr in sorted((self.tracks if tracks is None else tracks).items()):
            out.append({"agent": a, "t": tr.ts, "x": tr.x[0], "y": tr.x[1], "vx": tr.x[2],
                        "vy": tr.x[3], "sx": math.sqrt(max(tr.P[0][0], 0.0)),
                        "sy": math.sqrt(max(tr.P[1][1], 0.0)), "updates": tr.n,
                        "receivers": sorted(r for r, t in tr.rx_seen.items() if tr.ts - t < 0.2),
                        "stale": now - tr.ts > self.lost_s})
        return {"wall": time.time(), "tracks": out}

    def snapshot(self, now):
        """State for the live view: tracks with trails, receivers with status and rates."""
        rx = []
        for rid, r in self.site.receivers.items():
            rs = self.rx[rid]
            if rs.rate_t is None:
                rs.rate_t, rs.rate_n = now, rs.msgs
            elif now - rs.rate_t >= 0.5:
                rs.rate = (rs.msgs - rs.rate_n) / (now - rs.rate_t)
                rs.rate_t, rs.rate_n = now, rs.msgs
            state = rs.status.get("state") if rs.status else "unknown"
            if state == "online" and rs.last_arrival is not None and now - rs.last_arrival > 2.0:
                state = "silent"
            rx.append({"id": rid, "state": state, "rate": round(rs.rate, 1), "msgs": rs.msgs,
                       "positions": rs.positions,
                       "counters": (rs.status or {}).get("counters"),
                       "footprint": r.footprint, "t": r.tt})
        trs = self.tracks
        tm = self.tracks_message(now, trs)
        for d in tm["tracks"]:
            d["trail"] = [[round(x, 1), round(y, 1)] for _, x, y in trs[d["agent"]].trail]
        lat = sorted(list(self.latency)[-5000:])
        return {"site": self.site.name, "floor_mm": self.site.floor_mm, "receivers": rx,
                "tracks": tm["tracks"], "counters": dict(self.c),
                "latency_ms": {"p50": 1e3 * lat[len(lat) // 2] if lat else None,
                               "p99": 1e3 * lat[int(0.99 * (len(lat) - 1))] if lat else None}}
