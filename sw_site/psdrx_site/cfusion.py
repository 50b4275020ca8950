"""The fusion's hot path compiled (sw_site/native/fusion_core.c, loaded with ctypes): the same
Fusion interface as the Python reference psdrx_site.fusion, bit-identical tracks and counters
(sw_site/tests/test_fusion.py compares both on a recorded stream), about 30 times less CPU
per message (the `fusion alone` line of `make bench-site`).

Why C through ctypes: a positions message costs the reference ~200 us of Python (JSON parse,
four world transforms, four 4-state Kalman updates), mostly interpreter overhead on scalars
that numpy cannot vectorise across a message's sequential updates; the C path parses with
yyjson (already the application's JSON library) and needs no new dependency beyond the
system C compiler. Messages are handed over in batches (`handle_batch`), so one foreign call
(which releases the GIL: the MQTT network thread keeps reading meanwhile) serves many.

The library is built into build/native/ by psdrx.ccompile (``make site-native``, or on first
use); its name carries a hash of the sources and flags. PSDRX_SITE_FUSION=python selects the reference.
"""

import ctypes
import itertools
import math
import os
from array import array
from pathlib import Path

from psdrx import ccompile

from .fusion import COUNTERS, Fusion, RxState, loads_strict, CHI2_2DOF_999

