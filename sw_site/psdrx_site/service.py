"""psdrx-site serve: subscribe to every receiver of site.json on the broker, fuse, publish
psdrx/site/tracks, and serve the live view (HTTP: / the page, /state a JSON snapshot, /events
Server-Sent Events of the same snapshot, /site.json).

Threads: with the compiled fusion (psdrx_site.cfusion) the positions are subscribed by the
library itself: libmosquitto's network thread fuses each message as it arrives, no Python on
the way. Otherwise (the Python reference, `--record-messages`, or TLS with the OS trust store)
paho-mqtt's network thread only queues each positions message (receiver, bytes, arrival) and
the fusion thread takes the queue every millisecond and fuses it as one batch under the
fusion lock. paho-mqtt carries the status messages (applied under the same lock), the tracks
and the service's own status. The HTTP server (stdlib ThreadingHTTPServer) and the tracks publisher read
snapshots under the lock.

Broker errors: a broker that is down or restarts is retried (1 .. 30 s back-off). A broker
that cannot be trusted (TLS: certificate not signed by --cafile, wrong host name) or that
refuses the service's credentials before it ever accepted them is a configuration error: it is
named in `error` (and on stderr) and `serve` ends with exit 6 rather than retrying forever.
"""

import collections
import json
import os
import ssl
import sys
import threading
import time
import urllib.parse
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import paho.mqtt.client as mqtt

from .cfusion import make_fusion

WEB = os.path.join(os.path.dirname(__file__), "web")


def parse_url(url):
    """mqtt://[user[:pass]@]host[:port][/] -> (host, port, user, password)."""
    u = urllib.parse.urlsplit(url)
    if u.scheme not in ("mqtt", "mqtts") or not u.hostname:
        raise ValueError(f"broker URL \"{url}\": needs mqtt://[user[:pass]@]host[:port]/")
    if u.path not in ("", "/"):
        raise ValueError(f"broker URL \"{url}\": nothing may follow host:port but \"/\"")
    port = u.port or (8883 if u.scheme == "mqtts" else 1883)
    user = urllib.parse.unquote(u.username) if u.username else None
    pw = urllib.parse.unquote(u.password) if u.password else None
    return u.hostname, port, user, pw, u.scheme == "mqtts"


