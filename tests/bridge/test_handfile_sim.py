"""The shipped one-servo-per-joint hands agree with the simulated hand they are driven from."""

import pytest

from bridge.handfile import load_hand
from bridge.jointmap import JointMap
from sim.geometry import load_geometry
from sim.names import FINGER_JOINTS


@pytest.mark.parametrize("name", ["mock25", "sim25"])
def test_joint_limits_cover_the_simulated_hand(name):
    hand = load_hand(name)
    geometry = load_geometry()
    for i, joint in enumerate(FINGER_JOINTS):
        lo, hi = hand.joint_limits[joint]
        assert lo <= geometry.joint_min[i] and hi >= geometry.joint_max[i], joint
    assert JointMap(hand).coverage_problems() == []
