"""The whole chain through the emulated Zynq board (run by `make test-board`).

The board (`qemu-system-arm -M xilinx-zynq-a9`: the kernel and device tree of `make
board-image`, Debian 12 armhf with systemd on the SD card) boots headless with its sshd on a
free loopback port. The guest is on QEMU's user-mode network and reaches the host's loopback
as 10.0.2.2, where this test runs, on ports chosen free:
  - the Verilator co-simulation server of psdrx_top (`psdrx_cosim --tcp`), fed with the
    samples of a short scenario;
  - a UDP listener that collects the positions the guest sends;
  - for the MQTT test, a Mosquitto broker (psdrx_site.broker) and a subscriber.
`make deploy-app` installs the ARM build onto the board exactly as onto a MicroZed whose PL is
configured at boot (the same deploy.sh, units and files; no bitstream, no overlay), and the
deployed psdrx.service runs `psdrx run --device sock:tcp:10.0.2.2:PORT --udp 10.0.2.2:PORT`
(set in /etc/default/psdrx, as on a board). Checked:
  1. the boot: an ARMv7 kernel, the UIO device `psdrx` of the device tree, and what a deploy
     onto a board without a PL gives (a clear MAGIC error in the journal, the udev rule on the
     real UIO node);
  2. the installed files and their modes, every directory that existed before untouched,
     the sha256 manifest, the service user;
  3. the positions that left the guest over UDP equal, word for word (all but the wall
     clock), those of the same scenario co-simulated on the host (the same ARM `psdrx run`
     under qemu-arm over `sock:tcp:127.0.0.1`), and equal the bit-exact model chain (the
     integer models on the beats the RTL consumed, through the ARM build's `psdrx solve`);
  4. `systemctl status`, `systemd-analyze security` on the board, the journal;
  5. a bounded restart on failure (no PL model listening: 5 starts, then failed);
  6. an upgrade over a running install (the service restarted onto the new files, the
     board's /etc/default/psdrx kept, and the upgraded service runs the chain again to the
     same positions);
  7. a deploy with the config the project ships, unchanged: `ok` positions near the truth
     for the agents it names on short_tone's bands, `no_signal` on the others (as in the
     co-simulation, sim/cosim/test_cosim.py);
  8. the MQTT build deployed onto the board, its positions published out of the guest to a
     Mosquitto broker on the host: the UDP lines, message for set, with their covariance;
  9. an uninstall that leaves nothing of psdrx behind and every directory as it was.
"""

import json
import os
import shutil
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest

from psdrx.demo import evaluate, modelchain, rtlchain as cosim, scenarios

TOP = Path(__file__).resolve().parents[2]
BOARD = Path(os.environ.get("PSDRX_BOARD_DIR", TOP / "build" / "board"))
SERVER = Path(os.environ.get("PSDRX_COSIM", TOP / "build" / "cosim" / "psdrx_cosim"))
OUT = TOP / "build" / "board-test"
BOARD_SH = TOP / "scripts" / "board" / "board.sh"
SHIPPED = TOP / "sw_arm" / "deploy" / "config.example.json"
ARM_MQTT = TOP / "build" / "arm-mqtt" / "psdrx"
GUEST_HOST = "10.0.2.2"  # the host's loopback as the guest sees it (QEMU user network)
# directories of the board's root file system that exist before the deploy: owner and mode
# must be the same after it (and after the uninstall)
DIRS = ("/ /etc /etc/default /etc/systemd /etc/systemd/system /etc/udev /etc/udev/rules.d /lib "
        "/usr /usr/lib /usr/local /usr/local/bin /usr/local/lib /usr/local/share /var /var/lib")
# what a deploy installs on the board, with owner and mode
INSTALLED = {
    "/usr/local/bin/psdrx": "755 root:root",
    "/etc/systemd/system/psdrx.service": "644 root:root",
    "/etc/systemd/system/psdrx-fpga.service": "644 root:root",
    "/etc/udev/rules.d/60-psdrx-uio.rules": "644 root:root",
    "/usr/local/lib/sysusers.d/psdrx.conf": "644 root:root",
    "/usr/local/lib/psdrx/psdrx-fpga": "755 root:root",
    "/usr/local/share/psdrx/MANIFEST": "644 root:root",
    "/usr/local/share/doc/psdrx/deploy.md": "644 root:root",
    "/etc/psdrx/config.json": "644 root:root",
    "/etc/default/psdrx": "644 root:root",
}
SSH_OPTS = ("StrictHostKeyChecking=no", "UserKnownHostsFile=/dev/null", "LogLevel=ERROR",
            "ConnectTimeout=60")