class Service:
    def __init__(self, site, broker_url, http=("127.0.0.1", 0), tracks_hz=20.0,
                 sse_hz=10.0, record_messages=None, cafile=None, fusion_opts=None,
                 record_tracks=None):
        self.site = site
        self.record_tracks = record_tracks
        self.fusion = make_fusion(site, record=bool(record_tracks), **(fusion_opts or {}))
        self.lock = threading.Lock()
        self.inbox = collections.deque()           # (receiver, payload, arrival), in order
        self.batch_s = 0.001
        host, port, user, pw, tls = parse_url(broker_url)
        # the compiled fusion subscribes to the positions itself (no Python per message),
        # unless every message is to be recorded here or TLS is to use the OS trust store
        self.c_sub = (getattr(self.fusion, "compiled", False) and not record_messages
                      and (not tls or cafile is not None))
        self.c_sub_args = (host, port, user, pw, cafile if tls else None)
        self.c_ready = False                     # the library's subscription acknowledged
        self.tracks_hz = tracks_hz
        self.sse_period = 1.0 / sse_hz
        self.stop_ev = threading.Event()
        self.rec = open(record_messages, "a") if record_messages else None
        host, port, user, pw, tls = parse_url(broker_url)
        self.mq = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=f"psdrx-site-{os.getpid()}")
        if user:
            self.mq.username_pw_set(user, pw)
        if tls:
            self.mq.tls_set(ca_certs=cafile)
        self.mq.reconnect_delay_set(1, 30)
        self.mq.on_connect = self._on_connect
        self.mq.on_message = self._on_message
        self.mq.will_set("psdrx/site/status", json.dumps({"state": "offline"}), qos=1, retain=True)
        self.broker = (host, port)
        self.tls = tls
        self.connects = 0
        self.error = None                        # a fatal broker error (see the docstring)
        self.failed = threading.Event()
        self.httpd = ThreadingHTTPServer(http, self._handler())
        self.httpd.daemon_threads = True
        self.http_port = self.httpd.server_address[1]

    # ---- MQTT -----------------------------------------------------------------------------

    def _fail(self, msg):
        self.error = msg
        print(f"psdrx-site serve: {msg}", file=sys.stderr, flush=True)
        self.failed.set()

    def _on_connect(self, client, userdata, flags, rc, props=None):
        if rc != 0:
            where = f"broker {self.broker[0]}:{self.broker[1]}"
            if self.connects == 0:
                # never accepted: the credentials are wrong, retrying will not help
                self._fail(f"{where} refused the connection: {rc}")
                client.disconnect()
            else:
                print(f"psdrx-site serve: {where} refused the connection: {rc} (retrying)",
                      file=sys.stderr, flush=True)
            return
        self.connects += 1
        # QoS 0 for positions (a late set is useless), QoS 1 for the retained status
        client.subscribe(([] if self.c_sub else [("psdrx/+/positions", 0)])
                         + [("psdrx/+/status", 1)])
        # "online" once the positions are subscribed (by the library: see start)
        if not self.c_sub or self.c_ready:
            client.publish("psdrx/site/status", json.dumps({"state": "online"}), qos=1,
                           retain=True)

    def _on_message(self, client, userdata, msg):
        now = time.monotonic()
        parts = msg.topic.split("/")
        if len(parts) != 3 or parts[1] == "site":
            return
        if parts[2] == "positions":
            self.inbox.append((parts[1], msg.payload, now))
            if self.rec is not None:
                self.rec.write(json.dumps({"arrival": now, "topic": msg.topic,
                                           "payload": msg.payload.decode("utf-8", "replace")})
                               + "\n")
        elif parts[2] == "status":
            with self.lock:
                self.fusion.handle_status(parts[1], msg.payload, now)

    def drain(self):
        """Fuse what the network thread queued (one batch); the number of messages."""
        q = self.inbox
        n = len(q)
        if n:
            items = [q.popleft() for _ in range(n)]
            with self.lock:
                self.fusion.handle_batch(items)
        return n

    def _fuse_loop(self):
        while not self.stop_ev.is_set():
            if not self.drain():
                time.sleep(self.batch_s)
        self.drain()

    def _publish_tracks(self):
        period = 1.0 / self.tracks_hz
        while not self.stop_ev.wait(period):
            with self.lock:
                m = self.fusion.tracks_message(time.monotonic())
            self.mq.publish("psdrx/site/tracks", json.dumps(m), qos=0)

    def snapshot(self):
        with self.lock:
            s = self.fusion.snapshot(time.monotonic())
        s["broker_connects"] = self.connects
        s["broker_error"] = self.error
        return s

    # ---- HTTP -----------------------------------------------------------------------------

    def _handler(self):
        svc = self

        class H(BaseHTTPRequestHandler):
            def log_message(self, *a):
                pass

            def _send(self, code, ctype, body):
                self.send_response(code)
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def do_GET(self):
                path = urllib.parse.urlsplit(self.path).path
                if path in ("/", "/index.html"):
                    with open(os.path.join(WEB, "index.html"), "rb") as f:
                        self._send(200, "text/html; charset=utf-8", f.read())
                elif path == "/state":
                    self._send(200, "application/json", json.dumps(svc.snapshot()).encode())
                elif path == "/site.json":
                    self._send(200, "application/json", json.dumps(svc.site.to_json()).encode())
                elif path == "/events":
                    self.send_response(200)
                    self.send_header("Content-Type", "text/event-stream")
                    self.send_header("Cache-Control", "no-store")
                    self.end_headers()
                    try:
                        while not svc.stop_ev.is_set():
                            data = json.dumps(svc.snapshot())
                            self.wfile.write(f"data: {data}\n\n".encode())
                            self.wfile.flush()
                            time.sleep(svc.sse_period)
                    except (BrokenPipeError, ConnectionResetError):
                        pass
                else:
                    self._send(404, "text/plain", b"not found\n")

        return H

    # ---- lifecycle ------------------------------------------------------------------------

    def start(self):
        # the first attempt in this thread, so that its TLS error can be named; a broker that
        # is not up yet is retried by the network thread
        try:
            self.mq.connect(*self.broker, keepalive=10)
        except ssl.SSLCertVerificationError as e:
            self._fail(f"TLS with broker {self.broker[0]}:{self.broker[1]}: certificate verify "
                       f"failed ({e.verify_message}): is --cafile the CA that signed the "
                       f"broker's certificate, and the URL's host the one it names?")
        except ssl.SSLError as e:
            self._fail(f"TLS with broker {self.broker[0]}:{self.broker[1]} failed: {e.reason or e}")
        except OSError:
            self.mq.connect_async(*self.broker, keepalive=10)
        if not self.failed.is_set():
            self.mq.loop_start()
            if self.c_sub:
                self.fusion.mqtt_start(*self.c_sub_args,
                                       client_id=f"psdrx-site-fusion-{os.getpid()}")
                t0 = time.monotonic()
                while (self.fusion.mqtt_state()[3] == 0 and time.monotonic() - t0 < 10
                       and not self.failed.is_set()):
                    time.sleep(0.01)
                self.c_ready = True
                if self.mq.is_connected():
                    self.mq.publish("psdrx/site/status", json.dumps({"state": "online"}), qos=1,
                                    retain=True)
        self.threads = [threading.Thread(target=self.httpd.serve_forever, daemon=True),
                        threading.Thread(target=self._publish_tracks, daemon=True),
                        threading.Thread(target=self._fuse_loop, daemon=True)]
        for t in self.threads:
            t.start()
        return self

    def stop(self):
        self.stop_ev.set()
        for t in getattr(self, "threads", [])[2:]:
            t.join(timeout=10)                   # the fusion thread's last batch
        if self.fusion.record is not None and self.record_tracks:
            with self.lock, open(self.record_tracks, "w") as f:
                for r in self.fusion.record:
                    f.write(json.dumps(r) + "\n")
        if self.mq.is_connected():
            self.mq.publish("psdrx/site/status", json.dumps({"state": "offline"}), qos=1,
                            retain=True)
        self.mq.disconnect()
        self.mq.loop_stop()
        if self.c_sub:
            self.fusion.mqtt_stop()
        self.httpd.shutdown()
        self.httpd.server_close()
        if self.rec:
            self.rec.close()
