# default: noon, a tractor driving a pass across a field with a 100 m beacon grid (4 x 3
# beacons, 300 m x 200 m), the default vehicle camera of hardware/vehicle/cameras.yaml: Sony
# IMX296 (1456x1088, 3.45 um, global shutter, 10 bit) behind a 2.8 mm f/2 M12 lens (83.7 deg
# horizontal field of view) with a 10 nm 455 nm bandpass filter, windowed to a 1456x96 band on
# the horizon at 300 fps (60 fps full frame). The pass at 12 km/h (x 0 -> 200 m along y = 80 m,
# inside the field) keeps at least four beacons within 230 m of the front or the rear camera of
# lpsd's firmware/config/default.yaml rig (the same camera looking back); see docs/scenarios.md.
name: default
seed: 1
frames: 300
beacons:
  camera_fps: 300
  frames_per_chip: 2
  led: {radiant_flux_w: 0.5, peak_nm: 455, fwhm_nm: 20, pattern: omni}
  grid: {origin_m: [0, 0, 2.0], spacing_m: 100, nx: 4, ny: 3, first_id: 0}
  clock: {offsets: random, drift_ppm_sigma: 20}
optics:
  camera: {model: pinhole, fx: 811.6, fy: 811.6, cx: 727.5, cy: 543.5}
  focal_length_mm: 2.8
  f_number: 2.0
  transmission: 0.9
  filter: {center_nm: 455, fwhm_nm: 10, peak_transmission: 0.9}
  psf: gaussian
  psf_sigma_px: 0.48
sensor:
  model: imx296-sim
  width: 1456
  height: 1088
  pixel_size_um: 3.45
  quantum_efficiency: 0.5
  full_well_e: 10000
  read_noise_e: 3.0
  bit_depth: 10
  black_level_dn: 60
  shutter: global
  line_time_us: 15.0
  vblank_lines: 30
  exposure_us: 800  # a quarter of the frame: docs/detection.md "Exposure" (200 us: 0.81 detected)
  frame_rate_hz: 300
  frame_jitter_us: 5
  drop_probability: 0.001
  window: [0, 496, 1456, 96]
scene:
  sun: {elevation_deg: 60, azimuth_deg: 200}
  glints: {rate_per_mpx: 2}
atmosphere:
  scintillation_index: 0.4
  scintillation_reference_m: 200
  attenuation_db_per_km: 0.5
vehicle:
  T_body_camera: {position_m: [1.0, 0, 2.5], rpy_deg: [0, 0, 0]}
  trajectory:
    # Braking to a stop at the end of the pass at 1.7 m/s^2 (59-61 s), not at once.
    blend_s: 2.0
    waypoints:
      - {t_s: 0, position_m: [0, 80, 0], rpy_deg: [0, 0, 0]}
      - {t_s: 60, position_m: [200, 80, 0], rpy_deg: [0, 0, 0]}
