# A marble-sized ball, too small for the power grasp (the paper's small-object failure, §5.1: "adjust
# ... the rotation of the entire hand, to better position itself to grasp the object no matter what
# size"). hand.grasp: auto chooses a pinch below the smallest ball the power grasp closes on (1.06 cm
# for human_right, from its geometry): the palm stops short, aimed so the ball sits where the thumb tip
# meets the index and middle tips, and those fingertips close on it and lift it.
name: pinch_small
object:
  position: [0.0, 0.01, 0.30]
  mass: 0.05
  radius: 0.01
hand:
  grasp: auto
  carry_to: [0.0, 0.30, 0.15]
