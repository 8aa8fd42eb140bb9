# An adult right hand as 15 spheres (see sim/geometry.py for the frames).
# Palm frame: origin at the palm sphere's centre, +z forward (the way the open palm faces, toward which
# the fingers close), +y the way the open fingers point, +x lateral toward the thumb.
# Lengths and radii in metres, angles in radians. Bone lengths are those of an adult hand (proximal
# phalanx of the index about 45 mm, intermediate 25 mm, distal 20 mm); each particle sits mid-bone.
palm_radius: 0.04
phalanx_mass: 1.0   # kg, the paper's mass for every phalanx particle

fingers:
  thumb:
    # On the lower, lateral edge of the palm. The base frame is turned 210° about the palm normal, so the
    # open thumb points down and out (-y, +x), then tilted 0.6 rad (34°) about the palm's lateral axis,
    # so it also stands forward out of the palm plane (the palmar abduction of a relaxed thumb) and
    # flexing sweeps its tip across, in front of the palm, toward the fingertips (opposition). Without
    # the tilt the tip curled in the palm plane and came no closer than 4 cm to the index tip: balls
    # under 2 cm radius were out of the thumb's reach.
    base: [0.012, -0.032, 0.015]
    base_rotation: [-0.6, 0.0, 3.6652]
    proximal: {length: 0.040, radius: 0.011}
    intermediate: {length: 0.032, radius: 0.010}
  index:
    base: [0.025, 0.046, 0.020]
    base_rotation: [0.0, 0.0, 0.0]
    proximal: {length: 0.045, radius: 0.010}
    intermediate: {length: 0.025, radius: 0.009}
    distal: {length: 0.020, radius: 0.008}
  middle:
    base: [0.007, 0.049, 0.020]
    base_rotation: [0.0, 0.0, 0.0]
    proximal: {length: 0.050, radius: 0.0105}
    intermediate: {length: 0.030, radius: 0.0095}
    distal: {length: 0.022, radius: 0.0085}
  ring:
    base: [-0.011, 0.046, 0.020]
    base_rotation: [0.0, 0.0, 0.0]
    proximal: {length: 0.047, radius: 0.010}
    intermediate: {length: 0.028, radius: 0.009}
    distal: {length: 0.021, radius: 0.008}
  pinky:
    base: [-0.028, 0.040, 0.020]
    base_rotation: [0.0, 0.0, 0.0]
    proximal: {length: 0.037, radius: 0.009}
    intermediate: {length: 0.020, radius: 0.008}
    distal: {length: 0.018, radius: 0.0075}

# Joint limits and the open (rest) pose. Flexion (_x) is positive toward the palm's forward axis;
# abduction (_proximal_y) turns about the palm normal at the finger's base.
joints:
  thumb_proximal_x: {min: 0.0, max: 1.3, rest: 0.0}
  thumb_proximal_y: {min: -0.4, max: 0.4, rest: 0.0}
  thumb_intermediate_x: {min: 0.0, max: 1.4, rest: 0.0}
  index_proximal_x: {min: 0.0, max: 1.6, rest: 0.0}
  index_proximal_y: {min: -0.3, max: 0.3, rest: 0.0}
  index_intermediate_x: {min: 0.0, max: 1.9, rest: 0.0}
  index_distal_x: {min: 0.0, max: 1.4, rest: 0.0}
  middle_proximal_x: {min: 0.0, max: 1.6, rest: 0.0}
  middle_proximal_y: {min: -0.3, max: 0.3, rest: 0.0}
  middle_intermediate_x: {min: 0.0, max: 1.9, rest: 0.0}
  middle_distal_x: {min: 0.0, max: 1.4, rest: 0.0}
  ring_proximal_x: {min: 0.0, max: 1.6, rest: 0.0}
  ring_proximal_y: {min: -0.3, max: 0.3, rest: 0.0}
  ring_intermediate_x: {min: 0.0, max: 1.9, rest: 0.0}
  ring_distal_x: {min: 0.0, max: 1.4, rest: 0.0}
  pinky_proximal_x: {min: 0.0, max: 1.6, rest: 0.0}
  pinky_proximal_y: {min: -0.3, max: 0.3, rest: 0.0}
  pinky_intermediate_x: {min: 0.0, max: 1.9, rest: 0.0}
  pinky_distal_x: {min: 0.0, max: 1.4, rest: 0.0}
