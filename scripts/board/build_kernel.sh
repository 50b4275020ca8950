#!/usr/bin/env bash
# Build the Linux kernel of the emulated Zynq-7000 board from Debian's linux-source-6.1
# package: `make allnoconfig` + scripts/board/zynq_kernel.config, checked option by option,
# cross-compiled with arm-linux-gnueabihf-gcc; every driver built in (no modules, no initramfs).
#   build_kernel.sh OUT_DIR          -> OUT_DIR/zImage, OUT_DIR/config; the unpacked and built
#                                       tree stays in OUT_DIR/linux (build_dtb.sh uses its dts)
#   build_kernel.sh --check OUT_DIR  only unpack, resolve and check the configuration
# Reuses OUT_DIR when its stamp matches the inputs (source version, fragment, this script); a
# changed input rebuilds incrementally in the kept tree.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
check=0
[ "${1:-}" = --check ] && { check=1; shift; }
out=${1:?usage: build_kernel.sh [--check] OUT_DIR}
src_tar=/usr/src/linux-source-6.1.tar.xz
frag=$here/zynq_kernel.config
t_start=$(date +%s)
[ -f "$src_tar" ] || { echo "[board] error: $src_tar missing (apt-get install linux-source-6.1; make setup-board)" >&2; exit 1; }
ver=$(dpkg-query -W -f='${Version}' linux-source-6.1)
key=$( { echo "$ver"; cat "$frag" "$0"; } | sha256sum | cut -c1-16)
if [ $check = 0 ] && [ -f "$out/.stamp-$key" ] && [ -f "$out/zImage" ]; then
  echo "[board] kernel: cached ($out, linux-source $ver)"
  exit 0
fi
mkdir -p "$out"
work=$out/linux
if [ ! -f "$work/.extracted-$ver" ]; then
  echo "[board] kernel: unpacking linux-source $ver"
  rm -rf "$work" && mkdir -p "$work"
  tar -xJf "$src_tar" -C "$work" --strip-components=1
  touch "$work/.extracted-$ver"
fi
mk=(make -C "$work" ARCH=arm CROSS_COMPILE=arm-linux-gnueabihf- -j"$(nproc)")
"${mk[@]}" -s allnoconfig
"$work/scripts/kconfig/merge_config.sh" -m -O "$work" "$work/.config" "$frag" >/dev/null
"${mk[@]}" -s olddefconfig
# every option the fragment asks for must have survived the dependency resolution
bad=0
while IFS= read -r line; do
  case "$line" in CONFIG_*=*) ;; *) continue ;; esac
  opt=${line%%=*} val=${line#*=}
  if [ "$val" = n ]; then
    grep -qx "$opt=y" "$work/.config" && { echo "[board] error: $opt is set, fragment wants it off" >&2; bad=1; }
  elif ! grep -qx "$opt=$val" "$work/.config"; then
    echo "[board] error: $opt=$val not in the resolved config (missing dependency?)" >&2; bad=1
  fi
done < "$frag"
[ $bad -eq 0 ] || exit 1
if [ $check = 1 ]; then
  echo "[board] kernel: the configuration resolves with every option of $frag"
  exit 0
fi
echo "[board] kernel: building zImage (about 10-25 CPU-minutes)"
start=$(date +%s)
( while sleep 30; do echo "[board] kernel: still building ($(( $(date +%s) - start )) s)"; done ) &
beat=$!
trap 'kill $beat 2>/dev/null || true' EXIT
"${mk[@]}" -s zImage || { echo "[board] error: kernel build failed" >&2; exit 1; }
kill $beat 2>/dev/null || true
cp "$work/arch/arm/boot/zImage" "$out/zImage"
cp "$work/.config" "$out/config"
rm -f "$out"/.stamp-*
touch "$out/.stamp-$key"
echo "[board] kernel: done in $(( $(date +%s) - t_start )) s (zImage $(( $(date +%s) - start )) s) -> $out/zImage"
