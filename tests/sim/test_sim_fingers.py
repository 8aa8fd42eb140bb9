"""Finger closing with in-step contact (no pass-through at any size or rate), joint limits, opening."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sim import fingers
from sim.kinematics import CHAIN_ROWS, local_positions
from sim.model import build_model
from sim.names import FINGER_JOINTS, HAND_PARTICLES
from sim.run import simulate
from sim.scenario import load_scenario

P = {name: i for i, name in enumerate(HAND_PARTICLES)}
IDX = FINGER_JOINTS.index


def only_index_proximal_moves():
    done = np.ones((3, 5), dtype=bool)
    done[0, 1] = False  # level 0 (proximal), finger 1 (index)
    return done


def close(model, q, done, obj_local):
    """One closing step of scenario 0: (new 19 finger joints, hand particles in the palm frame (15, 3))."""
    new_q, local = np.full(19, np.nan), np.full((15, 3), np.nan)
    fingers.close_fingers(model.par[0], q, done, obj_local, new_q, local, np.empty((CHAIN_ROWS, 3)))
    return new_q, local


def test_contact_angle_found_inside_one_big_step():
    """A small ball on the index proximal's circle: one 1-rad step stops exactly at the contact angle."""
    model = build_model(
        load_scenario(
            "default", ["object.radius=0.005", "object.position=[0,0.005,0.3]", "hand.finger_rate=100"]
        )
    )  # Δ = 1 rad per step
    base = model.knuckle[0, 1]
    rho = model.length[0, 1, 0] / 2  # proximal particle radius of turn
    r1 = model.slot_radius[0, 1, 0]
    phi_o = 1.2
    centre = base + rho * np.array([0.0, math.cos(phi_o), math.sin(phi_o)])
    q = model.joint_rest[0].copy()
    new_q, local = close(model, q, only_index_proximal_moves(), centre)
    # |P(φ) − O| = 2ρ sin((φo − φ)/2) = r1 + r_o  ->  φ = φo − 2 asin((r1 + r_o) / 2ρ)
    expected = phi_o - 2 * math.asin((r1 + 0.005) / (2 * rho))
    assert_allclose(new_q[IDX("index_proximal_x")], expected, atol=1e-9)
    gap = np.linalg.norm(local[P["index_proximal"]] - centre) - r1 - 0.005
    assert abs(gap) < 1e-9
    assert_allclose(local, local_positions(model, new_q[None])[0], atol=1e-15)
    others = [j for j in range(len(FINGER_JOINTS)) if j != IDX("index_proximal_x")]
    assert_allclose(new_q[others], q[others])


def test_a_sphere_the_step_would_jump_over_is_caught():
    """Naive stepping (turn, then test) would put the sphere past the ball; the sweep test does not."""
    model = build_model(
        load_scenario(
            "default", ["object.radius=0.003", "object.position=[0,0.003,0.3]", "hand.finger_rate=160"]
        )
    )  # Δ = 1.6 rad in one step
    base, rho = model.knuckle[0, 1], model.length[0, 1, 0] / 2
    reach = model.slot_radius[0, 1, 0] + 0.003
    centre = base + rho * np.array([0.0, math.cos(0.8), math.sin(0.8)])
    q = model.joint_rest.copy()
    start = local_positions(model, q)[0, P["index_proximal"]]
    jumped = q.copy()
    jumped[0, IDX("index_proximal_x")] = 1.6
    after = local_positions(model, jumped)[0, P["index_proximal"]]
    assert np.linalg.norm(start - centre) > reach and np.linalg.norm(after - centre) > reach  # jumped over
    new_q, _ = close(model, q[0], only_index_proximal_moves(), centre)
    expected = 0.8 - 2 * math.asin(reach / (2 * rho))
    assert_allclose(new_q[IDX("index_proximal_x")], expected, atol=1e-9)


def test_a_joint_with_nothing_in_reach_turns_by_the_rate_up_to_its_limit():
    model = build_model(load_scenario("default"))  # the ball far ahead of the open hand
    p = model.par[0]
    delta = p.finger_rate * p.dt
    done = np.zeros((3, 5), dtype=bool)
    far = np.array([0.0, 0.0, 5.0])
    q = model.joint_rest[0].copy()
    new_q, _ = close(model, q, done, far)
    flex = [IDX(j) for j in FINGER_JOINTS if not j.endswith("_proximal_y")]
    abd = [IDX(j) for j in FINGER_JOINTS if j.endswith("_proximal_y")]
    assert_allclose(new_q[flex], q[flex] + delta, atol=1e-15)
    assert_allclose(new_q[abd], q[abd])  # abduction holds
    # one step short of its limit a joint stops on it, not past it
    j = IDX("index_distal_x")
    q[j] = p.joint_max[j] - 0.25 * delta
    new_q, _ = close(model, q, done, far)
    assert new_q[j] == p.joint_max[j]
    # a done joint does not move
    done[2, 1] = True
    q = model.joint_rest[0].copy()
    new_q, _ = close(model, q, done, far)
    assert new_q[j] == q[j] and new_q[IDX("index_intermediate_x")] == q[IDX("index_intermediate_x")] + delta