def _free_port(kind=socket.SOCK_STREAM):
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _no_wall(lines):
    return [{k: v for k, v in l.items() if k != "wall"} for l in lines]


class Board:
    """The booted emulated board: ssh into it, deploy onto it with make."""

    def __init__(self, run):
        self.run = run
        self.port = int((run / "ssh_port").read_text())
        self.key = BOARD / "ssh" / "id_ed25519"
        # one connection for every command and deploy (a key exchange costs seconds on the
        # emulated CPU)
        self.opts = SSH_OPTS + ("ControlMaster=auto", f"ControlPath={run.resolve()}/ssh-%C",
                                "ControlPersist=900")

    def ssh(self, script, check=True, timeout=180):
        cmd = ["ssh", "-p", str(self.port), "-i", str(self.key), "-o", "BatchMode=yes",
               "-o", "ConnectTimeout=60"]
        for o in self.opts:
            cmd += ["-o", o]
        p = subprocess.run(cmd + ["root@127.0.0.1", script], capture_output=True, text=True,
                           timeout=timeout)
        if check and p.returncode != 0:
            raise AssertionError(f"on the board: {script!r} exited {p.returncode}:\n"
                                 f"{p.stdout[-2000:]}{p.stderr[-2000:]}")
        return p

    def make(self, target, config=None, args=()):
        """`make TARGET BOARD=root@127.0.0.1:PORT [CONFIG=...] DEPLOY_ARGS=...`, as a user
        deploys to this board."""
        deploy_args = " ".join([f"--identity {self.key}", *[f"--ssh-opt {o}" for o in self.opts],
                                *args])
        cmd = ["make", "-s", "-C", str(TOP), target, f"BOARD=root@127.0.0.1:{self.port}",
               f"DEPLOY_ARGS={deploy_args}"]
        if config:
            cmd.append(f"CONFIG={config}")
        env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env)
        if p.returncode != 0:
            raise AssertionError(f"{' '.join(cmd)} exited {p.returncode}:\n{p.stdout}{p.stderr}")
        return p.stdout

    def show(self, prop, unit="psdrx.service"):
        return self.ssh(f"systemctl show -p {prop} --value {unit}").stdout.strip()

    def wait_state(self, states, timeout_s, unit="psdrx.service"):
        t0 = time.monotonic()
        st = ""
        while time.monotonic() - t0 < timeout_s:
            st = self.show("ActiveState", unit)
            if st in states:
                return st
            time.sleep(2)
        raise AssertionError(f"{unit} still {st} after {timeout_s} s, not in {states}:\n"
                             + self.journal()[-3000:])

    def journal(self, unit="psdrx.service"):
        return self.ssh(f"journalctl -u {unit} --no-pager -o short-monotonic", check=False).stdout

    def modes(self, paths):
        out = self.ssh(f"for p in {paths}; do [ -e $p ] && stat -c '%n %a %U:%G' $p; done; true")
        return dict(l.split(" ", 1) for l in out.stdout.splitlines())


