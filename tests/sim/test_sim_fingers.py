"""Finger closing with in-step contact (no pass-through at any size or rate), joint limits, opening."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sim import fingers
from sim.kinematics import local_positions
from sim.model import build_model
from sim.names import FINGER_JOINTS, HAND_PARTICLES
from sim.run import simulate
from sim.scenario import load_scenario

P = {name: i for i, name in enumerate(HAND_PARTICLES)}
IDX = FINGER_JOINTS.index


def only_index_proximal_moves():
    done = np.ones((3, 1, 5), dtype=bool)
    done[0, 0, 1] = False  # level 0 (proximal), finger 1 (index)
    return done


def test_contact_angle_found_inside_one_big_step():
    """A small ball on the index proximal's circle: one 1-rad step stops exactly at the contact angle."""
    model = build_model(
        load_scenario(
            "default", ["object.radius=0.005", "object.position=[0,0.005,0.3]", "hand.finger_rate=100"]
        )
    )  # Δ = 1 rad per step
    base = model.base[0, 1]
    rho = model.length[0, 1, 0] / 2  # proximal particle radius of turn
    r1 = model.slot_radius[0, 1, 0]
    phi_o = 1.2
    centre = base + rho * np.array([0.0, math.cos(phi_o), math.sin(phi_o)])
    q = model.joint_rest.copy()
    new_q, local = fingers.close_fingers(model, q, only_index_proximal_moves(), centre.reshape(3, 1))
    # |P(φ) − O| = 2ρ sin((φo − φ)/2) = r1 + r_o  ->  φ = φo − 2 asin((r1 + r_o) / 2ρ)
    expected = phi_o - 2 * math.asin((r1 + 0.005) / (2 * rho))
    assert_allclose(new_q[0, IDX("index_proximal_x")], expected, atol=1e-9)
    gap = np.linalg.norm(local[:, 0, P["index_proximal"]] - centre) - r1 - 0.005
    assert abs(gap) < 1e-9
    assert_allclose(local.transpose(1, 2, 0), local_positions(model, new_q), atol=1e-15)
    others = [j for j in range(len(FINGER_JOINTS)) if j != IDX("index_proximal_x")]
    assert_allclose(new_q[0, others], q[0, others])


def test_a_sphere_the_step_would_jump_over_is_caught():
    """Naive stepping (turn, then test) would put the sphere past the ball; the sweep test does not."""
    model = build_model(
        load_scenario(
            "default", ["object.radius=0.003", "object.position=[0,0.003,0.3]", "hand.finger_rate=160"]
        )
    )  # Δ = 1.6 rad in one step
    base, rho = model.base[0, 1], model.length[0, 1, 0] / 2
    reach = model.slot_radius[0, 1, 0] + 0.003
    centre = base + rho * np.array([0.0, math.cos(0.8), math.sin(0.8)])
    q = model.joint_rest.copy()
    start = local_positions(model, q)[0, P["index_proximal"]]
    jumped = q.copy()
    jumped[0, IDX("index_proximal_x")] = 1.6
    after = local_positions(model, jumped)[0, P["index_proximal"]]
    assert np.linalg.norm(start - centre) > reach and np.linalg.norm(after - centre) > reach  # jumped over
    new_q, _ = fingers.close_fingers(model, q, only_index_proximal_moves(), centre.reshape(3, 1))
    expected = 0.8 - 2 * math.asin(reach / (2 * rho))
    assert_allclose(new_q[0, IDX("index_proximal_x")], expected, atol=1e-9)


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
    done = fingers.joints_done(r.model, r.final.collided, r.final.finger_q)
    assert done.all()
    assert closed[IDX("middle_distal_x")] < r.model.joint_max[0, IDX("middle_distal_x")]


def test_release_opens_the_fingers_to_rest():
    r = simulate([load_scenario("release")])
    assert_allclose(r.final.finger_q, r.model.joint_rest)
    assert not r.final.collided[0, :15].any()
