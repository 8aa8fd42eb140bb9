# differential8: a test hand of differential pairs. 8 Feetech SCS0009 (SCS protocol, 1 Mbaud), IDs
# 1-8, in 4 parallel pairs (index, middle, ring, pinky). It is not the AmazingHand, which pairs the
# thumb instead of a pinky and orders its servos otherwise: for that hand use amazinghand_right or
# amazinghand_left. In a pair the servos turning in opposite
# directions flex the finger and turning the same way spreads it:
#   s1 = flex + spread,  s2 = -flex + spread   (so flex = (s1 - s2)/2, spread = (s1 + s2)/2)
# with flex = <finger>_proximal_x and spread = <finger>_proximal_y. Per-servo offsets absorb the
# horn mounting; the thumb, the intermediate and distal joints and the palm are not driven.
name: differential8
buses:
  hand: {protocol: feetech-scs, port: /dev/ttyACM0, baud: 1000000}
speed_limit: 3.0                # rad/s at each servo shaft

joints:                       # limits [lo, hi] in rad of every mapped joint
  index_proximal_x:       [-0.6, 1.55]
  index_proximal_y:       [-0.35, 0.35]
  middle_proximal_x:      [-0.6, 1.55]
  middle_proximal_y:      [-0.35, 0.35]
  ring_proximal_x:        [-0.6, 1.55]
  ring_proximal_y:        [-0.35, 0.35]
  pinky_proximal_x:       [-0.6, 1.55]
  pinky_proximal_y:       [-0.35, 0.35]

unmapped: [palm, thumb, index_intermediate_x, index_distal_x, middle_intermediate_x,
  middle_distal_x, ring_intermediate_x, ring_distal_x, pinky_intermediate_x, pinky_distal_x]

servos:
  # index: servo 1 = flex + spread, servo 2 = -flex + spread
  - id: 1
    model: scs0009
    bus: hand
    name: index_a
    joints: {index_proximal_x: 1.0, index_proximal_y: 1.0}
    offset: 0.05
    calibration: {zero: 512, direction: 1, min: 315, max: 914}
    load_threshold: 300
  - id: 2
    model: scs0009
    bus: hand
    name: index_b
    joints: {index_proximal_x: -1.0, index_proximal_y: 1.0}
    offset: -0.03
    calibration: {zero: 512, direction: 1, min: 114, max: 712}
    load_threshold: 300
  # middle: servo 3 = flex + spread, servo 4 = -flex + spread
  - id: 3
    model: scs0009
    bus: hand
    name: middle_a
    joints: {middle_proximal_x: 1.0, middle_proximal_y: 1.0}
    calibration: {zero: 512, direction: 1, min: 306, max: 904}
    load_threshold: 300
  - id: 4
    model: scs0009
    bus: hand
    name: middle_b
    joints: {middle_proximal_x: -1.0, middle_proximal_y: 1.0}
    offset: 0.04
    calibration: {zero: 512, direction: -1, min: 298, max: 896}
    load_threshold: 300
  # ring: servo 5 = flex + spread, servo 6 = -flex + spread
  - id: 5
    model: scs0009
    bus: hand
    name: ring_a
    joints: {ring_proximal_x: 1.0, ring_proximal_y: 1.0}
    offset: -0.02
    calibration: {zero: 512, direction: -1, min: 124, max: 722}
    load_threshold: 300
  - id: 6
    model: scs0009
    bus: hand
    name: ring_b
    joints: {ring_proximal_x: -1.0, ring_proximal_y: 1.0}
    calibration: {zero: 512, direction: 1, min: 120, max: 718}
    load_threshold: 300
  # pinky: servo 7 = flex + spread, servo 8 = -flex + spread
  - id: 7
    model: scs0009
    bus: hand
    name: pinky_a
    joints: {pinky_proximal_x: 1.0, pinky_proximal_y: 1.0}
    offset: 0.03
    calibration: {zero: 512, direction: 1, min: 312, max: 910}
    load_threshold: 300
  - id: 8
    model: scs0009
    bus: hand
    name: pinky_b
    joints: {pinky_proximal_x: -1.0, pinky_proximal_y: 1.0}
    offset: -0.05
    calibration: {zero: 512, direction: -1, min: 315, max: 914}
    load_threshold: 300
