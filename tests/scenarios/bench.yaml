# bench: four beacons on a workshop bench 5-10 m in front of a static camera, for
# `lps beacon bench` (docs/host_tools.md). The default vehicle camera (IMX296, 2.8 mm f/2, 10 nm
# filter, plus an ND 3 so the close spots do not saturate) windowed to a 1456x96 band at 300 fps,
# noon light, a 3 ms exposure so that frames straddling a chip boundary time it (the bench's
# chip-period method). Clock offsets keep chip boundaries off the 0.33 ms gap between exposures.
# IDs 3, 17 and 42 keep time within +-100 ppm; ID 7's oscillator runs 300 ppm fast (a failing
# beacon); the bench test of tests/python/test_beacon_bench.py expects 3, 17 and 7, not 42.
name: bench
seed: 7
frames: 600
beacons:
  camera_fps: 300
  frames_per_chip: 2
  led: {radiant_flux_w: 0.5, peak_nm: 455, fwhm_nm: 20, pattern: omni}
  list:
    - {id: 3, name: B3, position_m: [5.0, 1.2, 1.0], clock_offset_s: 0.013, drift_ppm: 20}
    - {id: 17, name: B17, position_m: [6.5, 0.3, 1.0], clock_offset_s: 0.101, drift_ppm: -40}
    - {id: 7, name: B7, position_m: [8.0, -0.6, 1.0], clock_offset_s: 0.057, drift_ppm: 300}
    - {id: 42, name: B42, position_m: [10.0, -1.6, 1.0], clock_offset_s: 0.1713, drift_ppm: 10}
optics:
  camera: {model: pinhole, fx: 811.6, fy: 811.6, cx: 727.5, cy: 543.5}
  focal_length_mm: 2.8
  f_number: 2.0
  transmission: 0.0009  # an ND 3 filter on the lens: at 5-10 m the spots would saturate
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
  exposure_us: 3000
  frame_rate_hz: 300
  frame_jitter_us: 0
  drop_probability: 0
  window: [0, 496, 1456, 96]
scene:
  sun: {elevation_deg: 60, azimuth_deg: 200}
vehicle:
  T_body_camera: {position_m: [0, 0, 1.0], rpy_deg: [0, 0, 0]}
  trajectory:
    waypoints:
      - {t_s: 0, position_m: [0, 0, 0], rpy_deg: [0, 0, 0]}
