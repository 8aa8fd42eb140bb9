# The paper's rotation failure: a target that needs both X (pitch) and Y (yaw) rotation.
# With `rotation: paper` the hand turns to 90°/90° and misses; `rotation: aim` turns by the shortest arc.
name: combined_xy
object:
  position: [0.15, 0.04, 0.26]
  mass: 0.5
  radius: 0.04
