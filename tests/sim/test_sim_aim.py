"""Hand rotation: shortest arc at a bounded rate with roll fixed ('aim'), and Algorithm 4 ('paper').

Cases from reference/grasp.md: pure X, pure Y, combined X and Y, exactly and nearly antiparallel, and an
error angle that decreases every step; plus the paper's failure for combined targets.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sim import aim
from sim.kinematics import euler_to_matrix, matrix_to_euler
from sim.run import simulate
from sim.scenario import load_scenario

STEP = math.radians(1.0)  # aim_rate·dt at the defaults: the paper's 1° per step
PALM = np.zeros(3)


def aim_until_done(target, start=(0.0, 0.0, 0.0), steps=400):
    """Run aim_step toward a fixed target; return (rotations (n, 3, 3), errors (n,) rad)."""
    rot = euler_to_matrix(np.array(start))
    obj = np.array(target, dtype=float)
    rots, errors = [rot.copy()], [aim.aim_error(rot, PALM, obj)]
    for _ in range(steps):
        aim.aim_step(rot, PALM, obj, STEP)  # in place
        rots.append(rot.copy())
        errors.append(aim.aim_error(rot, PALM, obj))
    return np.array(rots), np.array(errors)


def test_pure_x_turns_about_x_only():
    rots, errors = aim_until_done([0.0, -0.11, 0.30])
    assert errors[-1] < 1e-12
    final = rots[-1]
    assert_allclose(final[:, 0], [1, 0, 0], atol=1e-12)  # lateral axis untouched
    assert_allclose(matrix_to_euler(final), [math.atan2(0.11, 0.30), 0, 0], atol=1e-12)


def test_pure_y_turns_about_y_only():
    rots, errors = aim_until_done([0.20, 0.0, 0.30])
    assert errors[-1] < 1e-12
    assert_allclose(rots[-1][:, 1], [0, 1, 0], atol=1e-12)  # fingers stay up
    assert_allclose(matrix_to_euler(rots[-1]), [0, math.atan2(0.20, 0.30), 0], atol=1e-12)


def test_combined_x_and_y_lands_on_target_with_thumb_below():
    rots, errors = aim_until_done([0.15, -0.11, 0.26])
    assert errors[-1] < 1e-12
    final = rots[-1]
    # roll fixed: the palm's lateral axis is horizontal and its finger axis points up
    assert abs(final[1, 0]) < 1e-9
    assert final[1, 1] > 0.9


def test_error_decreases_every_step_by_the_rate_then_snaps():
    _, errors = aim_until_done([0.15, -0.11, 0.26], steps=60)
    start = errors[0]
    n = math.ceil(start / STEP)
    assert np.all(np.diff(errors[: n + 1]) < 0)
    assert_allclose(np.diff(errors[:n]), -STEP, atol=1e-9)
    assert errors[n] < 1e-12 and np.all(errors[n:] < 1e-12)  # no chatter once there


def test_exactly_antiparallel_turns_about_the_palm_finger_axis():
    rots, errors = aim_until_done([0.0, 0.0, -0.30], steps=200)
    assert errors[0] == pytest.approx(math.pi)
    # every intermediate frame keeps the finger axis (+y): the turn is about it, no flip between steps
    assert_allclose(rots[:, :, 1], np.tile([0, 1, 0], (len(rots), 1)), atol=1e-12)
    n = math.ceil(math.pi / STEP)
    assert np.all(np.diff(errors[: n + 1]) < 0)
    assert errors[n] < 1e-12
    assert_allclose(rots[-1][:, 2], [0, 0, -1], atol=1e-12)


@pytest.mark.parametrize("offset", [1e-6, -1e-6, 1e-3])
def test_nearly_antiparallel_is_stable(offset):
    rots, errors = aim_until_done([offset, 0.0, -0.30], steps=200)
    n = math.ceil(errors[0] / STEP)
    assert np.all(np.diff(errors[: n + 1]) < 0)  # monotone: the axis does not flip
    assert errors[-1] < 1e-12
    # turned about (nearly) the finger axis, which stays up throughout
    assert rots[:, 1, 1].min() > 0.999


def test_nothing_to_aim_at_leaves_the_palm_alone():
    rot = np.eye(3)
    changed = aim.aim_step(rot, PALM, PALM.copy(), STEP)
    assert_allclose(rot, np.eye(3), atol=0)
    assert not changed
    # and one that is there already is not turned either (nothing left to do: no chatter)
    rot = euler_to_matrix(np.array([0.0, math.atan2(0.2, 0.3), 0.0]))
    before = rot.copy()
    assert not aim.aim_step(rot, PALM, np.array([0.2, 0.0, 0.3]), STEP)
    assert_allclose(rot, before, atol=0)


def test_aim_step_reports_a_turn_and_aim_errors_reads_a_batch():
    rot = np.eye(3)
    obj = np.array([0.15, -0.11, 0.26])
    assert aim.aim_step(rot, PALM, obj, STEP)
    err = math.acos(0.26 / np.linalg.norm(obj)) - STEP  # one step of the rate closer
    assert aim.aim_error(rot, PALM, obj) == pytest.approx(err, abs=1e-12)
    rots = np.stack([np.eye(3), rot])
    errors = aim.aim_errors(rots, np.zeros((2, 3)), np.stack([obj, obj]))
    assert_allclose(errors, [err + STEP, err], atol=1e-12)


def test_object_straight_below_needs_no_roll():
    rots, errors = aim_until_done([0.0, -0.3, 0.0], steps=120)
    assert errors[-1] < 1e-12 and np.isfinite(rots).all()
    assert_allclose(rots[-1][:, 2], [0, -1, 0], atol=1e-12)


def paper_until_done(target, steps=200):
    euler = np.zeros(3)
    forward = np.array([0.0, 0.0, 1.0])
    obj = np.array(target, dtype=float)
    rot = np.empty((3, 3))
    history = [euler.copy()]
    for _ in range(steps):
        aim.paper_step(euler, forward, PALM, obj, STEP, rot)  # euler and rot in place
        assert_allclose(rot, euler_to_matrix(euler), atol=1e-15)
        history.append(euler.copy())
    return np.array(history), aim.aim_error(rot, PALM, obj)


def test_paper_rotation_pure_x_and_pure_y_end_on_target():
    hist, err = paper_until_done([0.0, -0.11, 0.30])
    assert err < 1e-12
    assert_allclose(hist[-1], [math.atan2(0.11, 0.30), 0, 0])
    assert_allclose(np.abs(np.diff(hist[:10, 0])), STEP)  # Algorithm 4: one step of 1° at a time
    hist, err = paper_until_done([0.20, 0.0, 0.30])
    assert err < 1e-12
    assert_allclose(hist[-1], [0, math.atan2(0.20, 0.30), 0])


def test_paper_rotation_fails_for_a_combined_target():
    target = [0.15, -0.11, 0.26]
    hist, err = paper_until_done(target)
    theta = math.acos(0.26 / math.dist(target, (0, 0, 0)))
    assert_allclose(hist[-1][:2], [theta, theta])  # both Euler angles end at the full angle
    assert math.degrees(err) > 10.0
    _, aim_errors = aim_until_done(target)
    assert aim_errors[-1] < 1e-12


def test_paper_failure_in_the_full_simulation():
    paper = load_scenario("combined_xy", ["rotation=paper"])
    aimed = load_scenario("combined_xy")
    m_paper, m_aim = simulate([paper, aimed]).metrics
    assert m_paper.aim_error_deg > 10.0
    assert m_aim.aim_error_deg < 2.0
    assert not m_paper.passed and m_aim.passed


def test_object_behind_the_palm_is_turned_to_before_it_is_reached():
    behind = load_scenario("default", ["object.position=[0,0.04,-0.3]"])
    side = load_scenario("default", ["object.position=[0.3,0.04,0.0]"])
    for m in simulate([behind, side]).metrics:
        assert m.aim_error_deg < 2.0 and m.grasped and m.passed
