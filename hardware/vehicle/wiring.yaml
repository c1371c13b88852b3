# Wiring of the vehicle unit: SBC UART -> MAX3232 -> enclosure connector -> cable -> DB9 at the cab,
# the 12 V -> 5 V power path, and the camera's CSI link. Refs are bom.csv's; pins are the parts'
# own numbers (pinouts below). tests/python/test_vehicle_hardware.py checks that every ref is in the
# BOM, every pin is in its part's pin map, the Raspberry Pi header against BCM numbering, and that
# transmit meets receive along the serial chain. hardware/vehicle/README.md has the same as a table.
board: lps-vehicle-io
revision: A

sbc:
  ref: U1
  header: Raspberry Pi 40-pin (BCM numbering)
  uart:
    # Raspberry Pi 5: UART0 on GPIO14/15 with `dtparam=uart0=on` in config.txt -> /dev/ttyAMA0.
    # (Pi 4 / CM4: `dtoverlay=disable-bt` gives GPIO14/15 the PL011 instead of the mini UART,
    # whose baud rate follows the core clock.)
    device: /dev/ttyAMA0
    config_txt: dtparam=uart0=on
    txd: {gpio: 14, pin: 8}
    rxd: {gpio: 15, pin: 10}
    levels: 3.3 V CMOS          # never connect RS-232 levels (+-5..15 V) to these pins
  baud_rates: [9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600]
  transceiver_max_baud: 250000  # U2 (MAX3232E class); 460800/921600 need a MAX3237E or USB-serial

# Pin maps of the parts the nets touch.
pinouts:
  U1:  # Raspberry Pi 40-pin header
    1: 3V3
    2: 5V
    3: GPIO2
    4: 5V
    5: GPIO3
    6: GND
    7: GPIO4
    8: GPIO14
    9: GND
    10: GPIO15
    11: GPIO17
    12: GPIO18
    13: GPIO27
    14: GND
    15: GPIO22
    16: GPIO23
    17: 3V3
    18: GPIO24
    19: GPIO10
    20: GND
    21: GPIO9
    22: GPIO25
    23: GPIO11
    24: GPIO8
    25: GND
    26: GPIO7
    27: GPIO0
    28: GPIO1
    29: GPIO5
    30: GND
    31: GPIO6
    32: GPIO12
    33: GPIO13
    34: GND
    35: GPIO19
    36: GPIO16
    37: GPIO26
    38: GPIO20
    39: GND
    40: GPIO21
  U2:  # MAX3232 (SOIC-16 / TSSOP-16)
    1: C1+
    2: V+
    3: C1-
    4: C2+
    5: C2-
    6: V-
    7: T2OUT
    8: R2IN
    9: R2OUT
    10: T2IN
    11: T1IN
    12: R1OUT
    13: R1IN
    14: T1OUT
    15: GND
    16: VCC
  J1:  # Deutsch DT04-6P on the enclosure (P1, DT06-6S, on the cable: same numbers)
    1: +12V_IN
    2: GND_PWR
    3: RS232_TXD
    4: RS232_RXD
    5: RS232_GND
    6: SCREEN
  P1:
    1: +12V_IN
    2: GND_PWR
    3: RS232_TXD
    4: RS232_RXD
    5: RS232_GND
    6: SCREEN
  J2:  # DB9 female at the cab, DCE-style (like a GNSS receiver): straight cable to a DTE port
    1: DCD
    2: RXD
    3: TXD
    4: DTR
    5: GND
    6: DSR
    7: RTS
    8: CTS
    9: RI
  PS1:  # Pololu D36V50F5
    VIN: VIN
    GND: GND
    VOUT: VOUT
    EN: EN
    PG: PG
  F1: {1: IN, 2: OUT}
  D1: {A: anode, K: cathode}
  D2: {A: anode, K: cathode}
  C6: {"+": positive, "-": negative}
  CAM1:  # 15-pin 1 mm camera connector (Raspberry Pi camera pinout)
    1: GND
    2: CAM_D0_N
    3: CAM_D0_P
    4: GND
    5: CAM_D1_N
    6: CAM_D1_P
    7: GND
    8: CAM_CK_N
    9: CAM_CK_P
    10: GND
    11: CAM_IO0
    12: CAM_IO1
    13: CAM_SCL
    14: CAM_SDA
    15: CAM_3V3

# Nets: each lists the pins it joins, as REF.PIN.
nets:
  # serial, logic side (on PCB1)
  - {net: UART_TXD_3V3, pins: [U1.8, U2.11], note: "SBC transmits into T1IN"}
  - {net: UART_RXD_3V3, pins: [U1.10, U2.12], note: "R1OUT drives the SBC's receive pin"}
  - {net: 3V3, pins: [U1.1, U2.16], note: "MAX3232 at 3.3 V: its outputs stay within the SBC's 3.3 V"}
  # serial, RS-232 side
  - {net: RS232_TXD, pins: [U2.14, J1.3, P1.3, J2.2], note: "unit transmits on DB9 pin 2 (DCE-style)"}
  - {net: RS232_RXD, pins: [U2.13, J1.4, P1.4, J2.3], note: "unit receives on DB9 pin 3"}
  - {net: RS232_GND, pins: [U1.9, U2.15, J1.5, P1.5, J2.5], note: "signal ground on its own core, not the power return"}
  - {net: SCREEN, pins: [P1.6], note: "screen bonded to the tractor chassis at the cab end only"}
  # power
  - {net: +12V_TRACTOR, pins: [F1.1], note: "switched 12 V (ignition) tap, fused at the tap"}
  - {net: +12V_FUSED, pins: [F1.2, P1.1, J1.1, D1.K, D2.A]}
  - {net: +12V_PROTECTED, pins: [D2.K, C6.+, PS1.VIN]}
  - {net: GND_PWR, pins: [P1.2, J1.2, D1.A, C6.-, PS1.GND, U1.6]}
  - {net: +5V, pins: [PS1.VOUT, U1.2, U1.4], note: "back-feeds the Pi's 5 V rail from the header"}

power_rails:
  - {rail: +12V_FUSED, nominal_v: 12.0, range_v: [9.0, 16.0], source: F1, note: "tractor 12 V system; cranking dips and load dump, README: Power"}
  - {rail: +12V_PROTECTED, nominal_v: 11.6, max_v: 42.1, source: D2, note: "D1 clamps a suppressed load dump to 42.1 V, under PS1's 50 V"}
  - {rail: +5V, nominal_v: 5.0, max_a: 5.5, source: PS1, loads: [U1, HS1, CAM1, U2]}
  - {rail: 3V3, nominal_v: 3.3, source: U1, loads: [U2, CAM1], note: "the SBC's own regulator; CAM1 draws it through CBL1"}

camera:
  ref: CAM1
  cable: CBL1
  sbc_connector: {ref: U1, name: CAM/DISP 0, pins: 22, pitch_mm: 0.5}
  camera_connector: {ref: CAM1, pins: 15, pitch_mm: 1.0}
  lanes: 1                      # the IMX296 module uses one MIPI data lane (D0) and the clock
  control: I2C on the connector (CAM_SCL/CAM_SDA); CAM_IO0 enables the camera's power
  power: 3.3 V from the SBC on CAM_3V3
  max_cable_mm: 300             # CSI stays inside the enclosure
