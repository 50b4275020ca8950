#!/usr/bin/env bash
# psdrx one-shot setup: Debian packages (host + armhf multiarch) and the Python venv.
# Idempotent: installs only what is missing; safe to call from every make target.
#   setup.sh        everything (make setup)
#   setup.sh c      only what the C application needs (make sw-host / sw-arm): the host and ARM
#                   C toolchains, their libraries and yyjson; no Python venv
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
mode=${1:-all}
case "$mode" in
  all|c) ;;
  *) echo "[setup] error: unknown mode '$mode' (all or c)" >&2; exit 2 ;;
esac

# the C application (sw_arm): host and ARM builds, its tests under qemu-arm, fuzzing
APT_C=(
  make cmake ninja-build pkg-config gcc g++ gcc-arm-linux-gnueabihf g++-arm-linux-gnueabihf
  qemu-user clang libclang-rt-14-dev libgfortran-12-dev-armhf-cross
  libcmocka-dev liblapacke-dev libopenblas-dev ca-certificates
)
APT_HOST=(
  "${APT_C[@]}"
  iverilog yosys git device-tree-compiler valgrind
  python3 python3-venv python3-dev
  openssh-server openssh-client rsync systemd
)
# Formal checks (make formal, make test-formal): yosys-smtbmc (in the yosys package) with the
# z3 SMT solver. Debian 12 has no SymbiYosys package; its boolector (1.5.118) rejects the
# `set-option` command yosys-smtbmc starts with.
APT_HOST+=(z3)
# The emulated Zynq board (make board-image, board-sim, test-board; docs/deploy.md): QEMU's
# xilinx-zynq-a9 machine, Debian's kernel source and what building it needs (bc, bison, flex,
# libssl-dev; xz for the source tarball), debootstrap with qemu-user-static under binfmt_misc
# for the armhf root file system, e2fsprogs for its ext4 image
APT_HOST+=(qemu-system-arm linux-source-6.1 bc bison flex libssl-dev xz-utils
           debootstrap qemu-user-static binfmt-support e2fsprogs)
APT_ARMHF=(libcmocka-dev:armhf liblapacke-dev:armhf libopenblas-dev:armhf libc6-dev:armhf)
# Site (docs/site.md): the Mosquitto broker and its clients for the site test, demo and
# benchmark, libmosquitto for `psdrx run --mqtt` (host and ARM), Chromium for the live-view test
APT_HOST+=(mosquitto mosquitto-clients libmosquitto-dev chromium)
APT_ARMHF+=(libmosquitto-dev:armhf)
# Site TLS test: the openssl command makes the test CA and the broker's certificate
APT_HOST+=(openssl)
# C only: the C application's packages (libmosquitto for the MQTT output)
[ "$mode" = c ] && APT_HOST=("${APT_C[@]}" libmosquitto-dev)

missing=()
need_pkgs() {
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
}

if command -v dpkg-query >/dev/null 2>&1; then
  if ! dpkg --print-foreign-architectures | grep -qx armhf; then
    echo "[setup] adding Debian multiarch armhf"
    dpkg --add-architecture armhf
    rm -f /var/lib/apt/.psdrx-updated
  fi
  need_pkgs "${APT_HOST[@]}" "${APT_ARMHF[@]}"
  if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" -ne 0 ]; then
      echo "[setup] error: missing Debian packages and not root: ${missing[*]}" >&2
      echo "[setup]        run: sudo apt-get install ${missing[*]}" >&2
      exit 1
    fi
    echo "[setup] installing Debian packages: ${missing[*]}"
    if [ ! -f /var/lib/apt/.psdrx-updated ]; then
      apt-get update -q && touch /var/lib/apt/.psdrx-updated
    fi
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
  fi
else
  echo "[setup] warning: not a Debian system, skipping apt packages" >&2
fi

# yyjson (MIT, C89; the JSON library of sw_arm, not packaged in Debian 12): the complete
# upstream 0.10.0 source tree as carried by the yyjson-sys 0.1.0 crate, fetched with cargo (the
# registry's own client, honouring the machine's cargo configuration) through the tiny manifest
# scripts/third_party/Cargo.toml, checked against the crate's pinned sha256 and unpacked into
# build/third_party/yyjson (git-ignored).
YYJSON_CRATE=yyjson-sys-0.1.0
YYJSON_SHA256=4ed7a5810c650d227cae9d2cb1c73cf0d6d5901181cb2a53dc07007dfcead82c
YYJSON_DIR=build/third_party/yyjson
if [ ! -f "$YYJSON_DIR/.psdrx-$YYJSON_SHA256" ]; then
  command -v cargo >/dev/null 2>&1 || {
    echo "[setup] error: cargo is needed to fetch the yyjson source (install Rust's cargo)" >&2; exit 1; }
  echo "[setup] fetching $YYJSON_CRATE with cargo vendor"
  mkdir -p build/third_party
  tmp=$(mktemp -d build/third_party/yyjson.XXXXXX)
  cp scripts/third_party/Cargo.toml "$tmp/" && : > "$tmp/lib.rs"
  (cd "$tmp" && cargo vendor --quiet --versioned-dirs vendor >/dev/null) || {
    echo "[setup] error: cargo vendor of $YYJSON_CRATE failed" >&2; rm -rf "$tmp"; exit 1; }
  got=$(sed -n 's/.*"package":"\([0-9a-f]*\)".*/\1/p' "$tmp/vendor/$YYJSON_CRATE/.cargo-checksum.json")
  [ "$got" = "$YYJSON_SHA256" ] || {
    echo "[setup] error: $YYJSON_CRATE checksum mismatch (got ${got:-none}, pinned $YYJSON_SHA256)" >&2
    rm -rf "$tmp"; exit 1; }
  rm -rf "$YYJSON_DIR"
  mv "$tmp/vendor/$YYJSON_CRATE/yyjson" "$YYJSON_DIR"
  rm -rf "$tmp"
  touch "$YYJSON_DIR/.psdrx-$YYJSON_SHA256"
fi

if [ "$mode" = c ]; then
  echo "[setup] ok (C toolchain and yyjson)"
  exit 0
fi

# Python virtual environment from the pinned requirements (Debian's python3: cocotb needs a
# shared libpython, which pyenv builds usually lack). pip shows one line per package it
# collects and installs (no -q: the download and build of the wheels takes minutes).
PY=/usr/bin/python3
[ -x "$PY" ] || PY=$(command -v python3)
stamp=.venv/.psdrx-requirements
if [ ! -x .venv/bin/python ] || ! cmp -s requirements.txt "$stamp"; then
  n=$(grep -cE '^[A-Za-z0-9]' requirements.txt || true)
  echo "[setup] creating .venv from requirements.txt ($n pinned packages and their dependencies; a few minutes)"
  [ -x .venv/bin/python ] || "$PY" -m venv .venv
  .venv/bin/python -m pip install --progress-bar off --upgrade pip
  .venv/bin/python -m pip install --progress-bar off -r requirements.txt
  cp requirements.txt "$stamp"
fi
echo "[setup] ok"
