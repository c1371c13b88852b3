# Cameras of the vehicle unit: sensors, lenses, filters, mirrors and named configurations.
# hardware/vehicle/README.md explains the choices; tests/python/test_vehicle_hardware.py checks that
# every configuration names existing parts and that `default` is what tests/scenarios/default.yaml
# simulates (fx = focal length / pixel pitch, sensor size, pixel pitch, mount).
#
# Frame rate of a windowed readout: one frame takes (rows + vblank_min_lines) x line_time_us, so
# fps_max(rows) = 1e6 / ((rows + vblank_min_lines) * line_time_us). Rows set the rate, columns do not
# (these sensors read a full row in one line time whatever the horizontal crop).
sensors:
  imx296:
    name: Sony IMX296LLR (monochrome; IMX296LQR is the colour twin on the Raspberry Pi Global Shutter Camera)
    width: 1456
    height: 1088
    pixel_size_um: 3.45
    bit_depth: 10
    shutter: global
    # Linux imx296 driver (drivers/media/i2c/imx296.c): HMAX fixed at 1100 cycles of 74.25 MHz.
    line_time_us: 14.815
    # The driver's minimum frame length (VMAX) is the active height + 30 lines.
    vblank_min_lines: 30
    full_frame_fps: 60.3          # Sony's figure for 1456x1088 10 bit; the timing above gives 60.4
    # Approximate: EMVA 1288 data published for 3.45 um Pregius pixels is about 10 ke- and 2-3 e-;
    # the simulator's 10000 e- / 3.0 e- (tests/scenarios/default.yaml) round them conservatively.
    full_well_e: 10000
    read_noise_e: 3.0
    quantum_efficiency_455nm: 0.5 # the link budget's assumption (hardware/beacon/link_budget.yaml)
    csi_lanes: 1
  ov9281:
    name: OmniVision OV9281 (monochrome)
    width: 1280
    height: 800
    pixel_size_um: 3.0
    bit_depth: 10
    shutter: global
    # Linux ov9282 driver: 160 Mpixel/s in 10 bit (2 lanes x 400 MHz DDR / 10 bit), minimum line
    # length 1280 + 176 = 1456 pixels (continuous clock): 9.10 us.
    line_time_us: 9.10
    vblank_min_lines: 110         # the driver's minimum for the 1280x800 mode
    full_frame_fps: 120           # OmniVision's figure; the timing above gives 120.8
    full_well_e: null             # not in public data (datasheet under NDA)
    read_noise_e: null
    csi_lanes: 2
  imx477:
    name: Sony IMX477 (Raspberry Pi HQ Camera, colour Bayer)
    width: 4056
    height: 3040
    pixel_size_um: 1.55
    bit_depth: 12
    shutter: rolling
    # Raspberry Pi imx477 driver: line length 24000 pixels at an 840 MHz pixel rate, full resolution;
    # its 2x2 binned modes use 12740 pixels: 15.17 us per binned row.
    line_time_us: 28.571
    binned_2x2_line_time_us: 15.167
    vblank_min_lines: 48
    full_frame_fps: 10            # the driver's full-resolution mode; the timing above allows 11.3
    full_well_e: null             # not in public data
    read_noise_e: null
    csi_lanes: 2

lenses:
  m12_2.8mm_f2:
    focal_length_mm: 2.8
    f_number: 2.0
    mount: M12
    projection: pinhole
    image_format: 1/2.5"          # image circle >= 6.3 mm: covers the IMX296's 6.27 mm diagonal
    ir_cut: false                 # the bandpass filter takes the IR-cut filter's place
  m12_2.1mm_f2:
    focal_length_mm: 2.1
    f_number: 2.0
    mount: M12
    projection: pinhole           # with strong barrel distortion: calibrate k1..k3 or use fisheye
    image_format: 1/2.5"
    ir_cut: false
  m12_1.56mm_fisheye_f2:
    focal_length_mm: 1.56
    f_number: 2.0
    mount: M12
    projection: equidistant       # r = f * theta, model `fisheye` (docs/camera_models.md)
    image_format: 1/2.5"
    ir_cut: false
  m12_6mm_f2:
    focal_length_mm: 6.0
    f_number: 2.0
    mount: M12
    projection: pinhole
    image_format: 1/2.5"
    ir_cut: false
  cs_6mm_f1.2:
    focal_length_mm: 6.0
    f_number: 1.2                 # Raspberry Pi 6 mm wide-angle lens, f/1.2-16; run it at f/2
    mount: CS
    projection: pinhole
    image_format: 1/2"
    ir_cut: false

filters:
  bp455_10:
    center_nm: 455                # the beacons' royal-blue XT-E (hardware/beacon)
    fwhm_nm: 10
    peak_transmission: 0.9
    blocking_od: 4
    diameter_mm: 12.5
    # The passband moves blue with the angle of incidence: lambda(theta) = lambda0 *
    # sqrt(1 - (sin(theta) / n_eff)^2). n_eff is the coating's; 2.0 is typical for hard-coated
    # bandpass filters (check the datasheet). See README "Filter".
    effective_index: 2.0
  none:
    center_nm: null
    fwhm_nm: null
    peak_transmission: 1.0

