#!/usr/bin/env bash
# test_deploy.sh: deploy over ssh to a real sshd on loopback into a staging root, then check
# what arrived (sha256, modes, the ARM binary runs under qemu-arm, config loads) and that the
# systemd units pass `systemd-analyze verify`. Starts and stops its own sshd (by pid).
# usage: test_deploy.sh BUILD_DIR   (BUILD_DIR/arm/psdrx, BUILD_DIR/host/psdrx must exist)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$(cd "$1" && pwd)
work=$(mktemp -d /tmp/psdrx-deploy-XXXXXX)
sshd_pid=""
cleanup() {
    [ -n "$sshd_pid" ] && kill "$sshd_pid" 2>/dev/null || true
    rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "test_deploy: FAIL: $*" >&2; [ -f "$work/sshd.log" ] && tail -5 "$work/sshd.log" >&2; exit 1; }

ssh-keygen -q -t ed25519 -N "" -f "$work/host_key"
ssh-keygen -q -t ed25519 -N "" -f "$work/client_key"
cp "$work/client_key.pub" "$work/authorized_keys"
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
user=$(id -un)
cat > "$work/sshd_config" <<CFG
Port $port
ListenAddress 127.0.0.1
HostKey $work/host_key
AuthorizedKeysFile $work/authorized_keys
PasswordAuthentication no
KbdInteractiveAuthentication no
PermitRootLogin prohibit-password
StrictModes no
UsePAM no
PidFile $work/sshd.pid
AllowUsers $user
CFG
mkdir -p /run/sshd 2>/dev/null || true
/usr/sbin/sshd -D -E "$work/sshd.log" -f "$work/sshd_config" &
sshd_pid=$!
for i in $(seq 50); do
    (echo > "/dev/tcp/127.0.0.1/$port") 2>/dev/null && break
    sleep 0.1
done

# stand-ins for the Vivado outputs (the real ones need Vivado; the deploy path is the same)
head -c 4096 /dev/urandom > "$work/psdrx.bit.bin"
if [ -f "$here/../../dts/psdrx-overlay.dts" ] && command -v dtc >/dev/null; then
    dtc -q -@ -I dts -O dtb -o "$work/overlay.dtbo" "$here/../../dts/psdrx-overlay.dts"
else
    head -c 512 /dev/urandom > "$work/overlay.dtbo"
fi
root="$work/staging"
"$here/deploy.sh" "$user@127.0.0.1" --port "$port" --identity "$work/client_key" \
    --ssh-opt StrictHostKeyChecking=no --ssh-opt UserKnownHostsFile=/dev/null \
    --ssh-opt LogLevel=ERROR --prefix "$root" \
    --binary "$build/arm/psdrx" --bitstream "$work/psdrx.bit.bin" --overlay "$work/overlay.dtbo" \
    || fail "deploy.sh failed"

check_same() { cmp -s "$1" "$2" || fail "$2 differs from $1"; }
check_same "$build/arm/psdrx" "$root/usr/local/bin/psdrx"
check_same "$work/psdrx.bit.bin" "$root/lib/firmware/psdrx.bit.bin"
check_same "$work/overlay.dtbo" "$root/lib/firmware/psdrx-overlay.dtbo"
check_same "$here/config.example.json" "$root/etc/psdrx/config.json"
check_same "$here/psdrx.service" "$root/etc/systemd/system/psdrx.service"
check_same "$here/psdrx-fpga.service" "$root/etc/systemd/system/psdrx-fpga.service"
check_same "$here/default.env" "$root/etc/default/psdrx"
[ -x "$root/usr/local/bin/psdrx" ] || fail "psdrx not executable"
[ -x "$root/usr/local/lib/psdrx/psdrx-fpga" ] || fail "psdrx-fpga not executable"
qemu-arm -cpu cortex-a9 "$root/usr/local/bin/psdrx" --version | grep -q "^psdrx " ||
    fail "deployed ARM binary does not run under qemu-arm"
echo '{"t": 0, "agent": 1, "v": [1, 1, 1, 1]}' |
    qemu-arm -cpu cortex-a9 "$root/usr/local/bin/psdrx" solve --config "$root/etc/psdrx/config.json" |
    grep -q '"status": "ok"' || fail "deployed config does not solve"

# a second deploy keeps a config edited on the target
echo '{"edited": true}' > "$work/marker"
python3 - "$root/etc/psdrx/config.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1])); c["plane"] = [0, 0, 1, -1234.5]
json.dump(c, open(sys.argv[1], "w"))
PY
"$here/deploy.sh" "$user@127.0.0.1" --port "$port" --identity "$work/client_key" \
    --ssh-opt StrictHostKeyChecking=no --ssh-opt UserKnownHostsFile=/dev/null \
    --ssh-opt LogLevel=ERROR --prefix "$root" \
    --binary "$build/arm/psdrx" --bitstream "$work/psdrx.bit.bin" --overlay "$work/overlay.dtbo" \
    >/dev/null || fail "second deploy failed"
grep -q -- "-1234.5" "$root/etc/psdrx/config.json" || fail "redeploy overwrote the board's config"

# systemd units: verify against a copy of the staging root (ExecStart binaries resolved there)
# plus the host's system units (sysinit.target, network-online.target, ...)
vroot="$work/verify-root"
cp -a "$root" "$vroot"
mkdir -p "$vroot/usr/lib/systemd"
cp -a /usr/lib/systemd/system "$vroot/usr/lib/systemd/"
out=$(SYSTEMD_LOG_LEVEL=warning systemd-analyze verify --root="$vroot" \
    /etc/systemd/system/psdrx.service /etc/systemd/system/psdrx-fpga.service 2>&1) ||
    fail "systemd-analyze verify: $out"
if echo "$out" | grep -i -E "psdrx.*(invalid|unknown|not executable|fail)" >/dev/null; then
    fail "systemd-analyze verify reported: $out"
fi
# a missing bitstream is a clear error, not a partial deploy
if "$here/deploy.sh" "$user@127.0.0.1" --port "$port" --prefix "$work/x" \
    --bitstream /nonexistent.bit.bin 2>"$work/err"; then
    fail "deploy without bitstream succeeded"
fi
grep -q "make bitstream" "$work/err" || fail "missing bitstream message: $(cat "$work/err")"
echo "test_deploy: OK (ssh to 127.0.0.1:$port, staged $(find "$root" -type f | wc -l) files, units verified)"
