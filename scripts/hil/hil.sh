#!/usr/bin/env bash
# make hil: runs beacond, the libcamera source and the termios serial link on real kernel drivers
# (gpio-sim, vimc, an 8250 UART) in a Debian 6.1 kernel under qemu (docs/hil.md).
#
# Steps, each cached under $HIL_DIR keyed by the kernel's package version:
#   1. host tools (qemu-system-x86, busybox-static, cpio, kmod, gcc-12) with apt-get;
#   2. the kernel image, headers, kbuild and source .debs with `apt-get download`, `dpkg -x`ed;
#   3. gpio-sim (+ irq_sim, which Debian builds without) and vimc built out of tree;
#   4. an initramfs: busybox, the modules and their dependencies, our binaries and their shared
#      libraries (libcamera's pipeline handlers and IPA modules too), scripts/hil/init.sh as /init;
#   5. scripts/hil/vm.py boots it under TCG with a hard timeout, checks what comes back and
#      writes $HIL_DIR/report.json; its exit status is this script's.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
export PATH=$PATH:/usr/sbin:/sbin  # depmod, modinfo
BUILD_DIR=${BUILD_DIR:-build}
HIL_DIR=${HIL_DIR:-build/hil}
PY=${PY:-.venv/bin/python}
HIL_TIMEOUT_S=${HIL_TIMEOUT_S:-300}
mkdir -p "$HIL_DIR"
HIL_DIR=$(cd "$HIL_DIR" && pwd)
BUILD_DIR=$(cd "$BUILD_DIR" && pwd)
log() { printf 'hil: %s\n' "$*" >&2; }
die() { printf 'hil: error: %s\n' "$*" >&2; exit 1; }
t_start=$(date +%s)

# --- 1. host tools ---------------------------------------------------------------------------
bash scripts/ensure_apt.sh qemu-system-x86 busybox-static cpio kmod gcc-12 make xz-utils

# --- 2. the kernel packages --------------------------------------------------------------------
# The newest Debian 12 6.1 ABI (linux-image-6.1.0-N-amd64) and the same upstream version of
# kbuild and source. Without package lists (offline) the last cached choice is reused.
pick_kernel() {
  local abi
  abi=$(apt-cache search --names-only '^linux-image-6\.1\.0-[0-9]+-amd64$' 2>/dev/null |
    awk '{print $1}' | sed 's/^linux-image-//' | sort -V | tail -1)
  [[ -n $abi ]] || return 1
  local ver
  ver=$(apt-cache policy "linux-image-$abi" | awk '/Candidate:/ {print $2}')
  [[ -n $ver && $ver != "(none)" ]] || return 1
  printf 'KABI=%s\nKVER=%s\n' "$abi" "$ver"
}
# The choice is kept for a day (HIL_REFRESH=1 looks again): apt-cache takes 2 s of a cached run.
if [[ -z ${HIL_REFRESH:-} && -n $(find "$HIL_DIR/kernel.env" -mmin -1440 2>/dev/null) ]]; then
  choice=$(cat "$HIL_DIR/kernel.env")
elif ! choice=$(pick_kernel); then
  if [[ -f $HIL_DIR/kernel.env ]]; then
    choice=$(cat "$HIL_DIR/kernel.env")
  else
    apt-get update -qq || true
    choice=$(pick_kernel) || die "no linux-image-6.1.0-N-amd64 in apt-cache (Debian 12 lists?)"
  fi
fi
eval "$choice"
printf '%s\n' "$choice" > "$HIL_DIR/kernel.env"
KDIR_ROOT=$HIL_DIR/kernel-$KVER
log "kernel $KABI ($KVER), cache $KDIR_ROOT"
PKGS=("linux-image-$KABI" "linux-headers-$KABI" "linux-headers-${KABI%-amd64}-common"
  linux-kbuild-6.1 linux-source-6.1)
mkdir -p "$HIL_DIR/debs" "$KDIR_ROOT"
if [[ ! -f $KDIR_ROOT/.extracted ]]; then
  for p in "${PKGS[@]}"; do
    deb=$(ls "$HIL_DIR/debs/${p}_${KVER}_"*.deb 2>/dev/null | head -1 || true)
    if [[ -z $deb ]]; then
      log "downloading $p=$KVER"
      (cd "$HIL_DIR/debs" && apt-get download -q "$p=$KVER" 2>&1 | { grep -v '^W: Download is performed unsandboxed' || true; } >&2) ||
        die "apt-get download $p=$KVER failed"
      deb=$(ls "$HIL_DIR/debs/${p}_${KVER}_"*.deb | head -1)
    fi
    dpkg -x "$deb" "$KDIR_ROOT/root"
  done
  # The headers' Makefile and build link name /usr/src absolutely; point them into this tree.
  hdr=$KDIR_ROOT/root/usr/src/linux-headers-$KABI
  printf 'include %s/usr/src/linux-headers-%s-common/Makefile\n' "$KDIR_ROOT/root" "${KABI%-amd64}" \
    > "$hdr/Makefile.hil"
  grep -v "^include " "$hdr/Makefile" >> "$hdr/Makefile.hil" || true
  mv "$hdr/Makefile.hil" "$hdr/Makefile"
  # Only the files the modules need from the 140 MB source tarball.
  tar -xJf "$KDIR_ROOT/root/usr/src/linux-source-6.1.tar.xz" -C "$KDIR_ROOT" \
    --wildcards 'linux-source-6.1/drivers/gpio/gpio-sim.c' 'linux-source-6.1/drivers/gpio/gpiolib.h' \
    'linux-source-6.1/kernel/irq/irq_sim.c' 'linux-source-6.1/drivers/media/test-drivers/vimc/*'
  rm "$KDIR_ROOT/root/usr/src/linux-source-6.1.tar.xz"
  depmod -b "$KDIR_ROOT/root" "$KABI"  # the package leaves modules.dep to its postinst
  touch "$KDIR_ROOT/.extracted"