class UdpSink:
    """Every datagram that reaches 127.0.0.1:port (the guest's 10.0.2.2:port), as JSON lines."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.lines = []
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.th = threading.Thread(target=self._rx, daemon=True)
        self.th.start()

    def _rx(self):
        while not self.stop.is_set():
            try:
                d = self.sock.recv(65536)
            except socket.timeout:
                continue
            with self.lock:
                self.lines += [l for l in d.decode().splitlines() if l.strip()]

    def take(self):
        with self.lock:
            got, self.lines = self.lines, []
        return [json.loads(l) for l in got]

    def close(self):
        self.stop.set()
        self.th.join()
        self.sock.close()


class Server:
    """The co-simulation server of psdrx_top for the inputs in `out`, on 127.0.0.1:port."""

    def __init__(self, out, port):
        self.out = out
        self.log = open(out / "server.log", "w")
        for f in ("beats.bin", "events.jsonl"):
            (out / f).unlink(missing_ok=True)
        self.p = subprocess.Popen([str(SERVER), "--tcp", f"127.0.0.1:{port}", "--samples",
                                   str(out / "samples.bin"), "--beats", str(out / "beats.bin")],
                                  stderr=self.log)
        for _ in range(600):
            if "listening on" in (out / "server.log").read_text() or self.p.poll() is not None:
                break
            time.sleep(0.05)
        assert self.p.poll() is None, f"co-simulation server did not start: {self.text()}"

    def text(self):
        return (self.out / "server.log").read_text()

    def wait(self, timeout_s):
        self.p.wait(timeout=timeout_s)
        self.log.close()
        return self.p.returncode

    def kill(self):
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()
        self.log.close()


@pytest.fixture(scope="module")
def board():
    for f in ("kernel/zImage", "kernel/board.dtb", "rootfs/rootfs.img.gz", "ssh/id_ed25519"):
        if not (BOARD / f).is_file():
            raise FileNotFoundError(f"{BOARD / f} missing: run `make board-image`")
    if not SERVER.is_file():
        raise FileNotFoundError(f"{SERVER} missing: run `make cosim-build`")
    attach = os.environ.get("PSDRX_BOARD_RUN")
    if attach:
        # a board already booted (make board-sim: PSDRX_BOARD_RUN=build/board/run), kept running
        yield Board(Path(attach))
        return
    run = OUT / "run"
    env = dict(os.environ, BOARD_RUN=str(run))
    try:
        subprocess.run(["bash", str(BOARD_SH), "start", str(BOARD)], check=True, env=env,
                       timeout=1800)
        yield Board(run)
    finally:
        subprocess.run(["bash", str(BOARD_SH), "stop", str(BOARD)], check=False, env=env)


@pytest.fixture(scope="module")
def inputs():
    """short_tone's samples and the application's config, and the same scenario co-simulated
    on the host with the same ARM binary (`psdrx run` under qemu-arm writing positions, over
    sock:tcp:): the ARM build's floating point differs from the x86 build's in the last bit of
    some angles, so the reference for a word-for-word comparison is the ARM build."""
    if OUT.exists():
        shutil.rmtree(OUT / "short_tone", ignore_errors=True)
        shutil.rmtree(OUT / "host", ignore_errors=True)
    out = OUT / "short_tone"
    cosim.write_inputs(scenarios.get("short_tone"), out, seed=7)
    host = OUT / "host"
    shutil.copytree(out, host)
    cosim.run_chain(host, SERVER, "arm", raw=False, transport="tcp")
    return out, cosim.read_jsonl(host / "positions.jsonl"), (host / "beats.bin").read_bytes()


@pytest.fixture(scope="module")
def deployed(board, inputs):
    """`make deploy-app` onto the board as onto a MicroZed (with start), the directories'
    modes before it, and the state the service reaches on a board without a PL."""
    out, _, _ = inputs
    before = board.modes(DIRS)
    log = board.make("deploy-app", config=out / "config.json")
    # no PL on this board: the UIO node is there, its registers read nothing
    board.wait_state(("failed", "activating", "inactive"), 120)
    return before, log


@pytest.fixture(scope="module")
def ports(board):
    return {"cosim": _free_port(), "udp": UdpSink()}


def _point_at_host(board, ports):
    """/etc/default/psdrx on the board: the PL is the host's co-simulation, positions go to
    the host's UDP listener."""
    board.ssh("systemctl stop psdrx.service; systemctl reset-failed psdrx.service; cat > /etc/default/psdrx <<'EOF'\n"
              f"PSDRX_DEVICE=sock:tcp:{GUEST_HOST}:{ports['cosim']}\n"
              f"PSDRX_OUTPUT=\"--output none --udp {GUEST_HOST}:{ports['udp'].port}\"\n"
              "EOF\n")


def _run_on_board(board, ports, out, start=True, timeout_s=1200):
    """One run of the deployed unit against a fresh server on the record in `out`: the
    positions received over UDP. start: True, `systemctl start` once the server listens; a
    function, called then instead (a deploy that restarts the unit); False, the unit is
    already restarting on its own."""
    srv = Server(out, ports["cosim"])
    try:
        ports["udp"].take()
        if callable(start):
            start()
        elif start:
            board.ssh("systemctl reset-failed psdrx.service; systemctl start psdrx.service")
        board.wait_state(("inactive", "failed"), timeout_s)
        rc = srv.wait(60)
    finally:
        srv.kill()
    time.sleep(1.0)  # the last datagrams
    assert rc == 0, srv.text()
    return ports["udp"].take()


