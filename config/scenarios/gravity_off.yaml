# The paper's gravity toggle, used to test the hand and finger rotations alone: the object floats where
# it is put; the lift force then accelerates hand and object together.
name: gravity_off
gravity: false
object:
  position: [0.05, 0.12, 0.28]
  mass: 0.5
  radius: 0.04
