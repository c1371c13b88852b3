#!/bin/sh
# /init of the make-hil VM (busybox): loads gpio-sim and vimc, runs beacond, the libcamera source
# and lpsd's serial output on them, and sends every step's output to the host on ttyS2 framed as
#   @@hil begin NAME
#   ...output...
#   @@hil end NAME rc=N t=UPTIME0-UPTIME1
# scripts/hil/vm.py turns that into the checks and build/hil/report.json. ttyS0 is the console,
# ttyS1 is lpsd's NMEA port (a file on the host).
export PATH=/bin:/sbin:/hil/bin
export LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
mount -t tmpfs tmpfs /run
mount -t tmpfs tmpfs /tmp
mount -t debugfs debugfs /sys/kernel/debug
mount -t tracefs tracefs /sys/kernel/tracing 2>/dev/null
stty -F /dev/ttyS2 raw -echo 115200
exec 3>/dev/ttyS2
# Parameters from the kernel command line (hil.*=value), with defaults.
BEACOND_S=4.5
LPSD_S=30
CAPTURE_N=10
for arg in $(cat /proc/cmdline); do
  case $arg in
    hil.beacond_s=*) BEACOND_S=${arg#*=} ;;
    hil.lpsd_s=*) LPSD_S=${arg#*=} ;;
    hil.capture_n=*) CAPTURE_N=${arg#*=} ;;
  esac
done

uptime_s() {
  read -r up _ </proc/uptime
  echo "$up"
}
# run_step NAME CMD...: runs CMD, keeping its output, exit status and uptimes in /tmp/NAME.*.
run_step() {
  name=$1
  shift
  t0=$(uptime_s)
  "$@" >"/tmp/$name.out" 2>&1
  echo $? >"/tmp/$name.rc"
  echo "$t0-$(uptime_s)" >"/tmp/$name.t"
}
# emit NAME: sends a finished step, framed, to the report port.
emit() {
  read -r rc <"/tmp/$1.rc"
  read -r t <"/tmp/$1.t"
  echo "@@hil begin $1" >&3
  cat "/tmp/$1.out" >&3
  echo "@@hil end $1 rc=$rc t=$t" >&3
  echo "hil: $1 rc=$rc uptime $t s" >/dev/console
}
# step NAME CMD...: runs CMD in the foreground and sends its output.
step() {
  run_step "$@"
  emit "$1"
}

step kernel sh -c 'uname -r; cat /proc/cmdline'
step modules sh -c 'modprobe configfs && mount -t configfs none /sys/kernel/config &&
  modprobe gpio-sim && modprobe vimc && lsmod'

# --- gpio-sim: one bank of 32 lines, enough for beacond.yaml's lines 17, 22, 23 and 27 -----------
GS=/sys/kernel/config/gpio-sim/lps
gpio_setup() {
  mkdir $GS $GS/gpio-bank0 || return 1
  echo 32 >$GS/gpio-bank0/num_lines
  echo lps-hil >$GS/gpio-bank0/label
  echo 1 >$GS/live || return 1
  echo "dev_name=$(cat $GS/dev_name) chip_name=$(cat $GS/gpio-bank0/chip_name)"
  gpiodetect
}
step gpio_setup gpio_setup
CHIP=$(cat $GS/gpio-bank0/chip_name 2>/dev/null)
SIMDIR=/sys/devices/platform/$(cat $GS/dev_name 2>/dev/null)/$CHIP
step gpio_base sh -c "grep -A0 '$CHIP:' /sys/kernel/debug/gpio"

# The line values gpio-sim holds (what a consumer of the simulated pins would see).
sim_values() {
  off=0
  while [ $off -lt 32 ]; do
    read -r v <"$SIMDIR/sim_gpio$off/value"
    printf '%s=%s ' $off "$v"
    off=$((off + 1))
  done
  echo
}
step gpio_values_before sim_values
# beacond on the real libgpiod backend; every value the kernel sets on the chip is recorded by
# the gpio_value trace event (kernel timestamps, CLOCK_MONOTONIC).
T=/sys/kernel/tracing
echo mono >$T/trace_clock 2>/dev/null
echo 16384 >$T/buffer_size_kb
echo >$T/trace
echo 1 >$T/events/gpio/gpio_value/enable
echo 1 >$T/tracing_on
step beacond_run beacond --config /hil/src/scripts/hil/beacond.yaml --gpio "gpiod:$CHIP" --duration "$BEACOND_S" \
  --control none
echo 0 >$T/tracing_on
echo 0 >$T/events/gpio/gpio_value/enable
step gpio_trace sh -c "grep ' gpio_value: ' $T/trace | sed -E 's/.* ([0-9]+\.[0-9]+): gpio_value: ([0-9]+) set ([01]).*/\1 \2 \3/'"
step gpio_values_after sim_values
# Steady mode lights every beacon; the values are read from gpio-sim while beacond holds them,
# then SIGTERM must leave every line in its safe state.
steady() {
  beacond --config /hil/src/scripts/hil/beacond.yaml --gpio "gpiod:$CHIP" --mode steady \
    --control none &
  pid=$!
  # beacond starts slowly under TCG: wait (up to 200 polls) until it has lit the lines.
  tries=0
  while [ $tries -lt 200 ]; do
    lit=0
    for off in 17 22 23 27; do
      read -r v <"$SIMDIR/sim_gpio$off/value"
      lit=$((lit + v))
    done
    [ $lit -eq 4 ] && break
    sleep 0.1
    tries=$((tries + 1))
  done
  echo "during: $(sim_values)"
  gpioinfo "$CHIP" | grep -E 'line +(17|22|23|27):'
  kill -TERM $pid
  wait $pid
  rc=$?
  echo "after: $(sim_values)"
  return $rc
}
step gpio_steady steady

# --- the termios serial link: lpsd's NMEA on the second UART, read back on the host --------------
# In the background, beside the camera steps: the VM has two CPUs, and lpsd's synthetic camera
# runs far behind real time under TCG anyway.
run_step lpsd_serial lpsd --config /hil/src/firmware/config/default.yaml --serial /dev/ttyS1 \
  --duration "$LPSD_S" &
lpsd_pid=$!

# --- vimc through libcamera ---------------------------------------------------------------------
# libcamera enumerates only devices udev has initialised; there is no udevd here, so write the
# database entries it would (/run/udev/data/c<major>:<minor>) for the media and V4L2 nodes.
udev_entries() {
  mkdir -p /run/udev/data
  for d in /sys/bus/media/devices/* /sys/class/video4linux/*; do
    [ -f "$d/dev" ] || continue
    echo "I:1" >"/run/udev/data/c$(cat "$d/dev")"
    echo "$(basename "$d") c$(cat "$d/dev")"
  done
}
step udev udev_entries
export LIBCAMERA_LOG_LEVELS='*:ERROR'
step camera_list lps-camera-info
step camera_capture lps-camera-info --capture "$CAPTURE_N" --camera "platform/vimc.0 Sensor B" \
  --mode 960x540:8
step camera_bad_mode lps-camera-info --capture 3 --camera "platform/vimc.0 Sensor B" \
  --mode 1456x96:8
step camera_gtest test_source --gtest_filter='Libcamera*'
step lpsd_vimc sh -c "lpsd --config /hil/src/scripts/hil/lpsd_vimc.yaml --serial - --duration 3 >/tmp/vimc.nmea"
wait $lpsd_pid
emit lpsd_serial

step dmesg dmesg
echo "@@hil done" >&3
sync
poweroff -f
