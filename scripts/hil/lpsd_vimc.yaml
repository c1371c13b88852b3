# lpsd on vimc in the make-hil VM (scripts/hil/init.sh): the libcamera source through frame
# differencing, detection and decoding on a real V4L2 pipeline. vimc's sensor shows a static test
# pattern, so nothing is detected: the check is that frames flow through the whole pipeline.
map:
  file: ../../firmware/config/default_map.yaml
rig:
  cameras:
    # vimc's "Sensor B": a 4096x2160 pixel array; the rig's size must be the sensor's.
    - name: vimc
      model: pinhole
      intrinsics: {width: 4096, height: 2160, fx: 2000, fy: 2000, cx: 2047.5, cy: 1079.5}
      R_body_camera: [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]
      t_body_camera_m: [1.0, 0.0, 2.5]
      pixel_sigma_px: 0.1
source:
  kind: libcamera
  camera: "platform/vimc.0 Sensor B"
  mode: [960, 540]
  bit_depth: 8
  frame_rate_hz: 30
detection:
  dn_per_e: 1.0
  read_noise_e: 2.0
  black_level_dn: 0
beacons:
  camera_fps: 30
  frames_per_chip: 2
serial:
  port: "-"
