"""graspbridge.sim: the particle-system hand of Todesco's "Kinematic and Dynamic Hand Grasping Animation".

`sim` never imports `bridge`. The names of particles and joints used everywhere live in `sim.names`.
"""

__version__ = "0.1.0"
