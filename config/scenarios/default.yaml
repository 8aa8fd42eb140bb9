# The normal case: a 0.5 kg ball on the ground ahead of and below the hand. The hand turns to it,
# reaches it, closes, lifts it 10 cm and carries it back toward the body.
name: default
dt: 0.01
duration: 6.0
gravity: true
rotation: aim
ground: support
object:
  position: [0.0, 0.04, 0.30]
  mass: 0.5
  radius: 0.04
hand:
  start_position: [0.0, 0.15, 0.0]
  lift_force: 12.0
  carry_to: [0.0, 0.30, 0.15]
