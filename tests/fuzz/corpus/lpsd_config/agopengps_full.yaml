# lpsd's default configuration: the built-in default scenario (tests/scenarios/default.yaml: a
# tractor driving a pass across a 100 m beacon grid at noon) on the synthetic camera, paced in
# real time. `build/bin/lpsd --config firmware/config/default.yaml --serial - --duration 10`
# streams its NMEA to stdout. Every key and default: docs/lpsd.md.
map:
  file: default_map.yaml
rig:
  cameras:
    # hardware/vehicle/cameras.yaml `default`: IMX296 + 2.8 mm f/2 M12 lens + 455/10 nm filter,
    # 1.0 m ahead of the body origin and 2.5 m up, looking forward (camera x = body -y,
    # camera y = body -z, optical axis = body x).
    - name: front
      model: pinhole
      intrinsics: {width: 1456, height: 1088, fx: 811.6, fy: 811.6, cx: 727.5, cy: 543.5}
      R_body_camera: [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]
      t_body_camera_m: [1.0, 0.0, 2.5]
      pixel_sigma_px: 0.1
source:
  kind: synthetic
  scenario: ../../tests/scenarios/default.yaml
  pace: realtime
resection:
  half_space: none
  false_alarm_probability: 1.0e-3
  min_bearing_sigma_deg: 0.0011
filter:
  max_coast_s: 0.5
  accel_psd_horizontal: 0.5
  quiet_accel_psd_horizontal: 0.02
  quiet_mean_duration_s: 30
  manoeuvre_mean_duration_s: 1.5
  accel_psd_vertical: 0.1
  angular_accel_psd: 0.01
  gate_probability: 1.0e-4
  reinit_after_rejections: 5
detection:
  psf_sigma_px: 1.2
  reject_one_frame_events: true
  image_motion_compensation: false
  window_control: false
beacons: {camera_fps: 300, frames_per_chip: 4}
output:
  profile: agopengps
  rate_hz: 20
  talker: GP
  sentences: [VTG, HDT, GGA, PAOGI]
  geoid_separation_m: 43.2
  min_course_speed_mps: 0.2
  minute_decimals: 7
  quality: {validated: 4, validated_over_sigma: 5, validated_max_sigma_m: 0.05, degraded: 5, coasting: 6}
serial:
  port: "-"
  baud: 115200
maintenance:
  unlock_code: lps
  store_dir: store
  unlock_timeout_s: 60
  firmware_self_test_s: 5
