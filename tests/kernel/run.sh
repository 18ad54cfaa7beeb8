#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The real-kernel test: boots Debian 12's own kernel (linux-image-amd64) under qemu-system-x86_64 (TCG)
# on a debootstrap root filesystem with systemd as PID 1, with i2c-dev, i2c-stub and an out-of-tree
# gpio-sim; installs the acceld .deb inside and runs tests/kernel/guest-test.sh there, which plays the
# ADXL345 through the stub's registers and INT1 through a gpio-sim line (tests/kernel/sensor_player.c,
# built here), and cuts the power at every step of the daemon's saves with the state directory on ext4 over
# dm-log-writes and dm-flakey (tests/kernel/power-cut.sh; log_replay.c and save_stepper.c, built here).
# usage: tests/kernel/run.sh [ACCELD_DEB]   (default: build it with packaging/build-deb.sh)
# Prints the guest's "ok"/"not ok" lines and one "N passed, N failed" line; exits 1 on any failure.
# Environment: KERNEL_TEST_WORK (default build-kernel/ in the checkout), KERNEL_TEST_TIMEOUT (s, 1980),
# POWER_CUT_* (passed to the guest: see tests/kernel/power-cut.sh).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
work=${KERNEL_TEST_WORK:-$repo/build-kernel}
timeout_s=${KERNEL_TEST_TIMEOUT:-1980}
start=$(date +%s)
# step NAME: marks the start of a phase; each phase's duration is summed up at the end.
step_names=()
step_starts=()
step() {
  echo "== $(($(date +%s) - start))s: $*"
  step_names+=("$*")
  step_starts+=("$(date +%s)")
}
step_times() {
  local i end summary=""
  for i in "${!step_names[@]}"; do
    end=${step_starts[$((i + 1))]:-$(date +%s)}
    summary+="${summary:+, }${step_names[$i]} $((end - step_starts[i]))s"
  done
  echo "# step times: $summary; total $(($(date +%s) - start))s;" \
    "load average $(cut -d' ' -f1-3 /proc/loadavg)"
}
die() {
  echo "kernel test: $*" >&2
  echo "0 passed, 1 failed"
  exit 1
}

sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive

