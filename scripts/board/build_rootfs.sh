#!/usr/bin/env bash
# Build the root file system of the emulated Zynq-7000 board: a minimal Debian 12 (bookworm)
# armhf with systemd, udev, openssh-server and systemd-networkd, from Debian's archive with
# debootstrap (first stage) and its second stage run under qemu-user (binfmt_misc), packed
# into an ext4 SD-card image of a power-of-two size without mounting anything (mke2fs -d).
#   build_rootfs.sh OUT_DIR SSH_PUBKEY -> OUT_DIR/rootfs.img.gz (cached by input digest)
# The Debian mirror is the one this machine's apt uses (its sources), so no host is written
# here and a local mirror or proxy configuration is honoured.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=${1:?usage: build_rootfs.sh OUT_DIR SSH_PUBKEY}
pubkey=${2:?usage: build_rootfs.sh OUT_DIR SSH_PUBKEY}
suite=bookworm
size=1G
# libmosquitto1, liblapacke: the shared libraries of the MQTT build of psdrx (make sw-arm-mqtt,
# linked dynamically: Debian has no static libmosquitto)
pkgs=systemd,systemd-sysv,udev,dbus,openssh-server,iproute2,procps,kmod,less,libmosquitto1,liblapacke
key=$( { echo "$suite $size $pkgs"; cat "$0" "$pubkey"; } | sha256sum | cut -c1-16)
if [ -f "$out/.stamp-$key" ] && [ -f "$out/rootfs.img.gz" ]; then
  echo "[board] rootfs: cached ($out/rootfs.img.gz)"
  exit 0
fi
[ "$(id -u)" -eq 0 ] || { echo "[board] error: building the rootfs needs root (debootstrap, chroot)" >&2; exit 1; }

mirror=""
for f in /etc/apt/sources.list.d/*.sources; do
  [ -f "$f" ] || continue
  mirror=$(awk -v s="$suite" '
    /^URIs:/ {u=$2} /^Suites:/ {for (i=2;i<=NF;i++) if ($i==s) hit=1}
    /^$/ {if (hit && u!="") {print u; found=1; exit} hit=0; u=""}
    END {if (!found && hit && u!="") print u}' "$f")
  [ -n "$mirror" ] && break
done
if [ -z "$mirror" ] && [ -f /etc/apt/sources.list ]; then
  mirror=$(awk -v s="$suite" '$1=="deb" && $3==s {print $2; exit}' /etc/apt/sources.list)
fi
[ -n "$mirror" ] || { echo "[board] error: no Debian $suite source in this machine's apt configuration" >&2; exit 1; }

# binfmt_misc for the second stage: the armhf binaries run under qemu-arm-static
[ -x /usr/bin/qemu-arm-static ] || { echo "[board] error: qemu-user-static missing (make setup-board)" >&2; exit 1; }
if [ ! -e /proc/sys/fs/binfmt_misc/register ]; then
  mount -t binfmt_misc binfmt_misc /proc/sys/fs/binfmt_misc
fi
update-binfmts --enable qemu-arm >/dev/null 2>&1 || true
[ -e /proc/sys/fs/binfmt_misc/qemu-arm ] || { echo "[board] error: binfmt_misc has no qemu-arm entry" >&2; exit 1; }

mkdir -p "$out"
root=$out/rootfs
# debootstrap's second stage mounts proc and sys inside the tree: unmount everything below
# it before removing it, whatever way this script ends
unmount_tree() {
  local m
  for m in $(awk -v r="$(realpath -m "$root")" 'index($2, r "/") == 1 {print $2}' /proc/mounts | sort -r); do
    umount "$m" 2>/dev/null || umount -l "$m"
  done
}
remove_tree() {
  unmount_tree
  if awk -v r="$(realpath -m "$root")" 'index($2, r "/") == 1 {f=1} END {exit !f}' /proc/mounts; then
    echo "[board] error: cannot unmount everything below $root; not removing it" >&2; return 1
  fi
  rm -rf "$root"
}
remove_tree
start=$(date +%s)
( while sleep 30; do echo "[board] rootfs: still building ($(( $(date +%s) - start )) s)"; done ) &
beat=$!
trap 'kill $beat 2>/dev/null || true; unmount_tree' EXIT
echo "[board] rootfs: debootstrap $suite armhf, first stage (mirror from the apt sources)"
debootstrap --arch=armhf --foreign --variant=minbase --include="$pkgs" "$suite" "$root" "$mirror" \
  > "$out/debootstrap.log" 2>&1 || { tail -20 "$out/debootstrap.log"; exit 1; }
cp /usr/bin/qemu-arm-static "$root/usr/bin/"
echo "[board] rootfs: second stage under qemu-user"
chroot "$root" /debootstrap/debootstrap --second-stage >> "$out/debootstrap.log" 2>&1 ||
  { tail -20 "$out/debootstrap.log"; exit 1; }

# the board's own configuration
echo microzed > "$root/etc/hostname"
printf '127.0.0.1\tlocalhost\n127.0.1.1\tmicrozed\n' > "$root/etc/hosts"
printf '/dev/mmcblk0\t/\text4\tdefaults,noatime\t0\t1\n' > "$root/etc/fstab"
mkdir -p "$root/etc/systemd/network"
printf '[Match]\nName=eth0\n\n[Network]\nDHCP=ipv4\n' > "$root/etc/systemd/network/20-eth0.network"
chroot "$root" systemctl enable systemd-networkd.service >/dev/null 2>&1
chroot "$root" systemctl enable ssh.service >/dev/null 2>&1
install -d -m 0700 "$root/root/.ssh"
install -m 0600 "$pubkey" "$root/root/.ssh/authorized_keys"
mkdir -p "$root/etc/ssh/sshd_config.d"
printf 'PermitRootLogin prohibit-password\nPasswordAuthentication no\nUseDNS no\n' \
  > "$root/etc/ssh/sshd_config.d/psdrx-board.conf"
# a locked root password: key login only; the serial console gets an autologin for debugging
chroot "$root" passwd -l root >/dev/null
mkdir -p "$root/etc/systemd/system/serial-getty@ttyPS0.service.d"
printf '[Service]\nExecStart=\nExecStart=-/sbin/agetty --autologin root --keep-baud 115200 %%I $TERM\n' \
  > "$root/etc/systemd/system/serial-getty@ttyPS0.service.d/autologin.conf"
rm -f "$root/usr/bin/qemu-arm-static"
unmount_tree
rm -rf "$root/var/cache/apt/archives/"*.deb "$root/var/lib/apt/lists/"*

echo "[board] rootfs: packing an ext4 image of $size"
rm -f "$out/rootfs.img"
mke2fs -q -t ext4 -L rootfs -d "$root" "$out/rootfs.img" "$size"
gzip -1 -f "$out/rootfs.img"
remove_tree
rm -f "$out"/.stamp-*
touch "$out/.stamp-$key"
kill $beat 2>/dev/null || true
echo "[board] rootfs: done in $(( $(date +%s) - start )) s -> $out/rootfs.img.gz ($(du -h "$out/rootfs.img.gz" | cut -f1))"
