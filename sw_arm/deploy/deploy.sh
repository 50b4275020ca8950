#!/usr/bin/env bash
# deploy.sh: copy psdrx to a MicroZed running Linux and start it (docs/deploy.md).
#
# usage: deploy.sh BOARD [--port N] [--identity KEY] [--prefix DIR] [--no-start]
#                  [--binary FILE] [--bitstream FILE] [--overlay FILE] [--config FILE]
#                  [--ssh-opt OPT]...
#   BOARD        user@host of the board (ssh/scp; key authentication)
#   --prefix     staging root on the target (default /). With a prefix other than / the files
#                land under it and nothing is loaded or started (for packaging and tests).
#   --no-start   copy only; do not load the bitstream / start the service.
# Installs: PREFIX/usr/local/bin/psdrx, PREFIX/lib/firmware/psdrx.bit.bin,
#   PREFIX/lib/firmware/psdrx-overlay.dtbo, PREFIX/etc/psdrx/config.json (kept if present
#   unless --config is given), PREFIX/etc/default/psdrx (kept if present),
#   PREFIX/etc/systemd/system/psdrx.service, psdrx-fpga.service,
#   PREFIX/usr/local/lib/psdrx/psdrx-fpga, PREFIX/usr/local/share/doc/psdrx/deploy.md.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
top=$(cd "$here/../.." && pwd)

board="" port=22 ident="" prefix="/" start=1 cfg="" cfg_given=0
binary="$top/build/arm/psdrx"
bitstream="$top/build/vivado/microzed7010/psdrx.bit.bin"
overlay="$top/build/dts/psdrx-overlay.dtbo"
ssh_opts=(-o BatchMode=yes -o ConnectTimeout=10)
die() { echo "deploy: error: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
    case "$1" in
    --port) port=$2; shift 2 ;;
    --identity) ident=$2; shift 2 ;;
    --prefix) prefix=$2; shift 2 ;;
    --no-start) start=0; shift ;;
    --binary) binary=$2; shift 2 ;;
    --bitstream) bitstream=$2; shift 2 ;;
    --overlay) overlay=$2; shift 2 ;;
    --config) cfg=$2; cfg_given=1; shift 2 ;;
    --ssh-opt) ssh_opts+=(-o "$2"); shift 2 ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    -*) die "unknown option $1" ;;
    *) [ -z "$board" ] || die "one BOARD only"; board=$1; shift ;;
    esac
done
[ -n "$board" ] || die "BOARD (user@host) is required: make deploy BOARD=root@microzed"
[ -n "$cfg" ] || cfg="$here/config.example.json"
case "$prefix" in /*) ;; *) die "--prefix must be an absolute path" ;; esac
prefix=${prefix%/}

[ -f "$binary" ] || die "ARM binary $binary missing: run make sw-arm"
file "$binary" 2>/dev/null | grep -q "ARM" || die "$binary is not an ARM executable"
[ -f "$bitstream" ] || die "bitstream $bitstream missing: run make bitstream (needs Vivado)"
[ -f "$overlay" ] || die "overlay $overlay missing: run make dtbo"
[ -f "$cfg" ] || die "config $cfg missing"
"$top/build/host/psdrx" solve --config "$cfg" --input /dev/null >/dev/null 2>&1 ||
    [ ! -x "$top/build/host/psdrx" ] || die "config $cfg does not load (see psdrx solve --config)"

[ -n "$ident" ] && ssh_opts+=(-i "$ident")
ssh_cmd=(ssh -p "$port" "${ssh_opts[@]}" "$board")
scp_cmd=(scp -q -P "$port" "${ssh_opts[@]}")

stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
install -D -m 0755 "$binary" "$stage/usr/local/bin/psdrx"
install -D -m 0644 "$bitstream" "$stage/lib/firmware/psdrx.bit.bin"
install -D -m 0644 "$overlay" "$stage/lib/firmware/psdrx-overlay.dtbo"
install -D -m 0644 "$here/psdrx.service" "$stage/etc/systemd/system/psdrx.service"
install -D -m 0644 "$here/psdrx-fpga.service" "$stage/etc/systemd/system/psdrx-fpga.service"
install -D -m 0755 "$here/psdrx-fpga" "$stage/usr/local/lib/psdrx/psdrx-fpga"
install -D -m 0644 "$top/docs/deploy.md" "$stage/usr/local/share/doc/psdrx/deploy.md"
install -D -m 0644 "$cfg" "$stage/usr/local/share/psdrx/config.json"
install -D -m 0644 "$here/default.env" "$stage/usr/local/share/psdrx/default.env"
(cd "$stage" && find . -type f | sort | xargs sha256sum) > "$stage.MANIFEST"
mv "$stage.MANIFEST" "$stage/usr/local/share/psdrx/MANIFEST"

echo "deploy: copying to $board:${prefix:-/} (port $port)"
"${ssh_cmd[@]}" "mkdir -p '$prefix/' && test -w '$prefix/'" || die "cannot write $prefix on $board"
tar -C "$stage" -cf - . | "${ssh_cmd[@]}" "tar -C '$prefix/' --no-same-owner -xf -"
# config and defaults: install unless already present (or --config was given)
"${ssh_cmd[@]}" "set -e; P='$prefix'; mkdir -p \"\$P/etc/psdrx\" \"\$P/etc/default\";
  if [ $cfg_given = 1 ] || [ ! -e \"\$P/etc/psdrx/config.json\" ]; then
    cp \"\$P/usr/local/share/psdrx/config.json\" \"\$P/etc/psdrx/config.json\"; fi;
  if [ ! -e \"\$P/etc/default/psdrx\" ]; then
    cp \"\$P/usr/local/share/psdrx/default.env\" \"\$P/etc/default/psdrx\"; fi;
  cd \"\$P\" && sha256sum --quiet -c usr/local/share/psdrx/MANIFEST"
echo "deploy: files verified on the target (sha256 manifest)"

if [ "$prefix" != "" ] || [ $start = 0 ]; then
    echo "deploy: staged under $prefix; not loading the bitstream or starting the service"
    exit 0
fi
"${ssh_cmd[@]}" "set -e; systemctl daemon-reload;
  systemctl enable psdrx-fpga.service psdrx.service;
  systemctl restart psdrx-fpga.service; systemctl restart psdrx.service;
  sleep 1; systemctl --no-pager --lines=5 status psdrx.service"
echo "deploy: psdrx is running on $board (journalctl -u psdrx)"