# --- Host packages, and the kernel version resolved now (superseded versions leave the archive). ---
step "host packages"
host_packages=(qemu-system-x86 debootstrap e2fsprogs cpio busybox-static kmod xz-utils
               build-essential bc flex bison libelf-dev dpkg-dev fakeroot acpica-tools)
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${host_packages[@]}" >/dev/null
image_pkg=$(apt-cache depends linux-image-amd64 | sed -n 's/^ *Depends: \(linux-image-[0-9].*\)$/\1/p' | head -n1)
[ -n "$image_pkg" ] || die "cannot resolve linux-image-amd64"
kver=${image_pkg#linux-image-}
kdeb_version=$(apt-cache policy "$image_pkg" | sed -n 's/^ *Candidate: //p')
echo "kernel $kver, Debian version $kdeb_version"
$sudo apt-get install -y -qq --no-install-recommends "linux-headers-$kver=$kdeb_version" \
  "linux-source-6.1=$kdeb_version" >/dev/null

deb=${1:-}
if [ -z "$deb" ]; then
  step "building the package"
  deb=$("$repo/packaging/build-deb.sh" | tail -n1) || die "the package did not build"
fi
[ -f "$deb" ] || die "no package at '$deb'"
deb=$(cd "$(dirname "$deb")" && pwd)/$(basename "$deb")

# debootstrap mounts /proc and /sys inside the root; an interrupted run may have left them there.
unmount_under() {
  awk -v top="$1/" 'index($2, top) == 1 { print $2 }' /proc/mounts | sort -r | xargs -r $sudo umount -l
}
unmount_under "$work"
debootstrap_pid=""
trap '[ -n "$debootstrap_pid" ] && kill "$debootstrap_pid" 2>/dev/null; unmount_under "$work"' EXIT
rm -rf --one-file-system "$work"
mkdir -p "$work"
cd "$work"

# --- The kernel and its modules, unpacked from Debian's package. Before the debootstrap step: CI starts
# the arm64 cross build, which adds an architecture to apt, once that step is announced, and apt's cache
# must not change under this download. ---
step "kernel package"
mkdir -p dl kernel
chmod 0777 dl  # apt downloads as _apt
(cd dl && apt-get download -qq "$image_pkg=$kdeb_version")
dpkg-deb -x dl/*.deb kernel
vmlinuz=kernel/boot/vmlinuz-$kver
[ -f "$vmlinuz" ] || die "no $vmlinuz in $image_pkg"
depmod -b kernel "$kver"  # the package ships no modules.dep

# --- Root filesystem: minbase, systemd as PID 1, the package's dependencies preinstalled. It runs
# in the background while the kernel side is prepared: most of its time is spent waiting. ---
step "debootstrap (in the background)"
mirror=$(sed -n 's/^URIs: *\([^ ]*\).*/\1/p' /etc/apt/sources.list.d/debian.sources 2>/dev/null | head -n1)
[ -n "$mirror" ] || mirror=$(awk '$1 == "deb" && $0 !~ /security/ { print $2; exit }' /etc/apt/sources.list)
[ -n "$mirror" ] || die "no Debian mirror in the apt sources"
deb_depends=$(dpkg-deb -f "$deb" Depends Recommends | tr ',|' '\n\n' | sed -e 's/(.*)//' -e 's/^[A-Za-z-]*: *//' \
  | awk 'NF { print $1 }' | sort -u | paste -sd, -)
include="systemd,systemd-sysv,udev,kmod,i2c-tools,gpiod,procps,socat,jq,mosquitto,mosquitto-clients,${deb_depends}"
include+=",gcc,libc6-dev,pkg-config,python3" # client-library.sh builds and runs the examples
include+=",dmsetup,e2fsprogs,util-linux"     # power-cut.sh's device-mapper targets and file system
# On tmpfs: dpkg syncs every file it unpacks, which costs minutes on a disk.
mkdir -p rootfs
$sudo mount -t tmpfs -o size=3G,mode=0755 acceld-test-rootfs rootfs
$sudo debootstrap --variant=minbase --include="$include" bookworm rootfs "$mirror" >debootstrap.log 2>&1 &
debootstrap_pid=$!

# --- gpio-sim and irq_sim, built out of tree from the matching linux-source. ---
# 6.1 does not export irq_to_desc(); generic_handle_irq() is the exported way to run the handler.
step "gpio-sim module"
mkdir -p gpio-sim
tar -xf /usr/src/linux-source-6.1.tar.xz -C gpio-sim linux-source-6.1/drivers/gpio/gpio-sim.c \
  linux-source-6.1/drivers/gpio/gpiolib.h linux-source-6.1/kernel/irq/irq_sim.c
mv gpio-sim/linux-source-6.1/drivers/gpio/* gpio-sim/linux-source-6.1/kernel/irq/irq_sim.c gpio-sim/
sed -i 's/handle_simple_irq(irq_to_desc(irqnum));/generic_handle_irq(irqnum);/' gpio-sim/irq_sim.c
grep -q 'generic_handle_irq(irqnum);' gpio-sim/irq_sim.c || die "irq_sim.c no longer calls irq_to_desc()"
printf '\n#include <linux/module.h>\nMODULE_LICENSE("GPL");\nMODULE_DESCRIPTION("interrupt simulator");\n' \
  >>gpio-sim/irq_sim.c
echo 'obj-m := irq_sim.o gpio-sim.o' >gpio-sim/Kbuild
make -s -C "/usr/src/linux-headers-$kver" M="$work/gpio-sim" modules 2>&1 | grep -v 'Skipping BTF' || true
[ -f gpio-sim/gpio-sim.ko ] && [ -f gpio-sim/irq_sim.ko ] || die "gpio-sim did not build"

# --- The sensor player, static so that it needs nothing from the guest; the power-cut test's log
# reader (static too) and its stepper, a preload library for the guest's own glibc (Debian 12's, as here). ---
step "sensor player and power-cut tools"
gcc -static -O2 -Wall -Wextra -Werror -o sensor_player "$here/sensor_player.c" -lm ||
  die "sensor_player did not build"
gcc -static -O2 -Wall -Wextra -Werror -o log_replay "$here/log_replay.c" || die "log_replay did not build"
gcc -shared -fPIC -O2 -Wall -Wextra -Werror -o save_stepper.so "$here/save_stepper.c" -ldl ||
  die "save_stepper.so did not build"

step "waiting for debootstrap"
wait "$debootstrap_pid" || { tail -n 20 debootstrap.log; die "debootstrap failed"; }
debootstrap_pid=""
mkdir -p "rootfs/lib/modules"
cp -a "kernel/lib/modules/$kver" rootfs/lib/modules/
mkdir -p "rootfs/lib/modules/$kver/extra"
cp gpio-sim/gpio-sim.ko gpio-sim/irq_sim.ko "rootfs/lib/modules/$kver/extra/"
depmod -b rootfs "$kver"

echo acceld-test >rootfs/etc/hostname
echo '/dev/vda / ext4 rw,errors=remount-ro 0 0' >rootfs/etc/fstab
rm -f rootfs/etc/machine-id
ln -sf /dev/null rootfs/etc/systemd/system/serial-getty@ttyS0.service
ln -sf /dev/null rootfs/etc/systemd/system/getty@tty1.service
ln -sf /dev/null rootfs/etc/systemd/system/apt-daily.timer
ln -sf /dev/null rootfs/etc/systemd/system/apt-daily-upgrade.timer
# The package's own broker: the test starts one of its own for the bridge.
ln -sf /dev/null rootfs/etc/systemd/system/mosquitto.service
mkdir -p rootfs/opt/acceld-test
cp "$deb" rootfs/opt/acceld-test/acceld.deb
for p in libacceld0 libacceld-dev python3-acceld; do # built beside it, for client-library.sh
  cp "$(dirname "$deb")/${p}_$(dpkg-deb -f "$deb" Version)_"*.deb "rootfs/opt/acceld-test/$p.deb" || die "no $p package beside $deb"
done
cp "$here/guest-test.sh" "$here/client-library.sh" "$here/power-cut.sh" sensor_player log_replay save_stepper.so \
  rootfs/opt/acceld-test/
# The power-cut test's settings, from this environment into the guest's (tests/kernel/power-cut.sh).
env | grep -E '^POWER_CUT_[A-Z]+=[0-9A-Za-z/._-]*$' >rootfs/opt/acceld-test/power-cut.env || true
cp "$here/acceld-kernel-test.service" rootfs/etc/systemd/system/
ln -sf ../acceld-kernel-test.service rootfs/etc/systemd/system/multi-user.target.wants/acceld-kernel-test.service
# The iio backend's part (tests/kernel/iio.sh): its register player, and the ACPI table of its ADXL345.
gcc -static -O2 -Wall -Wextra -Werror -o iio_player "$here/iio_player.c" || die "iio_player did not build"
iasl -p adxl345-ssdt "$here/adxl345-ssdt.asl" >iasl.log 2>&1 || { cat iasl.log; die "the ACPI table did not build"; }
cp "$here/iio.sh" iio_player rootfs/opt/acceld-test/

step "disk image"
truncate -s 2G rootfs.img
mkfs.ext4 -q -F -L acceld-root -d rootfs rootfs.img

# --- A small initramfs: load virtio and ext4, mount /dev/vda, switch to systemd. ---
step "initramfs"
mkdir -p initramfs/bin initramfs/dev initramfs/proc initramfs/sys initramfs/newroot initramfs/lib/modules
cp /bin/busybox initramfs/bin/busybox
: >initramfs/modules.order
for module in virtio_pci virtio_blk ext4 crc32c_generic; do
  modprobe -d "$work/kernel" -S "$kver" --show-depends "$module" | awk '$1 == "insmod" { print $2 }'
done | awk '!seen[$0]++' | while read -r path; do
  cp "$path" initramfs/lib/modules/
  basename "$path" >>initramfs/modules.order
done
cp "$here/initramfs-init" initramfs/init
chmod 0755 initramfs/init
(cd initramfs && find . | cpio -o -H newc --quiet | gzip -1) >initrd.img

# --- Boot and collect. ---
step "booting (timeout ${timeout_s}s)"
set +e
timeout "$timeout_s" qemu-system-x86_64 -machine q35 -accel tcg -cpu max -smp 2 -m 1024 \
  -nographic -no-reboot -monitor none -serial stdio -nic none \
  -kernel "$vmlinuz" -initrd initrd.img \
  -append "console=ttyS0 root=/dev/vda rw quiet loglevel=3 systemd.show_status=0 panic=-1" \
  -drive file=rootfs.img,format=raw,if=virtio -acpitable file=adxl345-ssdt.aml </dev/null >serial.log 2>&1
qemu_rc=$?
set -e
tr -d '\r' <serial.log >serial.txt
grep -E '^(ok|not ok|#) ' serial.txt || true
passed=$(grep -c '^ok ' serial.txt || true)
failed=$(grep -c '^not ok ' serial.txt || true)
if ! grep -q '^# guest test finished' serial.txt; then
  echo "# the guest did not finish (qemu exit $qemu_rc); last console lines:"
  tail -n 30 serial.txt | sed 's/^/#   /'
  failed=$((failed + 1))
fi
step "done"
step_times
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
