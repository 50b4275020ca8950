"""TLS end to end through a real Mosquitto broker with a TLS-only listener (a CA and a server
certificate made here with openssl, password file, no anonymous clients):

* `psdrx run --mqtt mqtts://... --mqtt-cafile CA` (host build, and the ARM build under qemu-arm
  when PSDRX_ARM_MQTT names it) publishes every set; `psdrx-site serve --cafile CA` fuses them
  and publishes tracks, all over TLS;
* a CA that did not sign the broker's certificate, a wrong password, a plain-TCP client on the
  TLS port: a message naming the problem and a defined outcome within a bound time (the run
  measures every set, drops them all and exits 0; the service exits 6).
"""

import json
import os
import re
import ssl
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from psdrx_site.broker import Broker, Subscriber, make_certs
from psdrx_site.site import Receiver, Site

from test_site import ARM, CFG, PSDRX, QEMU, USERS, clients, start_fake_pl, wait_for

TOP = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, PYTHONPATH=f"{TOP / 'sw_site'}:{os.environ.get('PYTHONPATH', '')}")


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    d = str(tmp_path_factory.mktemp("certs"))
    return {"good": make_certs(d, "ca"), "other": make_certs(d, "other")}


@pytest.fixture
def tls_broker(tmp_path, certs):
    b = Broker(USERS, workdir=str(tmp_path / "broker"), tls=certs["good"]).start()
    yield b
    b.stop()


def site_for_rx7(path):
    # rx7 on the ceiling looking down: the fake PL's positions land on the floor plane
    s = Site([Receiver("rx7", np.diag([1.0, -1.0, -1.0]), [2000.0, 2000.0, 4000.0])])
    s.save(path)
    return path


