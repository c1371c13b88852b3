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
    # The same camera looking back, 0.9 m ahead of the body origin (hardware/vehicle fore_aft):
    # one forward camera on a 100 m grid sees only three beacons in reach for part of the pass.
    - name: rear
      model: pinhole
      intrinsics: {width: 1456, height: 1088, fx: 811.6, fy: 811.6, cx: 727.5, cy: 543.5}
      R_body_camera: [[0, 0, -1], [1, 0, 0], [0, -1, 0]]
      t_body_camera_m: [0.9, 0.0, 2.5]
      pixel_sigma_px: 0.1
source:
  kind: synthetic
  scenario: ../../tests/scenarios/default.yaml
  pace: realtime
  cameras: [front, rear]  # one simulated camera each, mounted as the rig says
resection:
  half_space: none
  false_alarm_probability: 1.0e-3
  # A beacon's bearings of one epoch are fused with their centroids' sigmas, scaled by 1.5 (the
  # fits share the tracker's background patch, so their errors are correlated: measured 1.3-1.6x
  # on this pass), plus 0.0002 deg in quadrature for bias no fit sees (docs/lpsd.md "Bearing
  # sigma"). The old floor of 0.0015 deg weighted a bright beacon at 90 m (6e-6 rad) like one at
  # 200 m (2e-5 rad).
  min_bearing_sigma_deg: 0.0002
  fused_sigma_scale: 1.5
  # A beacon missing from an epoch (blink, SBR < 1 at 200-270 m) contributes its bearings of the
  # last 0.2 s, motion-compensated, while the filter knows the motion that carries them
  # (carry_over_max_motion_ratio); with this filter's rate sigma they are left out (docs/lpsd.md).
  carry_over_s: 0.2
filter:
  # A tractor on a pass: velocity wanders by ~0.2 m/s in a second, attitude rates by a few deg/s.
  # The library defaults (0.5 / 0.05) let fix noise into velocity and rate (predicted sigmas
  # 0.26 m/s, 0.08 rad/s), which the motion compensation then applies to 0.2 s old bearings.
  accel_psd_horizontal: 0.05
  accel_psd_vertical: 0.01
  angular_accel_psd: 0.005
  # A second, quiet model for the steady pass (an IMM, docs/resection.md "Pose filter"): a tractor
  # holding its speed under a governor and its line under autosteer, east/north acceleration of
  # ~0.03 m/s^2 RMS over a second. On the pass it averages fixes over seconds (default pass:
  # horizontal RMS 0.24 -> 0.17 cm, its weakest stretch's maximum 1.15 -> 0.53 cm); braking or
  # turning hands over to the model above within a few epochs.
  quiet_accel_psd_horizontal: 0.002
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
