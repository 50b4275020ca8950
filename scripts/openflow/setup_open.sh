#!/usr/bin/env bash
# Installs the open FPGA flow's tools (nextpnr-himbaechel-xilinx 0.11.1 + its xc7z010 chip
# database, Project X-Ray's xc7frames2bit/bitread + database) into a private prefix, pinned by
# version and sha256 (scripts/openflow/packages.lock). The system's apt setup is untouched.
#
#   scripts/openflow/setup_open.sh <cache-dir>        (make setup-open runs exactly this)
#
# How: a private APT_CONFIG (own sources list naming Debian's unstable suite on the mirror the
# system already uses, own state/cache dirs under <cache-dir>/apt) -> apt-get update ->
# apt-get download NAME=VERSION for every pinned package -> sha256 check against the lock ->
# dpkg-deb -x into <cache-dir>/root -> wrappers in <cache-dir>/bin that start each binary with
# that suite's own ld-linux and library path (the tools need a newer libc/libstdc++ than
# Debian 12 has). A second run with the same lock reuses the cache and touches no network.
#
# Exit codes: 0 ok; 2 usage; 3 a pinned package is gone from the suite or its checksum
# differs (the message names it; see docs/board_guide.md "Open flow toolchain" for the
# fallback: build nextpnr 0.11.1 from the pinned Debian source package); 4 other failure.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
lock="$here/packages.lock"
[ $# -eq 1 ] || { echo "usage: $0 <cache-dir>" >&2; exit 2; }
cache=$1
mkdir -p "$cache" || { echo "setup_open: error: cannot create cache dir '$cache'" >&2; exit 4; }
cache=$(cd "$cache" && pwd)
debs="$cache/debs"
root="$cache/root"
bin="$cache/bin"
stamp="$cache/.installed"
mkdir -p "$debs"

lock_sum=$(sha256sum "$lock" | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$lock_sum" ] && [ -x "$bin/nextpnr-xilinx" ]; then
    echo "setup_open: toolchain present in $cache (lock $lock_sum)"
    exit 0
fi

# --------------------------------------------------------------- pinned package list
mapfile -t pins < <(grep -vE '^\s*(#|$)' "$lock")
[ ${#pins[@]} -gt 0 ] || { echo "setup_open: error: $lock lists no package" >&2; exit 4; }

deb_name() {  # name version arch -> file name apt-get download writes (epoch ':' as %3a)
    echo "${1}_${2//:/%3a}_${3}.deb"
}
sha_ok() {    # file sha256
    [ -f "$1" ] && [ "$(sha256sum "$1" | cut -d' ' -f1)" = "$2" ]
}

missing=()
for p in "${pins[@]}"; do
    read -r name ver arch sum <<<"$p"
    sha_ok "$debs/$(deb_name "$name" "$ver" "$arch")" "$sum" || missing+=("$p")
done

# --------------------------------------------------------------- download what is missing
if [ ${#missing[@]} -gt 0 ]; then
    # the Debian mirror the system already uses (first deb URI of its own suite)
    uri=""
    if [ -f /etc/apt/sources.list.d/debian.sources ]; then
        uri=$(awk '/^URIs:/{u=$2} /^Suites:/{ if ($0 !~ /security/) {print u; exit} }' \
              /etc/apt/sources.list.d/debian.sources)
    fi
    if [ -z "$uri" ] && [ -f /etc/apt/sources.list ]; then
        uri=$(awk '$1=="deb" && $0 !~ /security/ {for(i=2;i<=NF;i++) if ($i ~ /^[a-z]+:\/\//) {print $i; exit}}' \
              /etc/apt/sources.list)
    fi
    [ -n "$uri" ] || { echo "setup_open: error: no Debian mirror found in /etc/apt/sources.list{,.d/debian.sources}" >&2; exit 4; }
    keyring=/usr/share/keyrings/debian-archive-keyring.gpg
    [ -f "$keyring" ] || { echo "setup_open: error: $keyring missing (apt-get install debian-archive-keyring)" >&2; exit 4; }

    a="$cache/apt"
    mkdir -p "$a/state/lists/partial" "$a/cache/archives/partial" "$a/etc/sources.list.d" \
             "$a/etc/preferences.d"
    : > "$a/state/status"
    echo "deb [signed-by=$keyring] $uri unstable main" > "$a/etc/sources.list"
    cat > "$a/apt.conf" <<EOF
Dir::State "$a/state";
Dir::State::status "$a/state/status";
Dir::Cache "$a/cache";
Dir::Etc::SourceList "$a/etc/sources.list";
Dir::Etc::SourceParts "$a/etc/sources.list.d";
Dir::Etc::Preferences "$a/etc/preferences";
Dir::Etc::PreferencesParts "$a/etc/preferences.d";
APT::Architecture "amd64";
APT::Architectures { "amd64"; };
Acquire::Languages "none";
Acquire::IndexTargets::deb::DEP-11::DefaultEnabled "false";
Acquire::IndexTargets::deb::DEP-11-icons::DefaultEnabled "false";
Acquire::IndexTargets::deb::DEP-11-icons-small::DefaultEnabled "false";
EOF
    export APT_CONFIG="$a/apt.conf"
    echo "setup_open: apt-get update (private config $APT_CONFIG, suite unstable)"
    # gpgv named directly: apt-key's own search for it writes to /dev/null as the _apt user,
    # which fails where /dev/null is not world-writable
    apt-get -q update -o Apt::Key::gpgvcommand=/usr/bin/gpgv >"$cache/apt-update.log" 2>&1 || {
        echo "setup_open: error: apt-get update failed, see $cache/apt-update.log" >&2; exit 4; }
    specs=()
    for p in "${missing[@]}"; do
        read -r name ver arch sum <<<"$p"
        specs+=("$name:$arch=$ver")
    done
    echo "setup_open: apt-get download ${#specs[@]} pinned packages"
    if ! (cd "$debs" && apt-get -q download "${specs[@]}" >"$cache/apt-download.log" 2>&1); then
        echo "setup_open: error: a pinned package is no longer in Debian unstable:" >&2
        for p in "${missing[@]}"; do
            read -r name ver arch sum <<<"$p"
            cand=$(apt-cache policy "$name" 2>/dev/null | awk '/Candidate:/{print $2}')
            [ -f "$debs/$(deb_name "$name" "$ver" "$arch")" ] ||
                echo "  $name $ver (unstable now has: ${cand:-nothing})" >&2
        done
        echo "  (log: $cache/apt-download.log). Update scripts/openflow/packages.lock to the" >&2
        echo "  suite's versions (re-run the trim in docs/board_guide.md) or build nextpnr from" >&2
        echo "  the pinned source package (docs/board_guide.md, 'Open flow toolchain')." >&2
        exit 3
    fi
    for p in "${missing[@]}"; do
        read -r name ver arch sum <<<"$p"
        f="$debs/$(deb_name "$name" "$ver" "$arch")"
        if ! sha_ok "$f" "$sum"; then
            echo "setup_open: error: $name $ver: sha256 $(sha256sum "$f" 2>/dev/null | cut -d' ' -f1) differs from the pin $sum" >&2
            exit 3
        fi
    done
fi

# --------------------------------------------------------------- unpack + wrappers
rm -rf "$root" "$bin"
mkdir -p "$root" "$bin"
for p in "${pins[@]}"; do
    read -r name ver arch sum <<<"$p"
    dpkg-deb -x "$debs/$(deb_name "$name" "$ver" "$arch")" "$root"
done
# only the xc7z010 chip database is used: drop the other parts (~100 MB)
find "$root/usr/share/nextpnr/himbaechel/xilinx" -name 'chipdb-*.bin' ! -name 'chipdb-xc7z010.bin' -delete
lib="$root/usr/lib/x86_64-linux-gnu"
[ -x "$lib/ld-linux-x86-64.so.2" ] || { echo "setup_open: error: no ld-linux in $lib" >&2; exit 4; }
wrap() {  # wrapper name, binary
    cat > "$bin/$1" <<EOF
#!/bin/sh
# runs $2 from the pinned Debian unstable packages with their own loader and libraries
PYTHONHOME="$root/usr" PYTHONNOUSERSITE=1 exec "$lib/ld-linux-x86-64.so.2" --library-path "$lib" "$root/usr/bin/$2" "\$@"
EOF
    chmod +x "$bin/$1"
}
wrap nextpnr-xilinx nextpnr-himbaechel-xilinx
wrap xc7frames2bit xc7frames2bit
wrap bitread bitread
ln -sfn "$root/usr/share/prjxray/database" "$cache/prjxray-db"
ln -sfn "$root/usr/share/nextpnr/himbaechel/xilinx/chipdb-xc7z010.bin" "$cache/chipdb-xc7z010.bin"

"$bin/nextpnr-xilinx" --version >/dev/null 2>&1 || {
    echo "setup_open: error: $bin/nextpnr-xilinx does not start" >&2; exit 4; }
[ -f "$cache/prjxray-db/zynq7/xc7z010clg400-1/part.yaml" ] || {
    echo "setup_open: error: zynq7 xc7z010clg400-1 part missing in the prjxray database" >&2; exit 4; }
echo "$lock_sum" > "$stamp"
echo "setup_open: installed into $cache ($(du -sh "$cache" | cut -f1)): $("$bin/nextpnr-xilinx" --version 2>&1 | head -1)"