def serve(site_path, url, cafile, extra=()):
    return subprocess.Popen([sys.executable, "-m", "psdrx_site", "serve", "--site", str(site_path),
                             "--broker", url] + (["--cafile", cafile] if cafile else []) + list(extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


def run_psdrx(exe, tmp_path, url, cafile, nsets, timeout=120, period_us=0):
    cfgp = tmp_path / "cfg.json"
    cfgp.write_text(json.dumps(CFG))
    srv, sock = start_fake_pl(tmp_path, nsets, period_us)
    t0 = time.monotonic()
    r = subprocess.run(exe + ["run", "--device", "sock:" + sock, "--config", str(cfgp), "--count",
                              str(nsets), "--output", "none", "--mqtt", url]
                       + (["--mqtt-cafile", cafile] if cafile else []),
                       capture_output=True, text=True, timeout=timeout)
    srv.wait(timeout=30)
    return r, time.monotonic() - t0


@pytest.mark.parametrize("name,exe", clients(), ids=[n for n, _ in clients()])
def test_tls_run_and_service(tmp_path, tls_broker, certs, name, exe):
    ca = certs["good"]["cafile"]
    sp = site_for_rx7(tmp_path / "site.json")
    # the fake PL's sets come faster than its PL time: nothing is late here
    svc = serve(sp, tls_broker.url("site"), ca, ["--state-out", str(tmp_path / "state.json"),
                                                 "--late-ms", "1e6"])
    json.loads(svc.stdout.readline())                        # the live view is up
    sub = Subscriber(tls_broker, cafile=ca)
    assert wait_for(sub.c.is_connected, 10)
    assert wait_for(lambda: sub.payloads("site/status") and sub.payloads("site/status")[-1]["state"] == "online", 20)
    nsets = 120
    r, _ = run_psdrx(exe, tmp_path, tls_broker.url("rx"), ca, nsets, period_us=10000)
    assert r.returncode == 0, r.stderr
    m = re.search(r"MQTT: (\d+) sets published, (\d+) dropped, 1 connects", r.stderr)
    assert m, r.stderr
    # the run waits up to 1 s for the broker before its first set; the TLS handshake under
    # qemu on a loaded machine may take longer: the sets before it are dropped and counted
    published, dropped = int(m.group(1)), int(m.group(2))
    assert published + dropped == nsets and published >= nsets // 4, r.stderr
    assert wait_for(lambda: len(sub.payloads("rx7/positions")) == published, 10)
    assert [m["msg"] for m in sub.payloads("rx7/positions")] == list(range(dropped + 1, nsets + 1))
    assert sub.payloads("rx7/status")[-1]["state"] == "offline"
    # the service fused them (over its own TLS connection) and published the tracks
    assert wait_for(lambda: any(t["agent"] == 10 for m in sub.payloads("site/tracks") for t in m["tracks"]), 10)
    svc.terminate()
    _, err = svc.communicate(timeout=30)
    assert svc.returncode == 0, err
    c = json.loads((tmp_path / "state.json").read_text())["counters"]
    assert c["messages"] == published and c["positions"] == 4 * published, c
    assert c["malformed"] == 0, c
    assert c["late"] == 0 and c["fused"] > 0, c
    sub.close()


@pytest.mark.parametrize("name,exe", clients(), ids=[n for n, _ in clients()])
def test_tls_wrong_ca_and_wrong_password(tmp_path, tls_broker, certs, name, exe):
    other = certs["other"]["cafile"]
    # psdrx run with a CA that did not sign the broker's certificate: named, all sets dropped,
    # exit 0, and the run takes no longer than measuring (nothing waits for the broker but the
    # 1 s at the start)
    r, dt = run_psdrx(exe, tmp_path, tls_broker.url("rx"), other, 30)
    assert r.returncode == 0, r.stderr
    assert "0 sets published, 30 dropped, 0 connects" in r.stderr, r.stderr
    assert re.search(r"MQTT 127\.0\.0\.1:\d+: no connection: .*certificate verify failed", r.stderr), r.stderr
    # the right CA, wrong password: refused by the broker, named
    r, _ = run_psdrx(exe, tmp_path, tls_broker.url("rx", "wrong"), certs["good"]["cafile"], 30)
    assert r.returncode == 0, r.stderr
    assert "0 sets published, 30 dropped, 0 connects" in r.stderr, r.stderr
    assert "refused the connection" in r.stderr and "not authori" in r.stderr.lower(), r.stderr
    # a CA file that cannot be read: a usage error before anything runs
    r, _ = run_psdrx(exe, tmp_path, tls_broker.url("rx"), str(tmp_path / "missing.pem"), 1)
    assert r.returncode == 2 and "CA file" in r.stderr and "not readable" in r.stderr, r.stderr
    # a plain mqtt:// client on the TLS port: it never connects, the run still ends
    r, _ = run_psdrx(exe, tmp_path, f"mqtt://rx:{USERS['rx']}@127.0.0.1:{tls_broker.port}/", None, 30)
    assert r.returncode == 0 and "0 sets published, 30 dropped, 0 connects" in r.stderr, r.stderr
    assert re.search(r"MQTT 127\.0\.0\.1:\d+: no connection", r.stderr), r.stderr


def test_tls_service_errors(tmp_path, tls_broker, certs):
    sp = site_for_rx7(tmp_path / "site.json")
    cases = [  # (url, cafile, what stderr names)
        (tls_broker.url("site"), certs["other"]["cafile"], "certificate verify failed"),
        (tls_broker.url("site", "wrong"), certs["good"]["cafile"], "not authori"),
    ]
    for url, ca, what in cases:
        t0 = time.monotonic()
        p = serve(sp, url, ca)
        out, err = p.communicate(timeout=30)
        assert p.returncode == 6, (p.returncode, err)
        assert what in err.lower() and "psdrx-site serve:" in err, err
        assert time.monotonic() - t0 < 20
    # a CA file that is not a certificate
    bad = tmp_path / "bad.pem"
    bad.write_text("not a certificate\n")
    p = serve(sp, tls_broker.url("site"), str(bad))
    _, err = p.communicate(timeout=30)
    assert p.returncode == 4 and "--cafile" in err, err
