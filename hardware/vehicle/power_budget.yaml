# Power budget of the vehicle unit (one IMX296 camera, default configuration), worst case.
# tests/python/test_vehicle_hardware.py checks that the totals are the sums of their parts, that the
# 5 V load stays under the buck converter's derated rating and that the fuse carries the input
# current at the lowest supply voltage. hardware/vehicle/README.md "Power" explains the figures.
supply:
  nominal_v: 12.0
  min_v: 9.0                    # running engine, long cable, weak battery; cranking dips lower
  max_v: 16.0                   # normal operation; load dump is D1's job (README: Power)
buck:
  ref: PS1
  output_v: 5.0
  rating_w: 27.5                # 5 V x 5.5 A
  derating: 0.8                 # run it at no more than 80 % of its rating in a hot box
  efficiency: 0.90              # D36V50F5 at ~2 A out from 12 V in (Pololu's efficiency curve)
loads_5v:
  - {ref: U1, part: Raspberry Pi 5 4 GB, w: 8.0, note: "all four cores loaded (public measurements 6-8 W); lpsd at 300 fps uses about two"}
  - {ref: HS1, part: Active cooler fan at full speed, w: 0.7}
  - {ref: CAM1, part: IMX296 camera module, w: 0.6, note: "sensor and its regulators at 300 fps windowed; from the SBC's 3.3 V, counted here"}
  - {ref: U2, part: MAX3232E transceiver, w: 0.05, note: "1 mA quiescent plus one 3 kOhm load at +-5.4 V"}
total_5v_w: 9.35
losses:
  - {ref: PS1, part: buck converter, w: 1.04, note: "total_5v_w x (1 / efficiency - 1)"}
  - {ref: D2, part: reverse-polarity Schottky, w: 0.39, note: "0.45 V x 0.87 A"}
total_input_w: 10.78
fuse:
  ref: F1
  rating_a: 3.0                 # slow enough for C6's inrush; > 1.5 x the input current at min_v
