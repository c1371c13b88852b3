# Beacon map of the built-in default scenario (tests/scenarios/default.yaml): a 100 m grid of
# 4 x 3 beacons (ID = 4 row + column, as the scenario's grid numbers them), lights 2.0 m above
# the ground. The origin is a made-up field in the Netherlands.
version: 1
description: "default scenario field, 100 m grid (simulated)"
origin:
  lat_deg: 52.0
  lon_deg: 5.0
  h_m: 45.0
beacons:
  - id: 0
    name: "G0"
    enu_m: [0.0, 0.0, 2.0]
  - id: 1
    name: "G1"
    enu_m: [100.0, 0.0, 2.0]
  - id: 2
    name: "G2"
    enu_m: [200.0, 0.0, 2.0]
  - id: 3
    name: "G3"
    enu_m: [300.0, 0.0, 2.0]
  - id: 4
    name: "G4"
    enu_m: [0.0, 100.0, 2.0]
  - id: 5
    name: "G5"
    enu_m: [100.0, 100.0, 2.0]
  - id: 6
    name: "G6"
    enu_m: [200.0, 100.0, 2.0]
  - id: 7
    name: "G7"
    enu_m: [300.0, 100.0, 2.0]
  - id: 8
    name: "G8"
    enu_m: [0.0, 200.0, 2.0]
  - id: 9
    name: "G9"
    enu_m: [100.0, 200.0, 2.0]
  - id: 10
    name: "G10"
    enu_m: [200.0, 200.0, 2.0]
  - id: 11
    name: "G11"
    enu_m: [300.0, 200.0, 2.0]
