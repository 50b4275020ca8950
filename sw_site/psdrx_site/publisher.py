"""Receiver-side publishers written in Python, in the exact message schema of `psdrx run --mqtt`
(docs/site.md), for the site test, the benchmark and the demo:

* `replay`: publish recorded result sets [(t, [position dicts])] in real time (the demo's
  receivers: sets computed by the RTL co-simulation or the bit-exact model chain);
* `synthetic_sets`: sets of agents moving on world paths, seen by a receiver whose footprint
  contains them, with Gaussian noise (the test and the benchmark).
"""

import json
import math
import os
import random
import socket
import time

import paho.mqtt.client as mqtt

from .service import parse_url
from .site import in_polygon


def connect(url, client_id, cafile=None):
    host, port, user, pw, tls = parse_url(url)
    c = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=client_id)
    if user:
        c.username_pw_set(user, pw)
    if tls:
        c.tls_set(ca_certs=cafile)
    c.max_queued_messages_set(0)
    c.max_inflight_messages_set(1000)
    c.reconnect_delay_set(1, 30)
    c.connect_async(host, port, keepalive=10)
    c.loop_start()
    t0 = time.monotonic()
    while not c.is_connected() and time.monotonic() - t0 < 10:
        time.sleep(0.01)
    return c


def to_receiver(recv, xw, yw, zw=0.0):
    d = (xw - recv.tt[0], yw - recv.tt[1], zw - recv.tt[2])
    r = recv.r
    return tuple(r[0][i] * d[0] + r[1][i] * d[1] + r[2][i] * d[2] for i in range(3))


def position_entry(t, agent, p, sigma):
    return {"t": t, "agent": agent, "x": p[0], "y": p[1], "z": p[2],
            "status": "ok", "cov": [sigma * sigma, 0.0, 0.0, sigma * sigma, 0.0, 0.0]}


def synthetic_sets(recv, paths, t, sigma, rng):
    """One set of receiver recv at time t: every agent whose world path is inside its
    footprint, with noise sigma (mm) in the receiver's x and y."""
    out = []
    for a, f in paths.items():
        xw, yw = f(t)
        if recv.footprint is not None and not in_polygon(recv.footprint, xw, yw):
            continue
        p = to_receiver(recv, xw, yw)
        p = (p[0] + rng.gauss(0, sigma), p[1] + rng.gauss(0, sigma), p[2])
        out.append(position_entry(t, a, p, sigma))
    return out


class Publisher:
    """One receiver's session on the broker: positions and retained status, last will."""

    def __init__(self, url, rid, session=None, cafile=None):
        self.rid = rid
        self.session = session if session is not None else random.randrange(1 << 31)
        self.msg = 0
        self.c = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=f"pub-{rid}-{os.getpid()}")
        host, port, user, pw, tls = parse_url(url)
        if user:
            self.c.username_pw_set(user, pw)
        if tls:
            self.c.tls_set(ca_certs=cafile)
        self.c.will_set(f"psdrx/{rid}/status",
                        json.dumps({"receiver": rid, "state": "offline", "session": self.session}),
                        qos=1, retain=True)
        self.c.reconnect_delay_set(1, 5)
        self.c.max_inflight_messages_set(1000)
        self.sent = self.dropped = 0              # before the connect: on_connect reads them
        self.c.on_connect = lambda *a: self.status()
        self.c.connect_async(host, port, keepalive=10)
        self.c.loop_start()
        t0 = time.monotonic()
        while not self.c.is_connected() and time.monotonic() - t0 < 10:
            time.sleep(0.01)

    def status(self, state="online"):
        self.c.publish(f"psdrx/{self.rid}/status",
                       json.dumps({"receiver": self.rid, "state": state, "session": self.session,
                                   "counters": {"mqtt_sets_published": self.sent,
                                                "mqtt_sets_dropped": self.dropped}}),
                       qos=1, retain=True)

    def payload(self, t, positions):
        self.msg += 1
        return json.dumps({"receiver": self.rid, "session": self.session, "msg": self.msg,
                           "t": t, "wall": time.time(), "positions": positions})

    def send_raw(self, body):
        if not self.c.is_connected():
            self.dropped += 1
            return False
        self.c.publish(f"psdrx/{self.rid}/positions", body, qos=0)
        self.sent += 1
        return True

    def send(self, t, positions):
        return self.send_raw(self.payload(t, positions))

    def close(self, clean=True):
        """clean: status offline and DISCONNECT; else the connection just drops (a crash or a
        cable pulled: the broker publishes the last will)."""
        if clean:
            self.status("offline")
            time.sleep(0.05)
            self.c.disconnect()
            self.c.loop_stop()
            return
        self.c.loop_stop()
        s = self.c.socket()
        if s is not None:
            s.shutdown(socket.SHUT_RDWR)
            s.close()


def replay(pub, sets, t0_wall=None, speed=1.0, stop=None):
    """Publish sets [(t, positions)] at their times (t relative to the first) in real time."""
    if not sets:
        return
    t0_wall = time.monotonic() if t0_wall is None else t0_wall
    ts0 = sets[0][0]
    for t, pos in sets:
        due = t0_wall + (t - ts0) / speed
        d = due - time.monotonic()
        if d > 0:
            time.sleep(d)
        if stop is not None and stop(t):
            continue
        pub.send(t, pos)
