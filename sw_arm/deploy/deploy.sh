#!/usr/bin/env bash
# deploy.sh: copy psdrx to a MicroZed running Linux and start it (docs/deploy.md).
#
# usage: deploy.sh BOARD [--port N] [--identity KEY] [--prefix DIR] [--no-start]
#                  [--binary FILE] [--bitstream FILE] [--overlay FILE] [--no-bitstream]
#                  [--config FILE] [--ssh-opt OPT]... | deploy.sh BOARD --uninstall [...]
#   BOARD          [user@]host[:port] of the board (ssh/scp; key authentication)
#   --prefix       root of the target file system (default /). With a prefix other than / the
#                  files land under it and nothing is loaded or started (images, tests).
#   --no-start     copy only; do not load the bitstream / start the service.
#   --no-bitstream the application alone: no bitstream, no overlay (the PL is loaded another
#                  way, e.g. from BOOT.BIN; psdrx-fpga.service then skips itself).
#   --uninstall    stop and disable the units and remove every file a deploy installed
#                  (the MANIFEST's list, the config and /etc/default/psdrx); the system user
#                  psdrx stays (Debian's policy for system users).
# Installs: PREFIX/usr/local/bin/psdrx, PREFIX/lib/firmware/psdrx.bit.bin,
#   PREFIX/lib/firmware/psdrx-overlay.dtbo, PREFIX/etc/psdrx/config.json (kept if present
#   unless --config is given), PREFIX/etc/default/psdrx (kept if present),
#   PREFIX/etc/systemd/system/psdrx.service, psdrx-fpga.service,
#   PREFIX/etc/udev/rules.d/60-psdrx-uio.rules, PREFIX/usr/local/lib/sysusers.d/psdrx.conf
#   (the system user psdrx, created with systemd-sysusers), PREFIX/usr/local/lib/psdrx/psdrx-fpga,
#   PREFIX/usr/local/share/doc/psdrx/deploy.md.
# Existing directories on the target keep their owner and mode (files are unpacked with
# --no-overwrite-dir, the archive holds no "." entry); new ones are created 0755.
set -euo pipefail
umask 022
here=$(cd "$(dirname "$0")" && pwd)
top=$(cd "$here/../.." && pwd)

board="" port=22 ident="" prefix="/" start=1 cfg="" cfg_given=0 fpga=1 uninstall=0
binary="$top/build/arm/psdrx"
bitstream="$top/build/vivado/microzed7010/psdrx.bit.bin"
overlay="$top/build/dts/psdrx-overlay.dtbo"
ssh_opts=(-o BatchMode=yes -o ConnectTimeout=10)
die() { echo "deploy: error: $*" >&2; exit 1; }
# one word for the remote POSIX shell: single quotes, a ' inside as '\''
shq() { printf "'%s'" "$(printf '%s' "$1" | sed "s/'/'\\\\''/g")"; }

while [ $# -gt 0 ]; do
    case "$1" in
    --port) port=$2; shift 2 ;;
    --identity) ident=$2; shift 2 ;;
    --prefix) prefix=$2; shift 2 ;;
    --no-start) start=0; shift ;;
    --binary) binary=$2; shift 2 ;;
    --bitstream) bitstream=$2; shift 2 ;;
    --overlay) overlay=$2; shift 2 ;;
    --no-bitstream) fpga=0; shift ;;
    --uninstall) uninstall=1; shift ;;
    --config) cfg=$2; cfg_given=1; shift 2 ;;
    --ssh-opt) ssh_opts=(-o "$2" "${ssh_opts[@]}"); shift 2 ;;  # first wins in ssh: before the defaults
    -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
    -*) die "unknown option $1" ;;
    *) [ -z "$board" ] || die "one BOARD only"; board=$1; shift ;;
    esac
