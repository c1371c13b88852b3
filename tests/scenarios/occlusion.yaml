# occlusion: the default pass (default.yaml: its scene, camera, grid and clocks, the grid as a
# list) with things passing between the camera and six of its beacons after they were
# identified: a person walking past a near one for 0.3 s (beacon 5, 100 m; beacon 1 again at
# 1.0 s), a vehicle in front of a far one (beacon 11, 370 m, 0.15 s), shorter blocks of beacons
# 2 and 7 (0.1 s and 0.03 s) and two of beacon 6 (20 ms, then 0.1 s). While blocked a beacon's
# spot is not drawn; the tracker must not report it (lps-eval's occluded_observations), and
# takes it up again when it comes back. See docs/scenarios.md and docs/detection.md.
name: occlusion
seed: 1
frames: 450
beacons:
  camera_fps: 300
  frames_per_chip: 2
  led: {radiant_flux_w: 0.5, peak_nm: 455, fwhm_nm: 20, pattern: omni}
  list:
    - {id: 0, name: G0, position_m: [0, 0, 2.0]}
    - {id: 1, name: G1, position_m: [100, 0, 2.0], occluded_s: [[1.0, 1.3]]}
    - {id: 2, name: G2, position_m: [200, 0, 2.0], occluded_s: [[0.7, 0.8]]}
    - {id: 3, name: G3, position_m: [300, 0, 2.0]}
    - {id: 4, name: G4, position_m: [0, 100, 2.0]}
    - {id: 5, name: G5, position_m: [100, 100, 2.0], occluded_s: [[0.6, 0.9]]}
    - {id: 6, name: G6, position_m: [200, 100, 2.0], occluded_s: [[0.5, 0.52], [1.1, 1.2]]}
    - {id: 7, name: G7, position_m: [300, 100, 2.0], occluded_s: [[0.8, 0.83]]}
    - {id: 8, name: G8, position_m: [0, 200, 2.0]}
    - {id: 9, name: G9, position_m: [100, 200, 2.0]}
    - {id: 10, name: G10, position_m: [200, 200, 2.0]}
    - {id: 11, name: G11, position_m: [300, 200, 2.0], occluded_s: [[0.6, 0.75]]}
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
