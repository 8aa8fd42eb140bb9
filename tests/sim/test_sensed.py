"""The physical hand's input to the step (sim.sensed): held joints stay at their measured angles,
sensed phalanges count as in contact, nothing applies in release, and an empty input changes nothing."""

import numpy as np
import pytest

from sim.kinematics import FINGER_Q0
from sim.model import build_model
from sim.names import HAND_PARTICLES, JOINT_INDEX, JOINTS, OBJECT_INDEX, PHASES
from sim.run import Simulation
from sim.scenario import load_scenario, with_overrides
from sim.sensed import Sensed, add_touches, as_sensed, hold_joints, no_sensing
from sim.state import CLOSE, RELEASE

IDX = JOINT_INDEX["index_proximal_x"]
ABD = JOINT_INDEX["index_proximal_y"]


def _par():
    return build_model([load_scenario("default")]).par[0]


def test_a_held_flexion_is_not_closed_beyond_its_angle_and_may_open():
    p = _par()
    held = np.full(len(JOINTS), np.nan)
    held[IDX] = 0.3
    fq = np.full(19, 0.5)
    assert hold_joints(p, held, fq)
    assert fq[IDX - FINGER_Q0] == 0.3  # closed beyond: set back to the held angle
    assert np.all(np.delete(fq, IDX - FINGER_Q0) == 0.5)  # NaN: free
    fq[:] = 0.2
    assert not hold_joints(p, held, fq)  # more open than held: unchanged
    assert np.all(fq == 0.2)


def test_a_held_angle_is_kept_within_the_joint_limits_and_abductions_are_not_held():
    p = _par()
    j = IDX - FINGER_Q0
    held = np.full(len(JOINTS), np.nan)
    held[IDX] = p.joint_min[j] - 1.0
    held[ABD] = -0.2
    fq = np.full(19, 0.1)
    fq[ABD - FINGER_Q0] = 0.1
    assert hold_joints(p, held, fq)
    assert fq[j] == p.joint_min[j]
    assert fq[ABD - FINGER_Q0] == 0.1


def test_sensed_touches_join_the_contact_flags_and_mark_the_object():
    col = np.zeros(OBJECT_INDEX + 1, dtype=bool)
    touch = np.zeros(len(HAND_PARTICLES), dtype=bool)
    add_touches(touch, col)
    assert not col.any()
    touch[HAND_PARTICLES.index("index_distal")] = True
    add_touches(touch, col)
    assert col[HAND_PARTICLES.index("index_distal")] and col[OBJECT_INDEX] and col.sum() == 2


def test_the_input_shapes_are_checked():
    with pytest.raises(ValueError, match=r"sensed.touch must have shape \(2, 15\)"):
        as_sensed(Sensed(np.zeros((2, 25)), np.zeros((2, 14), dtype=bool)), 2)


def _run_to(sim, phase, sensed=None, limit=2000):
    while PHASES[int(sim.state.phase[0])] != phase:
        sim.advance(1, sensed=sensed)
        assert sim.steps_done < limit, f"never reached {phase}"


def test_a_step_holds_the_sensed_joints_and_counts_the_sensed_phalanges_in_contact():
    sim = Simulation(build_model([load_scenario("default")]))
    _run_to(sim, "close")
    sim.advance(5)  # the fingers are closing
    angle = float(sim.state.q[0, IDX])
    assert angle > 0
    z = no_sensing(1)
    z.q[0, IDX] = angle
    distal = HAND_PARTICLES.index("index_distal")
    z.touch[0, distal] = True
    free = Simulation(build_model([load_scenario("default")]))
    free.advance(sim.steps_done + 10)
    for _ in range(10):
        sim.advance(1, sensed=z)
        assert sim.state.q[0, IDX] == angle
        assert sim.state.collided[0, distal] and sim.state.gap[0, distal] > 0.002  # sensed, not touching
    assert free.state.q[0, IDX] > angle + 0.05  # without the input the finger closed on


def test_sensed_contact_completes_the_grasp_and_the_hand_carries_the_object():
    """Every finger held where it is, every phalanx sensed in contact: the closing is over (the
    paper's "all hand particles collided"), the lift starts and the object is carried."""
    sc = with_overrides(load_scenario("default"), {"duration": 4.0})
    sim = Simulation(build_model([sc]))
    _run_to(sim, "close")
    sim.advance(10)
    z = no_sensing(1)
    z.q[0, FINGER_Q0:] = sim.state.q[0, FINGER_Q0:]
    z.touch[0, 1:] = True
    sim.advance(sim.total_steps - sim.steps_done, sensed=z)
    m = sim.metrics()[0]
    assert m.lifted and m.grasped and m.max_penetration < 1e-3
    assert m.drift < 2e-3


def test_nothing_is_held_or_sensed_in_release():
    sc = with_overrides(load_scenario("release"), {})
    sim = Simulation(build_model([sc]))
    _run_to(sim, "release", limit=10_000)
    sim.advance(3)
    z = no_sensing(1)
    z.q[0, FINGER_Q0:] = sim.state.q[0, FINGER_Q0:] - 0.3  # would close... is ignored: fingers open
    z.touch[0, :] = True
    before = sim.state.q[0, FINGER_Q0:].copy()
    sim.advance(5, sensed=z)
    assert int(sim.state.phase[0]) == RELEASE
    assert not sim.state.collided[0, HAND_PARTICLES.index("pinky_distal")]
    assert np.all(sim.state.q[0, FINGER_Q0:] <= before + 1e-12)


def test_an_empty_input_changes_nothing():
    sc = load_scenario("default")
    a, b = Simulation(build_model([sc])), Simulation(build_model([sc]))
    a.advance(a.total_steps)
    b.advance(b.total_steps, sensed=no_sensing(1))
    for x, y in zip(a.state, b.state, strict=True):
        np.testing.assert_array_equal(x, y)
    assert int(a.state.phase[0]) != CLOSE
