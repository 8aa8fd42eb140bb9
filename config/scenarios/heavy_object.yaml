# A grasp whose lift force (12 N) is less than the object's weight (2 kg × 9.8 = 19.6 N): with
# `ground: support` the object stays on the ground and holds the hand down.
name: heavy_object
object:
  position: [0.0, 0.04, 0.30]
  mass: 2.0
  radius: 0.04
hand:
  lift_force: 12.0