def test_done_levels_by_contact_of_the_subtree_or_the_limit():
    model = build_model(load_scenario("default"))
    p = model.par[0]
    fq = model.joint_rest[0].copy()
    col = np.zeros(16, dtype=bool)
    done = np.zeros((3, 5), dtype=bool)
    fingers.done_levels(p, col, fq, done)
    # open hand, nothing touching: only the thumb's missing distal slot is done
    expected = np.zeros((3, 5), dtype=bool)
    expected[2, 0] = True
    assert_array_equal(done, expected)
    assert not fingers.all_done(done)
    # the middle intermediate touches: its own joint and the proximal that carries it are done,
    # the distal (further out, not touching) is not
    col[P["middle_intermediate"]] = True
    # the ring distal is at its limit: it alone is done
    fq[IDX("ring_distal_x")] = p.joint_max[IDX("ring_distal_x")]
    fingers.done_levels(p, col, fq, done)
    expected[0, 2] = expected[1, 2] = True
    expected[2, 3] = True
    assert_array_equal(done, expected)
    # everything touching: all done
    fingers.done_levels(p, np.ones(16, dtype=bool), fq, done)
    assert fingers.all_done(done)


def test_opening_moves_every_joint_toward_rest_by_the_rate():
    model = build_model(load_scenario("default"))
    p = model.par[0]
    delta = p.finger_rate * p.dt
    rest = model.joint_rest[0]
    fq = rest.copy()
    fq[IDX("index_proximal_x")] = rest[IDX("index_proximal_x")] + 3 * delta
    fq[IDX("thumb_intermediate_x")] = rest[IDX("thumb_intermediate_x")] + 0.5 * delta
    new_q = np.full(19, np.nan)
    assert fingers.open_fingers(p, fq, new_q)
    assert new_q[IDX("index_proximal_x")] == pytest.approx(rest[IDX("index_proximal_x")] + 2 * delta)
    assert new_q[IDX("thumb_intermediate_x")] == rest[IDX("thumb_intermediate_x")]  # lands on rest
    assert not fingers.open_fingers(p, rest.copy(), new_q)  # at rest: nothing moves
    assert_array_equal(new_q, rest)


def test_joints_at_limit():
    model = build_model([load_scenario("default")] * 2)
    fq = model.joint_rest.copy()
    j = IDX("pinky_distal_x")
    fq[1, j] = model.joint_max[1, j]
    at = fingers.joints_at_limit(model, fq)
    names = [n for n in FINGER_JOINTS if not n.endswith("_proximal_y")]
    assert at.shape == (2, len(names)) and not at[0].any()
    assert at[1].tolist() == [n == "pinky_distal_x" for n in names]


@pytest.mark.parametrize("radius", [0.01, 0.015, 0.02])
@pytest.mark.parametrize("rate", [2.0, 20.0, 60.0])
def test_no_pass_through_for_small_objects_at_high_rates(radius, rate):
    sc = load_scenario(
        "small_object",
        [
            f"object.radius={radius}",
            f"object.position=[0,{radius},0.3]",
            f"hand.finger_rate={rate}",
            "duration=3",
        ],
    )
    m = simulate([sc]).metrics[0]
    assert not m.pass_through
    assert m.max_penetration < 1e-4  # within 0.1 mm (the threshold is 1 mm)
    assert m.close_time is not None  # every joint finished: touching, or at its limit


def test_fingers_that_reach_nothing_stop_at_their_limits():
    m = simulate([load_scenario("small_object")]).metrics[0]
    assert "pinky" not in m.fingers_in_contact
    for j in ("pinky_proximal_x", "pinky_intermediate_x", "pinky_distal_x"):
        assert j in m.joints_at_limit
    r = simulate([load_scenario("small_object")])
    q = r.final.finger_q[0]
    model = r.model
    assert q[IDX("pinky_intermediate_x")] == model.joint_max[0, IDX("pinky_intermediate_x")]
    assert (q <= model.joint_max[0] + 1e-12).all() and (q >= model.joint_min[0] - 1e-12).all()


def test_closing_stops_each_chain_at_its_first_contact():
    r = simulate([load_scenario("default")], record=True)
    q = r.trajectory.q[:, 0, 6:]
    closed = q[-1]
    # abduction holds its rest value
    for f in ("thumb", "index", "middle", "ring", "pinky"):
        assert np.all(q[:, IDX(f"{f}_proximal_y")] == 0.0)
    # every flexion joint is monotone while closing and stops where its subtree touched
    assert np.all(np.diff(q[:, IDX("middle_proximal_x")]) >= 0)
    done = np.zeros((3, 5), dtype=bool)
    fingers.done_levels(r.model.par[0], r.final.collided[0], r.final.finger_q[0], done)
    assert done.all() and fingers.all_done(done)
    assert closed[IDX("middle_distal_x")] < r.model.joint_max[0, IDX("middle_distal_x")]


def test_release_opens_the_fingers_to_rest():
    r = simulate([load_scenario("release")])
    assert_allclose(r.final.finger_q, r.model.joint_rest)
    assert not r.final.collided[0, :15].any()
