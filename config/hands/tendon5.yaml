# tendon5: one Feetech STS3215 per finger (STS protocol, 1 Mbaud, IDs 1-5), InMoov-style. Each
# servo winds a tendon that curls all of its finger's flexion joints together; the ratios are
# servo radians per joint radian (spool radius over each joint's pulley radius). The offset puts
# the open hand near one end of the servo's travel, so the whole curl fits in 0..4095 ticks
# around the centre tick. Spread (proximal_y) and the palm are not driven.
name: tendon5
buses:
  hand: {protocol: feetech-sts, port: /dev/ttyUSB0, baud: 1000000}
speed_limit: 3.0                # rad/s at each servo shaft

joints:                       # limits [lo, hi] in rad of every mapped joint
  thumb_proximal_x:       [0.0, 1.2]
  thumb_intermediate_x:   [0.0, 1.4]
  index_proximal_x:       [0.0, 1.6]
  index_intermediate_x:   [0.0, 1.8]
  index_distal_x:         [0.0, 1.4]
  middle_proximal_x:      [0.0, 1.6]
  middle_intermediate_x:  [0.0, 1.8]
  middle_distal_x:        [0.0, 1.4]
  ring_proximal_x:        [0.0, 1.6]
  ring_intermediate_x:    [0.0, 1.8]
  ring_distal_x:          [0.0, 1.4]
  pinky_proximal_x:       [0.0, 1.6]
  pinky_intermediate_x:   [0.0, 1.8]
  pinky_distal_x:         [0.0, 1.4]

unmapped: [palm, thumb_proximal_y, index_proximal_y, middle_proximal_y, ring_proximal_y,
  pinky_proximal_y]

servos:
  - id: 1
    model: sts3215
    bus: hand
    name: thumb_curl
    joints: {thumb_proximal_x: 1.2, thumb_intermediate_x: 0.9}
    offset: -1.35
    calibration: {zero: 2048, direction: 1, min: 1103, max: 2993}
    load_threshold: 400
  - id: 2
    model: sts3215
    bus: hand
    name: index_curl
    joints: {index_proximal_x: 1.2, index_intermediate_x: 1.0, index_distal_x: 0.8}
    offset: -2.42
    calibration: {zero: 2048, direction: -1, min: 406, max: 3690}
    load_threshold: 400
  - id: 3
    model: sts3215
    bus: hand
    name: middle_curl
    joints: {middle_proximal_x: 1.2, middle_intermediate_x: 1.0, middle_distal_x: 0.8}
    offset: -2.42
    calibration: {zero: 2048, direction: 1, min: 406, max: 3690}
    load_threshold: 400
  - id: 4
    model: sts3215
    bus: hand
    name: ring_curl
    joints: {ring_proximal_x: 1.2, ring_intermediate_x: 1.0, ring_distal_x: 0.8}
    offset: -2.42
    calibration: {zero: 2048, direction: -1, min: 406, max: 3690}
    load_threshold: 400
  - id: 5
    model: sts3215
    bus: hand
    name: pinky_curl
    joints: {pinky_proximal_x: 1.2, pinky_intermediate_x: 1.0, pinky_distal_x: 0.8}
    offset: -2.42
    calibration: {zero: 2048, direction: 1, min: 406, max: 3690}
    load_threshold: 400