mirrors:
  thesis_spherical_12mm:
    shape: spherical
    diameter_mm: 12.0             # thesis Table A-1
    focal_length_mm: -7.75
    radius_mm: 15.5
    price_usd: 35                 # thesis Section 5.1.1
    zenith_fov_deg: 127.5         # +-127.5 deg from the optical axis, 360 deg azimuth (thesis 5.1.1)

# Single-board computers: how many cameras one can read at once.
sbcs:
  rpi5: {name: Raspberry Pi 5, csi_ports: 2}
  cm4: {name: Raspberry Pi Compute Module 4 (on a carrier with both CSI ports), csi_ports: 2}

# Named configurations. `mount` (one camera) or `cameras` (several, each with a name and a mount).
# mount.position_m is the camera centre in the body frame (x forward, y left, z up; metres);
# mount.rpy_deg is the simulator's convention (docs/scenarios.md, vehicle.T_body_camera):
# R_body_camera = R(rpy) * [camera z -> body x, camera x -> body -y, camera y -> body -z], so
# [0, 0, 0] looks forward, yaw 90 looks left, pitch -90 looks up. README "Rig layouts" gives the
# matching rig-file entries (docs/camera_models.md).
configurations:
  default:
    sensor: imx296
    lens: m12_2.8mm_f2
    filter: bp455_10
    sbc: rpi5
    mount: {position_m: [1.0, 0, 2.5], rpy_deg: [0, 0, 0]}
    window: [0, 496, 1456, 96]    # [x, y, width, height]: the band on the horizon
    frame_rate_hz: 300
  long_range:
    sensor: imx296
    lens: m12_6mm_f2
    filter: bp455_10
    sbc: rpi5
    mount: {position_m: [1.0, 0, 2.5], rpy_deg: [0, 0, 0]}
    window: [0, 496, 1456, 96]
    frame_rate_hz: 300
  budget_ov9281:
    sensor: ov9281
    lens: m12_2.8mm_f2
    filter: bp455_10
    sbc: rpi5
    mount: {position_m: [1.0, 0, 2.5], rpy_deg: [0, 0, 0]}
    window: [0, 352, 1280, 96]
    frame_rate_hz: 300
  rolling_hq:
    sensor: imx477
    lens: cs_6mm_f1.2
    filter: bp455_10
    sbc: rpi5
    binning: 2                    # 2028x1520 of 3.1 um; full resolution allows only 68 rows at 300 fps
    mount: {position_m: [1.0, 0, 2.5], rpy_deg: [0, 0, 0]}
    window: [0, 712, 2028, 96]    # in binned pixels
    frame_rate_hz: 300
  fore_aft:
    sensor: imx296
    lens: m12_2.8mm_f2
    filter: bp455_10
    sbc: rpi5
    cameras:
      - {name: front, mount: {position_m: [1.0, 0, 2.5], rpy_deg: [0, 0, 0]}}
      - {name: rear, mount: {position_m: [0.9, 0, 2.5], rpy_deg: [0, 0, 180]}}
    window: [0, 496, 1456, 96]
    frame_rate_hz: 300
  all_round_2:
    sensor: imx296
    lens: m12_1.56mm_fisheye_f2
    filter: bp455_10
    sbc: rpi5
    cameras:
      - {name: front, mount: {position_m: [1.0, 0, 2.5], rpy_deg: [0, 0, 0]}}
      - {name: rear, mount: {position_m: [0.9, 0, 2.5], rpy_deg: [0, 0, 180]}}
    window: [0, 496, 1456, 96]
    frame_rate_hz: 300
  all_round_4:
    sensor: imx296
    lens: m12_2.1mm_f2
    filter: bp455_10
    sbc: rpi5
    sbc_count: 2                  # a Raspberry Pi 5 reads two cameras; see README
    cameras:
      - {name: front, mount: {position_m: [1.05, 0, 2.5], rpy_deg: [0, 0, 0]}}
      - {name: left, mount: {position_m: [0.95, 0.1, 2.5], rpy_deg: [0, 0, 90]}}
      - {name: rear, mount: {position_m: [0.85, 0, 2.5], rpy_deg: [0, 0, 180]}}
      - {name: right, mount: {position_m: [0.95, -0.1, 2.5], rpy_deg: [0, 0, -90]}}
    window: [0, 496, 1456, 96]
    frame_rate_hz: 300
  omni_thesis:
    sensor: imx296
    lens: m12_6mm_f2
    filter: bp455_10
    mirror: thesis_spherical_12mm
    sbc: rpi5
    mount: {position_m: [0.0, 0, 2.6], rpy_deg: [0, -90, 0]}   # looking up into the mirror
    window: null                  # the horizon is a ring in the image: full frames, 60 fps
    frame_rate_hz: 60
