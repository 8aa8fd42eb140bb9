# Lift, then let go: the fingers open at t = 4 s and the object, never attached, falls to the ground.
name: release
release_at: 4.0
duration: 6.0
object:
  position: [0.0, 0.04, 0.30]
  mass: 0.5
  radius: 0.04
