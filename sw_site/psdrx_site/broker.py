"""A Mosquitto broker on 127.0.0.1 for the site test, demo and benchmark: its own config,
password file (mosquitto_passwd) and `allow_anonymous false`, on a free port chosen by the OS,
optionally TLS only (certificates from `make_certs`); start, stop and restart on the same port
(the broker-restart fault); Subscriber, a client that keeps every message it receives."""

import json
import os
import shutil
import socket
import subprocess
import tempfile
import threading
import time

MOSQUITTO = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
MOSQUITTO_PASSWD = shutil.which("mosquitto_passwd") or "/usr/bin/mosquitto_passwd"


def free_port():
    """A TCP port on 127.0.0.1 the OS just handed out (bound to port 0, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _openssl(*args, cwd):
    r = subprocess.run(["openssl", *args], cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"openssl {args[0]}: {r.stderr.strip()[-500:]}")


def make_certs(d, name="ca"):
    """A fresh CA (<name>.pem, <name>.key) and a server certificate it signs for 127.0.0.1 and
    localhost (<name>-server.pem, <name>-server.key), EC P-256, valid 2 days, in directory d.
    Returns {"cafile", "certfile", "keyfile"}."""
    os.makedirs(d, exist_ok=True)
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    _openssl("req", "-x509", *ec, "-keyout", f"{name}.key", "-out", f"{name}.pem", "-days", "2",
             "-subj", f"/CN=psdrx test CA {name}", "-addext", "basicConstraints=critical,CA:TRUE",
             "-addext", "keyUsage=critical,keyCertSign,cRLSign", cwd=d)
    _openssl("req", *ec, "-keyout", f"{name}-server.key", "-out", f"{name}-server.csr",
             "-subj", "/CN=127.0.0.1", cwd=d)
    with open(os.path.join(d, f"{name}-server.ext"), "w") as f:
        f.write("subjectAltName=IP:127.0.0.1,DNS:localhost\nbasicConstraints=CA:FALSE\n"
                "keyUsage=critical,digitalSignature\nextendedKeyUsage=serverAuth\n")
    _openssl("x509", "-req", "-in", f"{name}-server.csr", "-CA", f"{name}.pem", "-CAkey",
             f"{name}.key", "-set_serial", "2", "-days", "2", "-extfile", f"{name}-server.ext",
             "-out", f"{name}-server.pem", cwd=d)
    return {"cafile": os.path.join(d, f"{name}.pem"),
            "certfile": os.path.join(d, f"{name}-server.pem"),
            "keyfile": os.path.join(d, f"{name}-server.key")}


class Broker:
    """mosquitto -c <dir>/mosquitto.conf: users {name: password}, listener 127.0.0.1:port;
    with tls={"cafile", "certfile", "keyfile"} (make_certs) the listener speaks TLS only."""

    def __init__(self, users, port=None, workdir=None, tls=None):
        if not os.path.exists(MOSQUITTO):
            raise RuntimeError("mosquitto not installed (Debian package mosquitto; make setup)")
        self.dir = workdir or tempfile.mkdtemp(prefix="psdrx-broker-")
        os.makedirs(self.dir, exist_ok=True)
        self.port = port or free_port()
        self.users = dict(users)
        self.tls = tls
        self.proc = None
        pw = os.path.join(self.dir, "passwd")
        open(pw, "w").close()
        os.chmod(pw, 0o600)
        for u, p in self.users.items():
            subprocess.run([MOSQUITTO_PASSWD, "-b", pw, u, p], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.conf = os.path.join(self.dir, "mosquitto.conf")
        with open(self.conf, "w") as f:
            f.write(f"listener {self.port} 127.0.0.1\n"
                    "allow_anonymous false\n"
                    f"password_file {pw}\n"
                    + (f"cafile {tls['cafile']}\ncertfile {tls['certfile']}\n"
                       f"keyfile {tls['keyfile']}\n" if tls else "") +
                    # a set is worth most when it arrives at once: no Nagle delay towards
                    # the subscribers (Mosquitto >= 2.0)
                    "set_tcp_nodelay true\n"
                    "persistence false\n"
                    "max_queued_messages 10000\n"
                    "log_dest stderr\n"
                    "log_type error\nlog_type warning\n"
                    # as root, mosquitto drops to the user "mosquitto", who cannot read the
                    # password file in this private directory: stay the user that started it
                    + ("user root\n" if os.geteuid() == 0 else ""))
        self.log = os.path.join(self.dir, "mosquitto.log")

    def url(self, user, password=None):
        scheme = "mqtts" if self.tls else "mqtt"
        pw = self.users[user] if password is None else password
        return f"{scheme}://{user}:{pw}@127.0.0.1:{self.port}/"

    def start(self, timeout=5.0):
        logf = open(self.log, "a")
        self.proc = subprocess.Popen([MOSQUITTO, "-c", self.conf], stdout=logf, stderr=logf)
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if self.proc.poll() is not None:
                raise RuntimeError(f"mosquitto exited {self.proc.returncode}: "
                                   + open(self.log).read()[-2000:])
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    return self
            except OSError:
                time.sleep(0.02)
        raise RuntimeError(f"mosquitto did not listen on 127.0.0.1:{self.port}")

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc = None

    def restart(self, down_s=1.0):
        self.stop()
        time.sleep(down_s)
        # the port may linger in TIME_WAIT for the listener only briefly (SO_REUSEADDR)
        for _ in range(50):
            try:
                return self.start()
            except RuntimeError:
                time.sleep(0.1)
        return self.start()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


class Subscriber:
    """A client of `broker` (a Broker) as `user` subscribed to `topic` (QoS 1) that keeps every
    message (topic, payload, retain); over TLS with the CA file `cafile` when given. Waits up
    to 10 s for the connection."""

    def __init__(self, broker, topic="psdrx/#", user="viewer", cafile=None):
        import paho.mqtt.client as mqtt

        self.msgs, self.lock = [], threading.Lock()
        self.c = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2)
        self.c.username_pw_set(user, broker.users[user])
        if cafile:
            self.c.tls_set(ca_certs=cafile)
        self.c.on_message = self._on
        self.c.on_connect = lambda c, *a: c.subscribe(topic, 1)
        self.c.reconnect_delay_set(0.1, 0.5)
        self.c.connect("127.0.0.1", broker.port)
        self.c.loop_start()
        t0 = time.monotonic()
        while not self.c.is_connected() and time.monotonic() - t0 < 10:
            time.sleep(0.01)

    def _on(self, c, u, m):
        with self.lock:
            self.msgs.append((m.topic, m.payload, m.retain))

    def of(self, suffix):
        """(decoded payload, retain) of every message on a topic ending in `suffix`."""
        with self.lock:
            return [(json.loads(p), r) for t, p, r in self.msgs if t.endswith(suffix)]

    def payloads(self, suffix):
        """The decoded payloads of every message on a topic ending in `suffix`."""
        return [m for m, _ in self.of(suffix)]

    def close(self):
        self.c.disconnect()
        self.c.loop_stop()
