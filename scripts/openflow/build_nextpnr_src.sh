#!/usr/bin/env bash
# Fallback for the open flow's toolchain: builds nextpnr-himbaechel-xilinx (xc7z010 only) and
# its chip database from Debian's source package of the version pinned in packages.lock, for
# when that binary has left Debian's unstable suite (setup_open.sh exits 3).
#
#   scripts/openflow/build_nextpnr_src.sh <cache-dir> [jobs]     (make setup-open-src)
#
# How: a deb-src line for unstable added to the private APT_CONFIG that setup_open.sh writes
# (<cache-dir>/apt; the system's apt setup untouched) -> apt-get update -> apt-get source
# --download-only nextpnr=<pinned source version> (the .dsc is checked by apt against the
# signed Sources index) -> dpkg-source -x -> cmake -DARCH=himbaechel -DHIMBAECHEL_UARCH=xilinx
# -DHIMBAECHEL_XILINX_DEVICES=xc7z010 against Debian 12's compiler, boost and eigen ->
# nextpnr-himbaechel-xilinx and chipdb-xc7z010.bin (generated from the Project X-Ray database
# of the prjxray-database pin, which setup_open.sh must have unpacked) in <cache-dir>/src/.
# Each step's wall and CPU seconds go to <cache-dir>/src/times.txt.
#
# Exit codes: 0 ok; 2 usage; 3 the pinned source version is gone from the suite; 4 other failure.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
lock="$here/packages.lock"
[ $# -ge 1 ] && [ $# -le 2 ] || { echo "usage: $0 <cache-dir> [jobs]" >&2; exit 2; }
cache=$(cd "$1" && pwd) || { echo "build_nextpnr_src: error: no cache dir '$1'" >&2; exit 2; }
jobs=${2:-2}
a="$cache/apt"
[ -f "$a/apt.conf" ] || { echo "build_nextpnr_src: error: $a/apt.conf missing: run setup_open.sh $cache first" >&2; exit 4; }
db="$cache/root/usr/share/prjxray/database"
[ -d "$db/zynq7" ] || { echo "build_nextpnr_src: error: Project X-Ray database missing in $db (setup_open.sh)" >&2; exit 4; }

# binary version 0.11.1+dfsg-5+b1 is a binNMU of source version 0.11.1+dfsg-5
binver=$(awk '$1=="nextpnr-himbaechel-xilinx"{print $2}' "$lock")
[ -n "$binver" ] || { echo "build_nextpnr_src: error: no nextpnr-himbaechel-xilinx pin in $lock" >&2; exit 4; }
srcver=${binver%+b[0-9]*}
upver=${srcver%-*}; upver=${upver#*:}

# Debian 12 build dependencies (compiler, cmake, boost, eigen, python for the chipdb generator)
deps=(g++ cmake ninja-build python3 libboost-filesystem-dev libboost-program-options-dev
      libboost-iostreams-dev libboost-thread-dev libboost-system-dev libeigen3-dev dpkg-dev)
missing=()
for p in "${deps[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "build_nextpnr_src: installing Debian 12 build dependencies: ${missing[*]}"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q -o DPkg::Lock::Timeout=900 \
        --no-install-recommends "${missing[@]}" || {
        echo "build_nextpnr_src: error: apt-get install ${missing[*]} failed" >&2; exit 4; }
fi

src="$cache/src"
mkdir -p "$src"
times="$src/times.txt"
step() {  # name command...: runs it, appends "name wall_s user_s sys_s" to times.txt
    local name=$1; shift
    local t0; t0=$(date +%s)
    echo "build_nextpnr_src: $name"
    /usr/bin/time -f "%U %S" -o "$src/.t" "$@" > "$src/$name.log" 2>&1 || {
        echo "build_nextpnr_src: error: step '$name' failed, see $src/$name.log" >&2; tail -5 "$src/$name.log" >&2; exit 4; }
    echo "$name $(( $(date +%s) - t0 )) $(cat "$src/.t")" >> "$times"
}
: > "$times"

export APT_CONFIG="$a/apt.conf"
uri=$(awk '$1=="deb"{print $3; exit}' "$a/etc/sources.list")
keyring=$(sed -n 's/.*signed-by=\([^] ]*\).*/\1/p' "$a/etc/sources.list" | head -1)
echo "deb-src [signed-by=$keyring] $uri unstable main" > "$a/etc/sources.list.d/psdrx-src.list"
# gpgv named directly: apt-key's own search for it writes to /dev/null as the _apt user
step apt-update apt-get -q update -o Apt::Key::gpgvcommand=/usr/bin/gpgv
cd "$src"
apt-get -q source --download-only "nextpnr=$srcver" > "$src/apt-source.log" 2>&1 || {
    echo "build_nextpnr_src: error: source nextpnr $srcver is no longer in Debian unstable" \
         "(now: $(apt-cache showsrc nextpnr 2>/dev/null | awk '/^Version:/{print $2; exit}'); log $src/apt-source.log)" >&2
    exit 3; }
rm -rf "nextpnr-$upver"
step unpack dpkg-source -x "nextpnr_${srcver#*:}.dsc" "nextpnr-$upver"

b="$src/build"
rm -rf "$b"
# the chip database is generated from the database directory of the prjxray-database pin
step configure cmake -S "nextpnr-$upver" -B "$b" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DARCH=himbaechel -DHIMBAECHEL_UARCH=xilinx -DHIMBAECHEL_XILINX_DEVICES=xc7z010 \
    -DHIMBAECHEL_PRJXRAY_DB="$db" -DXilinxChipdb_Python3_EXECUTABLE=/usr/bin/python3 \
    -DBUILD_GUI=OFF -DBUILD_PYTHON=OFF -DUSE_OPENMP=OFF
step compile ninja -C "$b" -j "$jobs" nextpnr-himbaechel
step chipdb ninja -C "$b" -j "$jobs" nextpnr-himbaechel-xilinx-chipdb
chipdb=$(find "$b" -name 'chipdb-xc7z010.bin' | head -1)
[ -n "$chipdb" ] || { echo "build_nextpnr_src: error: no chipdb-xc7z010.bin under $b" >&2; exit 4; }
"$b/nextpnr-himbaechel" --version
if cmp -s "$chipdb" "$cache/chipdb-xc7z010.bin"; then
    echo "build_nextpnr_src: $chipdb is byte-identical to the packaged chipdb"
fi
echo "build_nextpnr_src: done; times (step wall_s user_s sys_s) in $times:"
cat "$times"
