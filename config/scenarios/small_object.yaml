# The paper's small-object failure: fingers stepping past a small sphere. Contact is found inside the
# step, so no phalanx passes through it.
name: small_object
object:
  position: [0.0, 0.02, 0.30]
  mass: 0.1
  radius: 0.02
