#!/usr/bin/env bash
# The device tree of the emulated Zynq-7000 board: dts/psdrx-board-emulated.dts (the kernel's
# ZC702 tree + dts/psdrx-base.dtsi) through the C preprocessor with the kernel tree's dts and
# dt-bindings include paths, then dtc with symbols (-@, for overlays).
#   build_dtb.sh KERNEL_TREE OUT.dtb   (KERNEL_TREE: the unpacked linux-source of build_kernel.sh)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tree=${1:?usage: build_dtb.sh KERNEL_TREE OUT.dtb}
out=${2:?usage: build_dtb.sh KERNEL_TREE OUT.dtb}
dts=$(cd "$here/../.." && pwd)/dts/psdrx-board-emulated.dts
[ -f "$tree/arch/arm/boot/dts/zynq-zc702.dts" ] ||
  { echo "[board] error: $tree has no arch/arm/boot/dts/zynq-zc702.dts (run build_kernel.sh first)" >&2; exit 1; }
mkdir -p "$(dirname "$out")"
cpp -nostdinc -undef -x assembler-with-cpp -I "$(dirname "$dts")" -I "$tree/arch/arm/boot/dts" \
  -I "$tree/include" "$dts" | dtc -q -@ -I dts -O dtb -o "$out.tmp" - ||
  { rm -f "$out.tmp"; echo "[board] error: device tree $dts does not compile" >&2; exit 1; }
mv "$out.tmp" "$out"
echo "[board] device tree: $out"