HERE = Path(__file__).resolve().parent
TOP = HERE.parents[1]
SOURCE = TOP / "sw_site" / "native" / "fusion_core.c"
# -ffp-contract=off: no fused multiply-adds, each product and sum rounded as in Python
CFLAGS = ("-O2", "-std=c11", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra")
NativeError = ccompile.CompileError
_lib = None


def yyjson_dir():
    return ccompile.build_root(TOP) / "third_party" / "yyjson" / "src"


def build(verbose=False):
    """Compile the library if the one for the current sources is missing; its path."""
    y = yyjson_dir()
    if not (y / "yyjson.c").exists():
        raise NativeError(f"{y}/yyjson.c missing (the pinned yyjson source: scripts/setup.sh c)")
    return ccompile.shared_library(ccompile.build_root(TOP) / "native", "psdrx_fusion",
                                   [SOURCE, y / "yyjson.c"], (*CFLAGS, f"-I{y}"),
                                   link=("-lmosquitto", "-lpthread", "-lm"), verbose=verbose)


class TrackView(ctypes.Structure):
    _fields_ = [("agent", ctypes.c_int64), ("n", ctypes.c_int64), ("gated_run", ctypes.c_int64),
                ("x", ctypes.c_double * 4), ("P", ctypes.c_double * 16), ("ts", ctypes.c_double),
                ("born", ctypes.c_double), ("last_trail", ctypes.c_double)]


class RxView(ctypes.Structure):
    _fields_ = [("has_session", ctypes.c_int64), ("session", ctypes.c_int64),
                ("msg", ctypes.c_int64), ("msgs", ctypes.c_int64), ("positions", ctypes.c_int64),
                ("t", ctypes.c_double), ("offset", ctypes.c_double),
                ("last_arrival", ctypes.c_double)]


def lib():
    global _lib
    if _lib is None:
        L = ctypes.CDLL(str(build()))
        P, D, I, I64, SZ = (ctypes.c_void_p, ctypes.c_double, ctypes.c_int, ctypes.c_int64,
                            ctypes.c_size_t)
        L.fc_new.restype = P
        L.fc_new.argtypes = [I, P, P, D, D, D, D, D]
        L.fc_free.argtypes = [P]
        L.fc_set_footprint.restype = I
        L.fc_set_footprint.argtypes = [P, I, I, P]
        L.fc_handle.restype = I
        L.fc_handle.argtypes = [P, I, ctypes.c_char_p, SZ, D]
        L.fc_handle_batch.restype = I64
        L.fc_handle_batch.argtypes = [P, I, P, ctypes.c_char_p, P, P, P]
        L.fc_counters.argtypes = [P, P]
        L.fc_ncounters.restype = I
        L.fc_ntracks.restype = SZ
        L.fc_ntracks.argtypes = [P]
        L.fc_tracks.restype = SZ
        L.fc_tracks.argtypes = [P, P, SZ]
        L.fc_trail.restype = I
        L.fc_trail.argtypes = [P, I64, P, I]
        L.fc_rx_seen.restype = I
        L.fc_rx_seen.argtypes = [P, I64, P]
        L.fc_rx.argtypes = [P, I, P]
        L.fc_latency.restype = SZ
        L.fc_latency.argtypes = [P, P, P, SZ]
        L.fc_mqtt_start.restype = I
        L.fc_mqtt_start.argtypes = [P, ctypes.c_char_p, I, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, SZ]
        L.fc_mqtt_stop.argtypes = [P]
        L.fc_mqtt_state.argtypes = [P, P]
        if L.fc_ncounters() != len(COUNTERS):
            raise NativeError("fusion library and psdrx_site.fusion disagree on the counters")
        _lib = L
    return _lib


class _Track:
    """A track's state read from the library (the attributes the views use)."""
    __slots__ = ("agent", "x", "P", "ts", "n", "gated_run", "born", "last_trail", "trail",
                 "rx_seen")


def _addr(a):
    return a.buffer_info()[0]


class CFusion(Fusion):
    """Fusion with the per-message work in C; views (tracks_message, snapshot) as the reference."""

    compiled = True

    def __init__(self, site, gate=CHI2_2DOF_999, late_s=0.1, accel_mm_s2=3000.0, lost_s=1.0,
                 record=False):
        if record:
            raise ValueError("track recording is the reference's (psdrx_site.fusion.Fusion)")
        self.L = lib()
        self.site = site
        self.gate, self.late_s, self.lost_s = gate, late_s, lost_s
        self.q = accel_mm_s2 * accel_mm_s2
        self.record = None
        self.rids = list(site.receivers)
        self.index = {rid: i for i, rid in enumerate(self.rids)}
        n = len(self.rids)
        poses = array("d")
        for rid in self.rids:
            r = site.receivers[rid]
            poses.extend(v for row in r.r for v in row)
            poses.extend(r.tt)
        self._ids = [rid.encode() for rid in self.rids]
        ids = (ctypes.c_char_p * max(n, 1))(*self._ids)
        self._f = self.L.fc_new(n, _addr(poses), ctypes.addressof(ids), gate, late_s,
                                accel_mm_s2, lost_s, site.default_sigma_mm)
        if not self._f:
            raise NativeError("fc_new: out of memory or a receiver id longer than 64")
        for i, rid in enumerate(self.rids):
            fp = site.receivers[rid].footprint
            if fp is not None:
                xy = array("d", (float(v) for p in fp for v in p))
                if self.L.fc_set_footprint(self._f, i, len(fp), _addr(xy)) != 0:
                    raise NativeError(f"fc_set_footprint: receiver {rid}: out of memory")
        self.rx = {rid: RxState() for rid in site.receivers}
        self._pyc = dict.fromkeys(COUNTERS, 0)   # status messages are counted here
        self._cnt = (ctypes.c_int64 * len(COUNTERS))()

    def __del__(self):
        f, self._f = getattr(self, "_f", None), None
        if f:
            self.L.fc_free(f)

    # ---- the library's own subscriber -----------------------------------------------------

    def mqtt_start(self, host, port, user=None, password=None, cafile=None, client_id="psdrx-site"):
        """Subscribe to psdrx/+/positions in the library (libmosquitto's thread fuses each
        message on arrival: no Python per message). RuntimeError with the reason on failure."""
        err = ctypes.create_string_buffer(512)
        enc = lambda v: v.encode() if v is not None else None
        if self.L.fc_mqtt_start(self._f, host.encode(), port, enc(user), enc(password),
                                enc(cafile), client_id.encode(), err, len(err)) != 0:
            raise RuntimeError(err.value.decode())

    def mqtt_stop(self):
        self.L.fc_mqtt_stop(self._f)

    def mqtt_state(self):
        """(CONNACK code of the last connect or None, connects, messages received,
        subscriptions acknowledged)"""
        v = (ctypes.c_int64 * 4)()
        self.L.fc_mqtt_state(self._f, v)
        return (None if v[0] < 0 else v[0]), v[1], v[2], v[3]

    # ---- messages -------------------------------------------------------------------------

    @property
    def c(self):
        self.L.fc_counters(self._f, self._cnt)
        return {k: self._cnt[i] + self._pyc[k] for i, k in enumerate(COUNTERS)}

    def handle_positions(self, rid, payload, now):
        n = self.L.fc_handle(self._f, self.index.get(rid, -1), payload, len(payload), now)
        if n < 0:
            raise MemoryError("fusion library: out of memory for a new track")
        return n

    def handle_batch(self, items):
        """[(receiver id, payload bytes, arrival)] in arrival order -> positions fused."""
        if not items:
            return 0
        idx = self.index
        rx = array("i", [idx.get(r, -1) for r, _, _ in items])
        payloads = [p for _, p, _ in items]
        off = array("q", [0])
        off.extend(itertools.accumulate(map(len, payloads)))
        now = array("d", [t for _, _, t in items])
        n = self.L.fc_handle_batch(self._f, len(items), _addr(rx), b"".join(payloads),
                                   _addr(off), _addr(now), None)
        if n < 0:
            raise MemoryError("fusion library: out of memory for a new track")
        return n

    def handle_status(self, rid, payload, now):
        self._pyc["status_messages"] += 1
        try:
            st = loads_strict(payload)
            if not isinstance(st, dict) or not isinstance(st.get("state"), str):
                raise ValueError
        except (ValueError, RecursionError):
            self._pyc["malformed"] += 1
            return
        rs = self.rx.get(rid)
        if rs is None:
            self._pyc["unknown_receiver"] += 1
            return
        rs.status = st
        rs.status_wall = now

    # ---- state read back ------------------------------------------------------------------

    @property
    def tracks(self):
        L, f = self.L, self._f
        n = L.fc_ntracks(f)
        views = (TrackView * max(n, 1))()
        n = L.fc_tracks(f, views, n)
        trail = (ctypes.c_double * (3 * 600))()
        seen = (ctypes.c_double * max(len(self.rids), 1))()
        out = {}
        for v in views[:n]:
            t = _Track()
            t.agent, t.n, t.gated_run = v.agent, v.n, v.gated_run
            t.x = list(v.x)
            t.P = [list(v.P[4 * i:4 * i + 4]) for i in range(4)]
            t.ts, t.born, t.last_trail = v.ts, v.born, v.last_trail
            k = L.fc_trail(f, v.agent, trail, 600)
            t.trail = [tuple(trail[3 * i:3 * i + 3]) for i in range(k)]
            L.fc_rx_seen(f, v.agent, seen)
            t.rx_seen = {rid: seen[i] for i, rid in enumerate(self.rids) if not math.isnan(seen[i])}
            out[v.agent] = t
        return out

    def rx_state(self):
        """Per receiver the ordering state of the library: {rid: (session, msg, t, offset)}."""
        v = RxView()
        out = {}
        for i, rid in enumerate(self.rids):
            self.L.fc_rx(self._f, i, ctypes.byref(v))
            out[rid] = (v.session if v.has_session else None, v.msg, v.t,
                        None if math.isnan(v.offset) else v.offset)
        return out

    def _sync_rx(self):
        v = RxView()
        for i, rid in enumerate(self.rids):
            self.L.fc_rx(self._f, i, ctypes.byref(v))
            rs = self.rx[rid]
            rs.msgs, rs.positions = v.msgs, v.positions
            rs.last_arrival = None if math.isnan(v.last_arrival) else v.last_arrival

    def latencies(self, max_n=200000):
        """[(arrival, latency s)] of the last max_n messages that carried `wall`."""
        a = (ctypes.c_double * max_n)()
        d = (ctypes.c_double * max_n)()
        n = self.L.fc_latency(self._f, a, d, max_n)
        return list(zip(a[:n], d[:n]))

    @property
    def latency(self):
        return [d for _, d in self.latencies(5000)]

    def snapshot(self, now):
        self._sync_rx()
        return super().snapshot(now)


def make_fusion(site, record=False, **opts):
    """The compiled fusion unless track recording is asked for (the reference records) or
    PSDRX_SITE_FUSION=python."""
    if record or os.environ.get("PSDRX_SITE_FUSION", "c") == "python":
        return Fusion(site, record=record, **opts)
    return CFusion(site, **opts)