fi
KSRC=$KDIR_ROOT/linux-source-6.1
KHDR=$KDIR_ROOT/root/usr/src/linux-headers-$KABI
KMODS=$KDIR_ROOT/root/lib/modules/$KABI
VMLINUZ=$KDIR_ROOT/root/boot/vmlinuz-$KABI

# --- 3. the out-of-tree modules ------------------------------------------------------------------
MOD_DIR=$KDIR_ROOT/modules
mod_key=$(cat scripts/hil/irq_sim.patch scripts/hil/Kbuild.modules | sha256sum | cut -c1-16)
if [[ ! -f $MOD_DIR/.built-$mod_key ]]; then
  log "building gpio-sim, irq_sim, vimc against $KABI"
  rm -rf "$MOD_DIR" && mkdir -p "$MOD_DIR"
  cp "$KSRC/drivers/gpio/gpio-sim.c" "$KSRC/drivers/gpio/gpiolib.h" "$KSRC/kernel/irq/irq_sim.c" \
    "$KSRC/drivers/media/test-drivers/vimc/"*.[ch] "$MOD_DIR/"
  patch -s -d "$MOD_DIR" -p3 < scripts/hil/irq_sim.patch
  cp scripts/hil/Kbuild.modules "$MOD_DIR/Kbuild"
  t0=$(date +%s)
  make -s -C "$KHDR" M="$MOD_DIR" -j2 modules > "$MOD_DIR/build.log" 2>&1 ||
    { cat "$MOD_DIR/build.log" >&2; die "module build failed ($MOD_DIR/build.log)"; }
  log "modules built in $(($(date +%s) - t0)) s"
  touch "$MOD_DIR/.built-$mod_key"
fi

# --- 4. the initramfs ----------------------------------------------------------------------------
for bin in lpsd beacond lps-camera-info; do
  [[ -x $BUILD_DIR/bin/$bin ]] || die "$BUILD_DIR/bin/$bin is missing: run \`make build\` first (or set BUILD_DIR)"
done
[[ -x $BUILD_DIR/tests/test_source ]] || die "$BUILD_DIR/tests/test_source is missing: run \`make build\`"
# Rebuilt only when an input changed: the binaries, these scripts, the configs and scenarios,
# the modules, the IPA package or any installed package (dpkg's status file, for the libraries).
bins=("$BUILD_DIR/bin/lpsd" "$BUILD_DIR/bin/beacond" "$BUILD_DIR/bin/lps-camera-info"
  "$BUILD_DIR/tests/test_source")
LCVER=$(dpkg-query -W -f='${Version}' libcamera0.0.3 2>/dev/null) ||
  die "libcamera0.0.3 is not installed (make apt-deps)"
IPA_ROOT=$HIL_DIR/libcamera-ipa-$LCVER
ird_key=$( (find "${bins[@]}" scripts/hil firmware/config tests/scenarios \
  "$MOD_DIR" /var/lib/dpkg/status -type f \
  -not -path '*/__pycache__/*' -printf '%p %s %T@\n' 2>/dev/null; echo "$LCVER $KABI") |
  sort | sha256sum | cut -c1-16)
if [[ -f $HIL_DIR/initramfs.cpio && $(cat "$HIL_DIR/initramfs.key" 2>/dev/null) == "$ird_key" ]]; then
  log "initramfs unchanged (key $ird_key)"
