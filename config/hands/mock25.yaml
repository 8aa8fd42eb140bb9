# mock25: the simulated hand's 25 degrees of freedom, one XL330-M288 per joint, on a mock bus.
# IDs 1..19 drive the finger joints (direct drive: ratio 1, offset 0, zero at the centre tick 2048;
# directions differ per joint, as servos are mounted both ways). IDs 20..22 are a 3-axis wrist
# (palm_rx, palm_ry, palm_rz) and IDs 23..25 an arm's three linear axes (palm_tx, palm_ty, palm_tz),
# each a belt on a pulley of radius 1/3 m: servo angle = 3 rad/m x position + offset. A real hand
# usually leaves the palm to the arm: list those joints under `unmapped` instead.
name: mock25
buses:
  main: {protocol: mock, port: mock, baud: 1000000}
speed_limit: 4.0                # rad/s at each servo shaft

joints:                       # limits [lo, hi] of every mapped joint (rad; palm_t*: m)
  palm_rx:               [-1.6, 1.6]
  palm_ry:               [-3.1, 3.1]
  palm_rz:               [-3.1, 3.1]
  palm_tx:               [-0.4, 0.4]
  palm_ty:               [0.0, 0.6]
  palm_tz:               [-0.4, 0.6]
  thumb_proximal_x:       [-0.2, 1.3]
  thumb_proximal_y:       [-0.6, 0.6]
  thumb_intermediate_x:   [0.0, 1.4]
  index_proximal_x:       [-0.3, 1.6]
  index_proximal_y:       [-0.35, 0.35]
  index_intermediate_x:   [0.0, 1.9]
  index_distal_x:         [0.0, 1.4]
  middle_proximal_x:      [-0.3, 1.6]
  middle_proximal_y:      [-0.35, 0.35]
  middle_intermediate_x:  [0.0, 1.9]
  middle_distal_x:        [0.0, 1.4]
  ring_proximal_x:        [-0.3, 1.6]
  ring_proximal_y:        [-0.35, 0.35]
  ring_intermediate_x:    [0.0, 1.9]
  ring_distal_x:          [0.0, 1.4]
  pinky_proximal_x:       [-0.3, 1.6]
  pinky_proximal_y:       [-0.35, 0.35]
  pinky_intermediate_x:   [0.0, 1.9]
  pinky_distal_x:         [0.0, 1.4]

unmapped: []                  # every joint has a servo

servos:
  # thumb
  - id: 1
    model: xl330-m288
    bus: main
    name: thumb_mcp_flex
    joints: {thumb_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1853, max: 2936}
    load_threshold: 300
  - id: 2
    model: xl330-m288
    bus: main
    name: thumb_mcp_spread
    joints: {thumb_proximal_y: 1.0}
    calibration: {zero: 2048, direction: -1, min: 1592, max: 2504}
    load_threshold: 300
  - id: 3
    model: xl330-m288
    bus: main
    name: thumb_pip
    joints: {thumb_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1984, max: 3025}
    load_threshold: 300
  # index
  - id: 4
    model: xl330-m288
    bus: main
    name: index_mcp_flex
    joints: {index_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1788, max: 3156}
    load_threshold: 300
  - id: 5
    model: xl330-m288
    bus: main
    name: index_mcp_spread
    joints: {index_proximal_y: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1755, max: 2341}
    load_threshold: 300
  - id: 6
    model: xl330-m288
    bus: main
    name: index_pip
    joints: {index_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: -1, min: 769, max: 2112}
    load_threshold: 300
  - id: 7
    model: xl330-m288
    bus: main
    name: index_dip
    joints: {index_distal_x: 1.0}
    calibration: {zero: 2048, direction: -1, min: 1071, max: 2112}
    load_threshold: 300
  # middle
  - id: 8
    model: xl330-m288
    bus: main
    name: middle_mcp_flex
    joints: {middle_proximal_x: 1.0}
    calibration: {zero: 2048, direction: -1, min: 940, max: 2308}
    load_threshold: 300
  - id: 9
    model: xl330-m288
    bus: main
    name: middle_mcp_spread
    joints: {middle_proximal_y: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1755, max: 2341}
    load_threshold: 300
  - id: 10
    model: xl330-m288
    bus: main
    name: middle_pip
    joints: {middle_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1984, max: 3327}
    load_threshold: 300
  - id: 11
    model: xl330-m288
    bus: main
    name: middle_dip
    joints: {middle_distal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1984, max: 3025}
    load_threshold: 300
  # ring
  - id: 12
    model: xl330-m288
    bus: main
    name: ring_mcp_flex
    joints: {ring_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1788, max: 3156}
    load_threshold: 300
  - id: 13
    model: xl330-m288
    bus: main
    name: ring_mcp_spread
    joints: {ring_proximal_y: 1.0}
    calibration: {zero: 2048, direction: -1, min: 1755, max: 2341}
    load_threshold: 300
  - id: 14
    model: xl330-m288
    bus: main
    name: ring_pip
    joints: {ring_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: -1, min: 769, max: 2112}
    load_threshold: 300
  - id: 15
    model: xl330-m288
    bus: main
    name: ring_dip
    joints: {ring_distal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1984, max: 3025}
    load_threshold: 300
  # pinky
  - id: 16
    model: xl330-m288
    bus: main
    name: pinky_mcp_flex
    joints: {pinky_proximal_x: 1.0}
    calibration: {zero: 2048, direction: -1, min: 940, max: 2308}
    load_threshold: 300
  - id: 17
    model: xl330-m288
    bus: main
    name: pinky_mcp_spread
    joints: {pinky_proximal_y: 1.0}
    calibration: {zero: 2048, direction: -1, min: 1755, max: 2341}
    load_threshold: 300
  - id: 18
    model: xl330-m288
    bus: main
    name: pinky_pip
    joints: {pinky_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1984, max: 3327}
    load_threshold: 300
  - id: 19
    model: xl330-m288
    bus: main
    name: pinky_dip
    joints: {pinky_distal_x: 1.0}
    calibration: {zero: 2048, direction: -1, min: 1071, max: 2112}
    load_threshold: 300
  # wrist and arm
  - id: 20
    model: xl330-m288
    bus: main
    name: wrist_pitch
    joints: {palm_rx: 1.0}
    calibration: {zero: 2048, direction: 1, min: 984, max: 3112}
  - id: 21
    model: xl330-m288
    bus: main
    name: wrist_yaw
    joints: {palm_ry: 1.0}
    calibration: {zero: 2048, direction: -1, min: 7, max: 4089}
  - id: 22
    model: xl330-m288
    bus: main
    name: wrist_roll
    joints: {palm_rz: 1.0}
    calibration: {zero: 2048, direction: 1, min: 7, max: 4089}
  - id: 23
    model: xl330-m288
    bus: main
    name: arm_x
    joints: {palm_tx: 3.0}
    calibration: {zero: 2048, direction: 1, min: 1245, max: 2851}
  - id: 24
    model: xl330-m288
    bus: main
    name: arm_y
    joints: {palm_ty: 3.0}
    offset: -0.9
    calibration: {zero: 2048, direction: -1, min: 1441, max: 2655}
  - id: 25
    model: xl330-m288
    bus: main
    name: arm_z
    joints: {palm_tz: 3.0}
    offset: -0.3
    calibration: {zero: 2048, direction: 1, min: 1050, max: 3046}
