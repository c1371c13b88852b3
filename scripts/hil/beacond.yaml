# beacond in the make-hil VM: beacon_controller/config/example.yaml (the same chip, lines, IDs,
# polarity and safe state) with a 33.3 ms chip (2 frames at 60 fps) instead of 6.667 ms. Under
# qemu's TCG on a loaded 2-core host beacond's wake-ups come up to 13 ms late at p99 (59 ms at
# worst), which at 6.667 ms chips broke every code period in one run; a 33.3 ms chip keeps the
# check about the libgpiod path and the kernel, not the emulator's scheduling.
gpio:
  chip: gpiochip0
  consumer: beacond
  active_low: false
  safe_state: "off"
timing:
  camera_fps: 60
  frames_per_chip: 2       # chip period 2 / 60 s = 33.3 ms; code period 35 chips = 1.167 s
walk:
  step_ms: 1000
beacons:
  - {line: 17, id: 0, name: A}
  - {line: 27, id: 1, name: B}
  - {line: 22, id: 2, name: C}
  - {line: 23, id: 3, name: D}
