# dxl5: a small Protocol 2.0 test hand (index finger + middle MCP/PIP), one XL330 per joint.
name: dxl5
buses:
  main: {protocol: dynamixel2, port: /dev/ttyUSB0, baud: 1000000}
speed_limit: 4.0
joints:
  index_proximal_x:      [-0.3, 1.6]
  index_intermediate_x:  [0.0, 1.9]
  index_distal_x:        [0.0, 1.4]
  middle_proximal_x:     [-0.3, 1.6]
  middle_intermediate_x: [0.0, 1.9]
unmapped: [palm, thumb, ring, pinky, index_proximal_y, middle_proximal_y, middle_distal_x]
servos:
  - {id: 1, model: xl330-m288, bus: main, name: index_mcp, joints: {index_proximal_x: 1.0},
     calibration: {zero: 2048, direction: 1, min: 1800, max: 3200}, load_threshold: 300}
  - {id: 2, model: xl330-m288, bus: main, joints: {index_intermediate_x: 1.0},
     calibration: {zero: 2048, direction: -1, min: 700, max: 2100}}
  - {id: 3, model: xl330-m288, bus: main, joints: {index_distal_x: 1.0},
     calibration: {zero: 2048, direction: 1, min: 2000, max: 3000}}
  - {id: 4, model: xl330-m288, bus: main, joints: {middle_proximal_x: 1.0},
     calibration: {zero: 2048, direction: 1, min: 1800, max: 3200}}
  - {id: 5, model: xl330-m288, bus: main, joints: {middle_intermediate_x: 1.0},
     calibration: {zero: 2048, direction: 1, min: 2000, max: 3300}}