@pytest.fixture(scope="module")
def chain(board, deployed, inputs, ports):
    out, _, _ = inputs
    _point_at_host(board, ports)
    got = _run_on_board(board, ports, out)
    return got


def test_board_boots_an_armv7_kernel_with_the_psdrx_uio_node(board):
    assert board.ssh("uname -m").stdout.strip() == "armv7l"
    names = board.ssh("cat /sys/class/uio/uio*/name").stdout.split()
    assert names == ["psdrx"], names
    # the checks of docs/board_guide.md section 7 on the UIO node of dts/psdrx-base.dtsi
    maps = board.ssh("cat /sys/class/uio/uio0/maps/map0/addr /sys/class/uio/uio0/maps/map0/size")
    assert maps.stdout.split() == ["0x43c00000", "0x00010000"], maps.stdout
    irq = [l for l in board.ssh("cat /proc/interrupts").stdout.splitlines() if "psdrx" in l]
    assert len(irq) == 1 and " 61 " in irq[0], irq  # GIC ID 61 = SPI 29 = IRQ_F2P[0]
    model = board.ssh("tr -d '\\0' < /proc/device-tree/model").stdout
    assert "xilinx-zynq-a9" in model, model
    if not os.environ.get("PSDRX_BOARD_RUN"):
        assert (board.run / "boot_seconds").is_file()


def test_deploy_onto_a_board_without_pl(board, deployed):
    """The deploy as onto a MicroZed: psdrx.service starts on uio:psdrx, finds no PL behind
    the UIO node and says so; the udev rule gave the node to the service's group."""
    _, log = deployed
    assert "files verified on the target" in log, log
    node = board.ssh("for d in /sys/class/uio/uio*; do [ \"$(cat $d/name)\" = psdrx ] && "
                     "stat -c '%a %U:%G' /dev/${d##*/}; done").stdout.strip()
    assert node == "660 root:psdrx", node
    j = board.journal()
    assert "MAGIC is 0x00000000" in j or "uio:psdrx" in j, j[-3000:]


def test_installed_files_and_modes(board, deployed):
    before, _ = deployed
    assert board.modes(DIRS) == before, "a directory that existed before changed"
    got = board.modes(" ".join(INSTALLED))
    assert got == INSTALLED
    board.ssh("cd / && sha256sum --quiet -c usr/local/share/psdrx/MANIFEST")
    pw = board.ssh("getent passwd psdrx").stdout.strip().split(":")
    assert pw[5:] == ["/nonexistent", "/usr/sbin/nologin"], pw
    assert board.show("UnitFileState") == "enabled"


def test_positions_out_of_the_board_equal_host_cosim_and_model_chain(inputs, chain, board):
    out, host, host_beats = inputs
    got = chain
    assert board.show("Result") == "success", board.journal()[-3000:]
    assert got, "no position came out of the board over UDP"
    assert all(g["status"] == "ok" for g in got), [g for g in got if g["status"] != "ok"][:3]
    # the guest's service drove the RTL exactly as the host build did
    assert (out / "beats.bin").read_bytes() == host_beats
    assert _no_wall(got) == _no_wall(host)
    # and the RTL chain through the board is the bit-exact model chain
    model, _ = modelchain.model_raw_lines(out)
    raw = "".join(json.dumps({**{k: g[k] for k in ("seq", "set", "t", "wall", "agent")},
                              "v": model[(g["agent"], g["t"])]}) + "\n" for g in got)
    # through the same ARM binary's solver (qemu-arm on the host)
    p = subprocess.run(cosim.client_cmd("arm") + ["solve", "--config", str(out / "config.json")],
                       input=raw, capture_output=True, text=True, check=True)
    want = [json.loads(l) for l in p.stdout.splitlines() if l.strip()]
    assert len(want) == len(got)
    for i, (g, w) in enumerate(zip(got, want)):
        assert g == w, f"position {i}: board {g}, model chain {w}"


def test_unit_status_security_and_journal(chain, board):
    st = board.ssh("systemctl status psdrx.service --no-pager", check=False).stdout
    assert "psdrx PSD optical positioning receiver" in st and "enabled" in st, st
    sec = board.ssh("systemd-analyze security --no-pager psdrx.service", check=False).stdout
    exposure = [l for l in sec.splitlines() if "Overall exposure level" in l]
    assert exposure, sec[-2000:]
    level = float(exposure[0].split(":")[1].split()[0])
    (OUT / "security.txt").write_text(sec)
    assert level <= 2.0, exposure[0]
    j = board.journal()
    assert "Started psdrx.service" in j or "Started psdrx PSD optical" in j, j[-3000:]
    assert "Deactivated successfully" in j or "Succeeded" in j, j[-3000:]