done
[ -n "$board" ] || die "BOARD (user@host) is required: make deploy BOARD=root@microzed"
# user@host:PORT (one colon, digits after it: not an IPv6 address) names the ssh port
if [[ "$board" =~ ^(([A-Za-z0-9._][A-Za-z0-9._-]*@)?[A-Za-z0-9._-]+):([0-9]{1,5})$ ]]; then
    board=${BASH_REMATCH[1]} port=${BASH_REMATCH[3]}
fi
# BOARD goes to ssh as its destination: [user@]host, no option (-...), no shell syntax
board_re='^([A-Za-z0-9._][A-Za-z0-9._-]*@)?[][A-Za-z0-9._:%][][A-Za-z0-9._:%-]*$'
[[ "$board" =~ $board_re ]] ||
    die "BOARD \"$board\" is not [user@]host (letters, digits, . _ - : %, [IPv6])"
[[ "$port" =~ ^[0-9]{1,5}$ ]] || die "--port must be a number"
[ -n "$cfg" ] || cfg="$here/config.example.json"
case "$prefix" in /*) ;; *) die "--prefix must be an absolute path" ;; esac
[[ "$prefix" != *[[:cntrl:]]* ]] || die "--prefix must not contain control characters"
prefix=${prefix%/}

[ -n "$ident" ] && ssh_opts+=(-i "$ident")
ssh_cmd=(ssh -p "$port" "${ssh_opts[@]}" "$board")

if [ $uninstall = 1 ]; then
    P=$(shq "${prefix:-/}")
    echo "deploy: removing psdrx from $board:${prefix:-/} (port $port)"
    "${ssh_cmd[@]}" "set -e; P=$P; M=\"\$P/usr/local/share/psdrx/MANIFEST\";
      [ -f \"\$M\" ] || { echo 'deploy: psdrx is not installed there (no MANIFEST)' >&2; exit 1; };
      if [ \"\$P\" = / ]; then
        systemctl disable --now psdrx.service psdrx-fpga.service 2>/dev/null || true; fi;
      cd \"\$P\";
      sed 's/^[0-9a-f]*  //' usr/local/share/psdrx/MANIFEST | while IFS= read -r f; do
        rm -f -- \"\$f\"; done;
      rm -f -- usr/local/share/psdrx/MANIFEST etc/psdrx/config.json etc/default/psdrx;
      for d in usr/local/share/psdrx usr/local/share/doc/psdrx usr/local/lib/psdrx etc/psdrx; do
        rmdir -- \"\$d\" 2>/dev/null || true; done;
      if [ \"\$P\" = / ]; then systemctl daemon-reload; udevadm control --reload || true; fi"
    echo "deploy: psdrx removed from $board (the system user psdrx is kept)"
    exit 0
fi

[ -f "$binary" ] || die "ARM binary $binary missing: run make sw-arm"
file "$binary" 2>/dev/null | grep -q "ARM" || die "$binary is not an ARM executable"
if [ $fpga = 1 ]; then
    [ -f "$bitstream" ] || die "bitstream $bitstream missing: run make bitstream (needs Vivado)" \
        "or deploy the application alone (make deploy-app / --no-bitstream)"
    [ -f "$overlay" ] || die "overlay $overlay missing: run make dtbo"
fi
[ -f "$cfg" ] || die "config $cfg missing"
"$top/build/host/psdrx" solve --config "$cfg" --input /dev/null >/dev/null 2>&1 ||
    [ ! -x "$top/build/host/psdrx" ] || die "config $cfg does not load (see psdrx solve --config)"

stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
install -D -m 0755 "$binary" "$stage/usr/local/bin/psdrx"
if [ $fpga = 1 ]; then
    install -D -m 0644 "$bitstream" "$stage/lib/firmware/psdrx.bit.bin"
    install -D -m 0644 "$overlay" "$stage/lib/firmware/psdrx-overlay.dtbo"
fi
install -D -m 0644 "$here/psdrx.service" "$stage/etc/systemd/system/psdrx.service"
install -D -m 0644 "$here/psdrx-fpga.service" "$stage/etc/systemd/system/psdrx-fpga.service"
install -D -m 0644 "$here/60-psdrx-uio.rules" "$stage/etc/udev/rules.d/60-psdrx-uio.rules"
install -D -m 0644 "$here/psdrx.sysusers" "$stage/usr/local/lib/sysusers.d/psdrx.conf"
install -D -m 0755 "$here/psdrx-fpga" "$stage/usr/local/lib/psdrx/psdrx-fpga"
install -D -m 0644 "$top/docs/deploy.md" "$stage/usr/local/share/doc/psdrx/deploy.md"
install -D -m 0644 "$cfg" "$stage/usr/local/share/psdrx/config.json"
install -D -m 0644 "$here/default.env" "$stage/usr/local/share/psdrx/default.env"
(cd "$stage" && find . -type f | sort | xargs sha256sum) > "$stage.MANIFEST"
mv "$stage.MANIFEST" "$stage/usr/local/share/psdrx/MANIFEST"

P=$(shq "${prefix:-/}")
echo "deploy: copying to $board:${prefix:-/} (port $port)"
"${ssh_cmd[@]}" "mkdir -p -- $P && test -w $P" || die "cannot write ${prefix:-/} on $board"
# the top-level entries only (no "." whose mode would land on the prefix), and existing
# directories keep their metadata on the target
(cd "$stage" && tar -cf - -- *) |
    "${ssh_cmd[@]}" "tar -C $P --no-same-owner --no-overwrite-dir -xf -"
# config and defaults: install unless already present (or --config was given); the service
# user (systemd-sysusers, useradd where it is missing); the mount point fpgautil uses
"${ssh_cmd[@]}" "set -e; P=$P; mkdir -p \"\$P/etc/psdrx\" \"\$P/etc/default\" \"\$P/configfs\";
  if [ $cfg_given = 1 ] || [ ! -e \"\$P/etc/psdrx/config.json\" ]; then
    cp \"\$P/usr/local/share/psdrx/config.json\" \"\$P/etc/psdrx/config.json\"; fi;
  if [ ! -e \"\$P/etc/default/psdrx\" ]; then
    cp \"\$P/usr/local/share/psdrx/default.env\" \"\$P/etc/default/psdrx\"; fi;
  if command -v systemd-sysusers >/dev/null 2>&1; then
    systemd-sysusers --root=\"\$P\" \"\$P/usr/local/lib/sysusers.d/psdrx.conf\";
  elif ! grep -q '^psdrx:' \"\$P/etc/passwd\" 2>/dev/null; then
    useradd --root \"\$P\" --system --user-group --no-create-home --home-dir /nonexistent \
      --shell /usr/sbin/nologin psdrx; fi;
  cd \"\$P\" && sha256sum --quiet -c usr/local/share/psdrx/MANIFEST"
echo "deploy: files verified on the target (sha256 manifest); service user psdrx present"

if [ "$prefix" != "" ] || [ $start = 0 ]; then
    echo "deploy: staged under ${prefix:-/}; not loading the bitstream or starting the service"
    exit 0
fi
"${ssh_cmd[@]}" "set -e; systemctl daemon-reload;
  udevadm control --reload; udevadm trigger --subsystem-match=uio || true;
  systemctl enable psdrx-fpga.service psdrx.service;
  systemctl reset-failed psdrx.service || true;
  systemctl restart psdrx-fpga.service; systemctl restart psdrx.service;
  sleep 1; systemctl --no-pager --lines=5 status psdrx.service || true"
# the files are in place and the service is started: a service that cannot reach its PL yet
# is restarted by systemd (bounded, docs/deploy.md); say which state it is in, the deploy
# itself succeeded
if "${ssh_cmd[@]}" "systemctl is-active --quiet psdrx.service"; then
    echo "deploy: psdrx is running on $board (journalctl -u psdrx)"
else
    echo "deploy: installed on $board; psdrx.service is not running yet (systemd restarts it;" \
         "journalctl -u psdrx says why)"
fi