else
  IRD=$HIL_DIR/initramfs
  rm -rf "$IRD"
  mkdir -p "$IRD"/{bin,sbin,dev,proc,sys,tmp,run,etc,lib64,hil/bin,hil/out,lib/modules/$KABI/extra}
  cp /bin/busybox "$IRD/bin/busybox"
  for applet in $("$IRD/bin/busybox" --list); do
    [[ $applet == busybox ]] || ln -sf busybox "$IRD/bin/$applet"
  done
  # Debian module closure of what the out-of-tree modules need (from modules.dep), plus ours.
  needed=(configfs)  # gpio-sim's configfs interface; the rest is what our modules depend on
  for ko in "$MOD_DIR"/*.ko; do
    for dep in $(modinfo -F depends "$ko" | tr ',' ' '); do
      [[ -f $MOD_DIR/$dep.ko ]] || needed+=("$dep")
    done
  done
  declare -A seen=()
  add_module() {
    local rel
    rel=$(grep -E "(^|/)$1\.ko(\.xz)?:" "$KMODS/modules.dep" | head -1 | cut -d: -f1) ||
      die "module $1 not in $KMODS/modules.dep"
    [[ -n $rel ]] || die "module $1 not in $KMODS/modules.dep"
    [[ -n ${seen[$rel]:-} ]] && return
    seen[$rel]=1
    mkdir -p "$IRD/lib/modules/$KABI/$(dirname "$rel")"
    cp "$KMODS/$rel" "$IRD/lib/modules/$KABI/$rel"
    local dep
    for dep in $(grep -E "^$rel:" "$KMODS/modules.dep" | cut -d: -f2); do
      add_module "$(basename "$dep" | sed -E 's/\.ko(\.xz)?$//')"
    done
  }
  for m in "${needed[@]}"; do add_module "$m"; done
  cp "$MOD_DIR"/*.ko "$IRD/lib/modules/$KABI/extra/"
  cp "$KMODS/modules.builtin" "$KMODS/modules.builtin.modinfo" "$KMODS/modules.order" "$IRD/lib/modules/$KABI/"
  depmod -b "$IRD" "$KABI"
  # Our binaries and every shared library they load (ldd), libcamera's plugins and data.
  cp "${bins[@]}" "$IRD/hil/bin/"
  for tool in gpioinfo gpiodetect; do
    command -v $tool >/dev/null && cp "$(command -v $tool)" "$IRD/hil/bin/" && bins+=("$(command -v $tool)")
  done
  # libcamera's IPA modules (the vimc pipeline handler will not match without ipa_vimc.so), their
  # proxies and data: Debian's libcamera-ipa of the installed libcamera's version, extracted here.
  if [[ ! -f $IPA_ROOT/.extracted ]]; then
    deb=$(ls "$HIL_DIR/debs/libcamera-ipa_${LCVER}_"*.deb 2>/dev/null | head -1 || true)
    if [[ -z $deb ]]; then
      (cd "$HIL_DIR/debs" && apt-get download -q "libcamera-ipa=$LCVER" 2>&1 |
        { grep -v '^W: Download is performed unsandboxed' || true; } >&2) || die "apt-get download libcamera-ipa=$LCVER failed"
      deb=$(ls "$HIL_DIR/debs/libcamera-ipa_${LCVER}_"*.deb | head -1)
    fi
    dpkg -x "$deb" "$IPA_ROOT"
    touch "$IPA_ROOT/.extracted"
  fi
  cp -a "$IPA_ROOT/usr" "$IRD/"
  plugins=$(find "$IPA_ROOT/usr/lib" -name '*.so' -o -name '*_ipa_proxy' -type f)
  libs=$(for f in "${bins[@]}" $plugins; do ldd "$f"; done | awk '/=> \// {print $3} /^\t\/lib/ {print $1}' | sort -u)
  for lib in $libs; do
    mkdir -p "$IRD$(dirname "$lib")"
    cp -L "$lib" "$IRD$lib"
  done
  cp -L /lib64/ld-linux-x86-64.so.2 "$IRD/lib64/"
  # lpsd's configuration, its map and the scenario, at the same relative places.
  mkdir -p "$IRD/hil/src/firmware/config" "$IRD/hil/src/tests/scenarios" "$IRD/hil/src/scripts/hil"
  cp firmware/config/* "$IRD/hil/src/firmware/config/"
  cp -r tests/scenarios/. "$IRD/hil/src/tests/scenarios/"
  cp scripts/hil/*.yaml "$IRD/hil/src/scripts/hil/"
  cp scripts/hil/init.sh "$IRD/init"
  chmod +x "$IRD/init"
  # Uncompressed: gunzip of the 30 MB archive took 5 s of the boot under TCG, unpacking 80 MB 3 s.
  (cd "$IRD" && find . | cpio -o -H newc --quiet) > "$HIL_DIR/initramfs.cpio"
  echo "$ird_key" > "$HIL_DIR/initramfs.key"
  log "initramfs $(du -h "$HIL_DIR/initramfs.cpio" | cut -f1) built"
fi
log "ready after $(($(date +%s) - t_start)) s"

# --- 5. boot and check -----------------------------------------------------------------------------
exec "$PY" scripts/hil/vm.py --kernel "$VMLINUZ" --initrd "$HIL_DIR/initramfs.cpio" \
  --out "$HIL_DIR" --timeout "$HIL_TIMEOUT_S" --kernel-version "$KABI ($KVER)"