def test_restart_on_failure_is_bounded(chain, board):
    """Nothing listens on the co-simulation port: every start fails to reach the PL (exit 7,
    a device error) and is restarted after 5 s, 5 starts within 10 minutes, then failed."""
    board.ssh("systemctl reset-failed psdrx.service; systemctl start psdrx.service")
    assert board.wait_state(("failed",), 300) == "failed"
    # systemd 252 keeps the last start's result (exit-code) when the start limit stops it
    assert board.show("Result") in ("exit-code", "start-limit-hit")
    # NRestarts counts every restart systemd scheduled, the one the start limit then refused
    # included: StartLimitBurst=5 lets the first start and 4 restarts run, the 5th is refused
    n = int(board.show("NRestarts"))
    assert n == 5, f"{n} restarts scheduled (StartLimitBurst=5: 4 run, the 5th refused)"
    j = board.journal()
    assert j.count("cannot connect to tcp:") >= 5, j[-3000:]


def test_upgrade_over_a_running_install(inputs, chain, board, ports):
    out, host, host_beats = inputs
    up = OUT / "upgrade"
    shutil.rmtree(up, ignore_errors=True)
    shutil.copytree(out, up, ignore=shutil.ignore_patterns("beats.bin", "*.log", "*.jsonl"))
    # the new release's config: the same receiver, a new file
    cfg = json.loads((out / "config.json").read_text())
    (up / "config.json").write_text(json.dumps(cfg) + "\n")
    default_before = board.ssh("cat /etc/default/psdrx").stdout
    first = Server(up, ports["cosim"])
    try:
        board.ssh("systemctl reset-failed psdrx.service; systemctl start psdrx.service")
        t0 = time.monotonic()
        while not (up / "beats.bin").exists() or (up / "beats.bin").stat().st_size == 0:
            assert time.monotonic() - t0 < 300, "the service never reached the PL"
            time.sleep(1)
        assert board.show("ActiveState") == "active"
        pid0 = board.show("MainPID")
        log = board.make("deploy-app", config=up / "config.json")
        assert "files verified on the target" in log, log
        pid1 = board.show("MainPID")
        assert pid1 != pid0, "the upgrade did not restart the running service"
        first.wait(300)  # the interrupted session's server ends with its client
    finally:
        first.kill()
    assert board.ssh("cat /etc/psdrx/config.json").stdout == (up / "config.json").read_text()
    assert board.ssh("cat /etc/default/psdrx").stdout == default_before
    board.ssh("cd / && sha256sum --quiet -c usr/local/share/psdrx/MANIFEST")
    # the upgraded service (restarting until the PL model answers again) runs the chain
    got = _run_on_board(board, ports, up, start=False)
    assert board.show("Result") == "success", board.journal()[-3000:]
    assert (up / "beats.bin").read_bytes() == host_beats
    assert _no_wall(got) == _no_wall(host)


def test_shipped_config_gives_positions_on_the_board(inputs, chain, board, ports):
    """A new user's first run: the deploy with the config it ships
    (sw_arm/deploy/config.example.json, unchanged), the service on short_tone's samples: the
    positions the co-simulation gives with that config (evaluate.shipped_config_problems:
    agents 2 and 4 ok near the truth, 1 and 3 no_signal)."""
    out, _, _ = inputs
    sh = OUT / "shipped"
    shutil.rmtree(sh, ignore_errors=True)
    shutil.copytree(out, sh, ignore=shutil.ignore_patterns("beats.bin", "*.log", "*.jsonl"))
    logs = []
    # no unit left restarting against the port the new server takes
    board.ssh("systemctl stop psdrx.service; systemctl reset-failed psdrx.service")
    got = _run_on_board(board, ports, sh,
                        start=lambda: logs.append(board.make("deploy-app", config=SHIPPED)))
    assert "files verified on the target" in logs[0], logs[0]
    assert board.ssh("cat /etc/psdrx/config.json").stdout == SHIPPED.read_text()
    assert board.show("Result") == "success", board.journal()[-3000:]
    problems = evaluate.shipped_config_problems(sh, got)
    assert not problems, problems


