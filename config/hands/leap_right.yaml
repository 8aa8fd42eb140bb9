# leap_right: the LEAP Hand (right), 16 Dynamixel XC330-M288 on Protocol 2.0 at 4 Mbaud, IDs 0-15.
# Source: leap-hand/LEAP_Hand_API python/main.py and python/leap_hand_utils/leap_hand_utils.py:
# - IDs: index 0-3, middle 4-7, ring 8-11, thumb 12-15; per finger MCP side, MCP forward, PIP, DIP
#   (the API's "joint numbering"); DynamixelClient(motors, '/dev/ttyUSB0', 4000000).
# - Angles: a motor reads 180 degrees (tick 2048) at the flat home pose, the zero of the Allegro
#   convention (LEAPhand = allegro + 3.14159 rad), and a positive angle closes the joint: here zero
#   2048 and direction 1 for every servo, until `graspbridge calibrate` records the hand's own.
# - Tick ranges: the API's LEAPsim_limits (rad from the zero), the servo's min/max below.
# - Setup, as the API writes at start: Operating Mode (11) = 5, current-based position; Position P
#   Gain (84) 600, and 450 (0.75 x) on the side-to-side servos 0, 4, 8; I Gain (82) 0; D Gain (80)
#   200, and 150 on 0, 4, 8; Goal Current (102) 350 mA ("350 for the lite, 550 for the full hand").
#   Return Delay Time (9) 0: the LEAP readme's advice ("from 250 us to 0 us").
# - The sim's thumb has 3 joints; LEAP's has 4 motors. Here 12 turns the thumb across the palm
#   (thumb_proximal_y), 13 flexes its base (thumb_proximal_x), 14 its middle joint
#   (thumb_intermediate_x), and 15, the tip, follows thumb_intermediate_x (a `follow` servo).
# The LEAP Hand has no pinky; the palm is the arm's.
# What to change: the port (`--port`, or buses.hand.port); then run `graspbridge calibrate`.
name: leap_right
buses:
  hand: {protocol: dynamixel2, port: /dev/ttyUSB0, baud: 4000000}
speed_limit: 3.0                # rad/s at each servo shaft
setup:                          # written at start with torque off, verified; --no-setup skips it
  operating_mode: 5             # current-based position
  goal_current: 350             # mA
  position_p_gain: 600
  position_i_gain: 0
  position_d_gain: 200
  return_delay_time: 0

joints:                       # the API's LEAPsim_limits, rad from the flat home pose
  index_proximal_y: [-1.047, 1.047]
  index_proximal_x: [-0.314, 2.23]
  index_intermediate_x: [-0.506, 1.885]
  index_distal_x: [-0.366, 2.042]
  middle_proximal_y: [-1.047, 1.047]
  middle_proximal_x: [-0.314, 2.23]
  middle_intermediate_x: [-0.506, 1.885]
  middle_distal_x: [-0.366, 2.042]
  ring_proximal_y: [-1.047, 1.047]
  ring_proximal_x: [-0.314, 2.23]
  ring_intermediate_x: [-0.506, 1.885]
  ring_distal_x: [-0.366, 2.042]
  thumb_proximal_y: [-0.349, 2.094]
  thumb_proximal_x: [-0.47, 2.443]
  thumb_intermediate_x: [-1.2, 1.88]    # 1.90 for motor 14, 1.88 for the tip that follows it

unmapped: [palm, pinky]

servos:
  - id: 0
    model: xc330-m288
    bus: hand
    name: index_mcp_side
    joints: {index_proximal_y: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1365, max: 2731}
    setup: {position_p_gain: 450, position_d_gain: 150}   # the API's side-to-side gains
  - id: 1
    model: xc330-m288
    bus: hand
    name: index_mcp_flex
    joints: {index_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1843, max: 3502}
  - id: 2
    model: xc330-m288
    bus: hand
    name: index_pip
    joints: {index_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1718, max: 3277}
  - id: 3
    model: xc330-m288
    bus: hand
    name: index_dip
    joints: {index_distal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1809, max: 3379}
  - id: 4
    model: xc330-m288
    bus: hand
    name: middle_mcp_side
    joints: {middle_proximal_y: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1365, max: 2731}
    setup: {position_p_gain: 450, position_d_gain: 150}   # the API's side-to-side gains
  - id: 5
    model: xc330-m288
    bus: hand
    name: middle_mcp_flex
    joints: {middle_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1843, max: 3502}
  - id: 6
    model: xc330-m288
    bus: hand
    name: middle_pip
    joints: {middle_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1718, max: 3277}
  - id: 7
    model: xc330-m288
    bus: hand
    name: middle_dip
    joints: {middle_distal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1809, max: 3379}
  - id: 8
    model: xc330-m288
    bus: hand
    name: ring_mcp_side
    joints: {ring_proximal_y: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1365, max: 2731}
    setup: {position_p_gain: 450, position_d_gain: 150}   # the API's side-to-side gains
  - id: 9
    model: xc330-m288
    bus: hand
    name: ring_mcp_flex
    joints: {ring_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1843, max: 3502}
  - id: 10
    model: xc330-m288
    bus: hand
    name: ring_pip
    joints: {ring_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1718, max: 3277}
  - id: 11
    model: xc330-m288
    bus: hand
    name: ring_dip
    joints: {ring_distal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1809, max: 3379}
  - id: 12
    model: xc330-m288
    bus: hand
    name: thumb_rotation
    joints: {thumb_proximal_y: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1820, max: 3413}
  - id: 13
    model: xc330-m288
    bus: hand
    name: thumb_base
    joints: {thumb_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1742, max: 3641}
  - id: 14
    model: xc330-m288
    bus: hand
    name: thumb_middle
    joints: {thumb_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1266, max: 3274}
  - id: 15                      # LEAP's fourth thumb motor: moves with the middle joint
    model: xc330-m288
    bus: hand
    name: thumb_tip
    follow: {thumb_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1174, max: 3274}
