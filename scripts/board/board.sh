#!/usr/bin/env bash
# The emulated Zynq-7000 board (docs/deploy.md, "Rehearsal on the emulated board"): boot,
# wait for sshd, stop.
#   board.sh start DIR    boot DIR/kernel/zImage + DIR/kernel/board.dtb with a fresh copy of
#                         DIR/rootfs/rootfs.img.gz as the SD card (RUN/sd.img); serial console
#                         to RUN/console.log; the guest's sshd forwarded to 127.0.0.1:PORT,
#                         PORT chosen free (or $BOARD_SSH_PORT) and written to RUN/ssh_port
#   board.sh stop DIR     quit QEMU through its monitor (the board has no power-off)
#   board.sh status DIR   exit 0 when the board's sshd answers
#   board.sh ssh DIR [COMMAND...]  log in (or run COMMAND) as root with the board's key
# The guest is on QEMU's user-mode network (10.0.2.15, DHCP): it reaches the host's loopback
# as 10.0.2.2 (TCP and UDP), which is where the co-simulation and the position listeners are.
# Environment:
#   BOARD_RUN           the run directory RUN (default DIR/run; one board per RUN)
#   BOARD_SSH_PORT      host port for the guest's sshd (loopback only; default: a free one)
#   BOARD_BOOT_TIMEOUT  seconds to wait for sshd (default 1800)
#   BOARD_MEM           guest memory (default 1024M: a MicroZed has 1 GiB of DDR3)
set -euo pipefail
cmd=${1:?usage: board.sh start|stop|status|ssh DIR}
dir=${2:?usage: board.sh start|stop|status|ssh DIR}
run=${BOARD_RUN:-$dir/run}
key=$dir/ssh/id_ed25519
ssh_opts=(-i "$key" -o BatchMode=yes -o ConnectTimeout=60 -o StrictHostKeyChecking=no
          -o UserKnownHostsFile=/dev/null -o LogLevel=ERROR)
# ConnectTimeout covers the TCP connect only, which QEMU's forward accepts at once: bound the
# whole login (the banner of a guest still booting may take long)
ssh_to() { timeout 60 ssh -p "$(cat "$run/ssh_port")" "${ssh_opts[@]}" root@127.0.0.1 "$@"; }
running() { [ -f "$run/qemu.pid" ] && kill -0 "$(cat "$run/qemu.pid")" 2>/dev/null; }
free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

