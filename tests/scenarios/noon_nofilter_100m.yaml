# noon_nofilter_100m: one beacon 100 m ahead against sunlit vegetation at noon, without a bandpass filter.
# The link budget's case (hardware/beacon/link_budget.yaml): 0.5 W 455 nm LED, 4 mm f/2 lens,
# 3.5 um pixels (0.05 deg), QE 0.5, at 300 fps, but a 50 us exposure: at the link budget's 200 us
# the unfiltered background fills 94 % of the well and the spot clips (S/B is the same; the
# electron counts are a quarter). The camera (3 m up) is pitched
# down so the beacon (2 m up) lies on the optical axis, centred on pixel (728, 544) with
# vegetation behind it; no scintillation, so truth.peak_sbr is the link budget's S/B.
name: noon_nofilter_100m
seed: 1100
frames: 300
beacons:
  camera_fps: 300
  frames_per_chip: 2
  led: {radiant_flux_w: 0.5, peak_nm: 455, fwhm_nm: 20, pattern: omni}
  list:
    - {id: 5, name: A, position_m: [100, 0, 2], clock_offset_s: 0.0012, drift_ppm: 30}
optics:
  camera: {model: pinhole, fx: 1142.857, fy: 1142.857, cx: 728, cy: 544}
  focal_length_mm: 4.0
  f_number: 2.0
  transmission: 0.9
  filter: none
  response_band_nm: [400, 700]
  psf: gaussian
  psf_sigma_px: 0.48
sensor:
  model: imx296-sim
  width: 1456
  height: 1088
  pixel_size_um: 3.5
  quantum_efficiency: 0.5
  full_well_e: 10000
  read_noise_e: 3.0
  bit_depth: 10
  shutter: global
  exposure_us: 50  # see above
  frame_rate_hz: 300
  window: [696, 512, 64, 64]
scene:
  sun: {elevation_deg: 60, azimuth_deg: 200}
vehicle:
  T_body_camera: {position_m: [0, 0, 3], rpy_deg: [0, 0.572939, 0]}
  trajectory:
    waypoints:
      - {t_s: 0, position_m: [0, 0, 0], rpy_deg: [0, 0, 0]}