def test_positions_over_mqtt_out_of_the_board(inputs, chain, board, ports):
    """The MQTT build (make sw-arm-mqtt: libmosquitto1 and liblapacke on the board) deployed
    with --binary, its unit publishing to a Mosquitto broker on the host (password login,
    the password in a file readable by the service's group) beside the UDP lines: one
    positions message per result set carrying exactly the UDP lines with their covariance,
    the retained status online then offline, nothing dropped."""
    from psdrx_site.broker import Broker, Subscriber

    out, _, _ = inputs
    mq = OUT / "mqtt"
    shutil.rmtree(mq, ignore_errors=True)
    shutil.copytree(out, mq, ignore=shutil.ignore_patterns("beats.bin", "*.log", "*.jsonl"))
    # a stated amplitude noise (output.amp_sigma): each position carries its covariance
    cfg = json.loads((out / "config.json").read_text())
    cfg.setdefault("output", {})["amp_sigma"] = 50.0
    (mq / "config.json").write_text(json.dumps(cfg, indent=2) + "\n")
    users = {"board": "board-secret-1", "viewer": "viewer-secret-2"}
    broker = Broker(users, workdir=str(mq / "broker")).start()
    sub = Subscriber(broker, "psdrx/board/#")
    try:
        board.ssh("systemctl stop psdrx.service; systemctl reset-failed psdrx.service; "
                  "install -m 0640 -g psdrx /dev/null "
                  "/etc/psdrx/mqtt.pw && echo board-secret-1 > /etc/psdrx/mqtt.pw; "
                  "cat > /etc/default/psdrx <<'EOF'\n"
                  f"PSDRX_DEVICE=sock:tcp:{GUEST_HOST}:{ports['cosim']}\n"
                  f"PSDRX_OUTPUT=\"--output none --udp {GUEST_HOST}:{ports['udp'].port} "
                  f"--mqtt mqtt://{GUEST_HOST}:{broker.port}/ --mqtt-user board "
                  "--mqtt-password-file /etc/psdrx/mqtt.pw --receiver-id board\"\n"
                  "EOF\n")
        got = _run_on_board(board, ports, mq, start=lambda: board.make(
            "deploy-app", config=mq / "config.json", args=["--binary", str(ARM_MQTT)]))
        assert board.show("Result") == "success", board.journal()[-3000:]
        j = board.journal()
        time.sleep(1.0)  # the last messages through the broker
        pos, st = sub.payloads("/positions"), sub.payloads("/status")
    finally:
        sub.close()
        broker.stop()
        board.ssh("rm -f /etc/psdrx/mqtt.pw", check=False)
    assert got and all(g["status"] == "ok" for g in got), got[:3]
    nsets = len({g["set"] for g in got})
    assert f"MQTT: {nsets} sets published, 0 dropped" in j, j[-3000:]
    assert len(pos) == nsets, f"{len(pos)} positions messages for {nsets} result sets"
    lines = iter(got)
    for m in pos:
        assert m["receiver"] == "board"
        for p in m["positions"]:
            cov = p.pop("cov")
            assert len(cov) == 6 and cov[0] > 0 and cov[3] > 0
            assert p == next(lines), "the MQTT positions are the UDP lines, word for word"
    assert next(lines, None) is None
    assert st[0]["state"] == "online" and st[-1]["state"] == "offline", st


def test_uninstall_leaves_nothing(deployed, board, ports):
    before, _ = deployed
    board.make("deploy", args=["--uninstall"])
    left = board.ssh("for p in " + " ".join(INSTALLED) + " /usr/local/share/psdrx "
                     "/usr/local/lib/psdrx /etc/psdrx; do [ -e $p ] && echo $p; done; true").stdout
    assert left == "", left
    assert board.show("LoadState") == "not-found"
    assert board.modes(DIRS) == before
    again = subprocess.run(["bash", str(TOP / "sw_arm" / "deploy" / "deploy.sh"),
                            f"root@127.0.0.1:{board.port}", "--uninstall", "--identity",
                            str(board.key), *sum((["--ssh-opt", o] for o in board.opts), [])],
                           capture_output=True, text=True, timeout=120)
    assert again.returncode != 0 and "not installed" in again.stderr, again.stderr
    ports["udp"].close()