case "$cmd" in
start)
  for f in kernel/zImage kernel/board.dtb rootfs/rootfs.img.gz ssh/id_ed25519; do
    [ -f "$dir/$f" ] || { echo "[board] error: $dir/$f missing: run make board-image" >&2; exit 1; }
  done
  if running; then
    echo "[board] error: a board is already running from $run (pid $(cat "$run/qemu.pid")): make board-stop" >&2
    exit 1
  fi
  command -v qemu-system-arm >/dev/null ||
    { echo "[board] error: qemu-system-arm missing (make setup)" >&2; exit 1; }
  mkdir -p "$run"
  rm -f "$run"/console.log "$run"/monitor.sock "$run"/qemu.pid "$run"/ssh_port "$run"/boot_seconds
  echo "[board] SD card: a fresh copy of the rootfs image"
  gzip -dc "$dir/rootfs/rootfs.img.gz" > "$run/sd.img"
  # the console is the second UART: the ZC702 tree's serial0 (ttyPS0) is UART1 at
  # 0xe0001000, QEMU's second serial port on this machine
  # systemd's start timeouts raised (a TCG-emulated Cortex-A9 on a busy host starts units
  # far slower than a MicroZed); e2scrub_reap (an ext4 metadata scrub at every boot) masked
  cmdline="console=ttyPS0,115200 root=/dev/mmcblk0 rw rootwait net.ifnames=0"
  cmdline+=" uio_pdrv_genirq.of_id=generic-uio"
  cmdline+=" systemd.default_timeout_start_sec=900 systemd.mask=e2scrub_reap.service"
  t0=$(date +%s)
  for attempt in 1 2 3; do
    port=${BOARD_SSH_PORT:-$(free_port)}
    if nice -n 10 qemu-system-arm -M xilinx-zynq-a9 -m "${BOARD_MEM:-1024M}" -display none \
        -kernel "$dir/kernel/zImage" -dtb "$dir/kernel/board.dtb" \
        -append "$cmdline" \
        -serial null -serial "file:$run/console.log" \
        -drive "if=sd,format=raw,file=$run/sd.img" \
        -nic "user,hostfwd=tcp:127.0.0.1:$port-:22" \
        -monitor "unix:$run/monitor.sock,server,nowait" \
        -pidfile "$run/qemu.pid" -daemonize 2> "$run/qemu.err"; then
      break
    fi
    # a port taken between the choice and QEMU's bind: choose again (a fixed one: give up)
    if [ -n "${BOARD_SSH_PORT:-}" ] || [ $attempt = 3 ]; then
      echo "[board] error: QEMU did not start: $(cat "$run/qemu.err")" >&2; exit 1
    fi
  done
  echo "$port" > "$run/ssh_port"
  echo "[board] booting (console: $run/console.log); waiting for sshd on 127.0.0.1:$port"
  last=$t0 limit=${BOARD_BOOT_TIMEOUT:-1800}
  until ssh_to true 2>/dev/null; do
    now=$(date +%s)
    if ! running; then
      echo "[board] error: QEMU exited during boot; console tail:" >&2; tail -20 "$run/console.log" >&2; exit 1
    fi
    if [ $((now - t0)) -ge "$limit" ]; then
      echo "[board] error: no sshd after $limit s; console tail:" >&2; tail -20 "$run/console.log" >&2
      "$0" stop "$dir" || true; exit 1
    fi
    if [ $((now - last)) -ge 30 ]; then
      echo "[board] still booting ($((now - t0)) s): $(tail -c 300 "$run/console.log" | tr -d '\r' | tail -1)"
      last=$now
    fi
    sleep 3
  done
  echo "$(( $(date +%s) - t0 ))" > "$run/boot_seconds"
  echo "[board] up: sshd answered $(cat "$run/boot_seconds") s after QEMU started. Log in with:"
  echo "  ssh -p $port -i $key -o StrictHostKeyChecking=no -o UserKnownHostsFile=/dev/null root@127.0.0.1"
  echo "  (or: make board-ssh)"
  echo "Deploy the application (the PL is at boot on this board: no bitstream, no overlay):"
  echo "  make deploy-app BOARD=root@127.0.0.1:$port DEPLOY_ARGS=\"--identity $key --ssh-opt StrictHostKeyChecking=no --ssh-opt UserKnownHostsFile=/dev/null\""
  echo "Stop it with: make board-stop"
  ;;
stop)
  if running; then
    pid=$(cat "$run/qemu.pid")
    python3 - "$run/monitor.sock" <<'PY' || kill "$pid" 2>/dev/null || true
import socket, sys
s = socket.socket(socket.AF_UNIX)
s.settimeout(5)
s.connect(sys.argv[1])
s.sendall(b"quit\n")
s.recv(4096)
s.close()
PY
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    kill -9 "$pid" 2>/dev/null || true
    echo "[board] stopped"
  else
    echo "[board] not running"
  fi
  rm -f "$run/qemu.pid" "$run/monitor.sock" "$run/sd.img"
  ;;
status)
  running && [ -f "$run/ssh_port" ] && ssh_to true
  ;;
ssh)
  running || { echo "[board] error: no board running from $run (make board-sim)" >&2; exit 1; }
  shift 2
  ssh -p "$(cat "$run/ssh_port")" "${ssh_opts[@]/BatchMode=yes/BatchMode=no}" root@127.0.0.1 "$@"
  ;;
*) echo "usage: board.sh start|stop|status|ssh DIR" >&2; exit 2 ;;
esac
