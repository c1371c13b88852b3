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
  min_bearing_sigma_deg: 0.0002
  fused_sigma_scale: 1.5
filter:
  max_coast_s: 0.5
output:
  profile: gpsd
  rate_hz: 10
  talker: GN
  sentences: [RMC, VTG, HDT, GGA, GST, ZDA, PLPS]
serial:
  port: "-"
  baud: 115200
maintenance:
  unlock_code: lps
