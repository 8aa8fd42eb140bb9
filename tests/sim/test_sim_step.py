"""Algorithm 1 (explicit Euler, two passes), Algorithm 5 (collision cancellation), purity of step()."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sim import contact
from sim.model import build_model
from sim.names import OBJECT_INDEX, PHASES
from sim.run import simulate
from sim.scenario import load_scenario
from sim.state import initial_state
from sim.step import step


def test_one_euler_step_by_hand():
    sc = load_scenario("default")
    model = build_model(sc)
    s0 = initial_state(model)
    s1 = step(model, s0)
    dt, m_h, m_o = 0.01, 1.0, 0.5
    palm0, obj0 = np.array(sc.hand.start_position), np.array(sc.object.position)
    # pass 2 moves with the OLD velocity (0): nothing has moved yet
    assert_allclose(s1.pos[0, 0], palm0)
    assert_allclose(s1.pos[0, OBJECT_INDEX], obj0)
    # palm: the arm's velocity controller asks for approach_speed along the direction to the object,
    # scaled by cos(aim error) = forward · d with the palm still facing +z
    d = (obj0 - palm0) / np.linalg.norm(obj0 - palm0)
    f_palm = m_h * (0.25 * d[2] * d - 0.0) / dt
    assert_allclose(s1.force[0, 0], f_palm)
    assert_allclose(s1.vel[0, 0], 0.0 + f_palm / m_h * dt)
    # object: gravity only (it rests exactly at y = r, so the spring is not compressed)
    assert_allclose(s1.force[0, OBJECT_INDEX], [0.0, -9.8 * m_o, 0.0])
    assert_allclose(s1.vel[0, OBJECT_INDEX], [0.0, -0.098, 0.0])
    # the fingers' force is the palm's (the paper); they move rigidly with it
    assert_allclose(s1.force[0, 1:OBJECT_INDEX], np.tile(f_palm, (14, 1)))
    # second step: positions advance by the velocities of step 1
    s2 = step(model, s1)
    assert_allclose(s2.pos[0, 0], palm0 + s1.vel[0, 0] * dt)
    assert_allclose(s2.pos[0, OBJECT_INDEX], obj0 + s1.vel[0, OBJECT_INDEX] * dt)
    # the ground spring acts on the depth after this step's move, d' = r − (y + v·dt), and the velocity
    # it gives: F = (k·d' − c·(v + g·dt)) / (1 + c·dt/m) (backward Euler in y for this stiff force).
    # s1 rests at y = r moving down at 0.098 m/s: d' = 0.98 mm
    spring2 = (1000.0 * 0.098 * dt - 20.0 * (-0.098 - 9.8 * dt)) / (1 + 20.0 * dt / m_o)
    assert_allclose(spring2, 3.5)
    assert_allclose(s2.force[0, OBJECT_INDEX], [0.0, -9.8 * m_o + spring2, 0.0], atol=1e-12)
    v2 = -0.098 + (-9.8 * m_o + spring2) / m_o * dt
    assert_allclose(s2.vel[0, OBJECT_INDEX], [0.0, v2, 0.0])
    s3 = step(model, s2)
    d_next = 0.098 * dt - v2 * dt  # s2 is 0.98 mm down and moves another |v2|·dt
    spring3 = (1000.0 * d_next - 20.0 * (v2 - 9.8 * dt)) / (1 + 20.0 * dt / m_o)
    assert_allclose(s3.force[0, OBJECT_INDEX], [0.0, -9.8 * m_o + spring3, 0.0], atol=1e-12)
    assert_allclose(s2.t, [0.02])


def test_step_is_pure():
    model = build_model([load_scenario(n) for n in ("default", "small_object", "release")])
    state = initial_state(model)
    for _ in range(130):  # into closing for some of them
        state = step(model, state)
    copies = {k: np.array(v, copy=True) for k, v in vars(state).items() if isinstance(v, np.ndarray)}
    new = step(model, state)
    for k, v in copies.items():
        assert np.array_equal(getattr(state, k), v, equal_nan=True), k
    assert new is not state


def test_palm_contact_cancels_its_velocity():
    """Algorithm 5: at palm contact F = −m·v/dt, so the palm stops dead and never penetrates."""
    model = build_model(load_scenario("default"))
    s = initial_state(model)
    while not s.collided[0, 0]:
        s = step(model, s)
    v_contact = s.vel[0, 0].copy()
    assert np.linalg.norm(v_contact) > 0
    s2 = step(model, s)
    assert PHASES[s2.phase[0]] == "close"
    assert_allclose(s2.force[0, 0], -1.0 * v_contact / 0.01)
    assert_allclose(s2.vel[0, 0], 0.0, atol=1e-15)
    assert s.gap[0, 0] < model.eps[0, 0] and s2.gap[0, 0] > 0  # touching, not inside


def unit(v):
    return np.asarray(v, dtype=float) / np.linalg.norm(v)


def one_sphere_case(obj_vel, gap=0.0, obj_force=(0.0, 0.0, 0.0)):
    """The object (r = 0.04) beside the palm sphere (r = 0.04) along +z, the rest of the hand far away."""
    pos = np.zeros((3, 1, 16))
    pos[:, 0, 1:15] = np.array([5.0, 5.0, 5.0])[:, None]
    pos[:, 0, OBJECT_INDEX] = [0.0, 0.0, 0.08 + gap]
    vel = np.zeros((3, 1, 16))
    vel[:, 0, OBJECT_INDEX] = obj_vel
    diff = pos[:, :, :15] - pos[:, :, 15:16]
    gaps = np.sqrt((diff**2).sum(axis=0)) - 0.08
    force = np.array(obj_force, dtype=float)[:, None]
    return contact.cancel_into_hand(
        pos, vel, gaps, force, np.zeros((3, 1)), np.array([0.5]), np.array([0.01])
    )


def test_object_velocity_into_the_hand_is_cancelled_only_along_the_normal():
    # moving into the palm (−z) and sideways (+x): the normal part is removed, the tangential kept
    f = one_sphere_case([0.3, 0.0, -0.2])[:, 0]
    assert_allclose(f, [0.0, 0.0, 0.5 * 0.2 / 0.01])
    # gravity pushing it in is cancelled too (on the velocity it would get)
    f = one_sphere_case([0.0, 0.0, 0.0], obj_force=[0.0, 0.0, -4.9])[:, 0]
    assert_allclose(f, [0.0, 0.0, 4.9])


def test_object_contact_never_pulls_and_allows_closing_the_gap():
    assert_allclose(one_sphere_case([0.0, 0.0, 0.3]), 0.0)  # moving away: nothing
    # 1 mm away, approaching at 0.05 m/s (0.5 mm per step): allowed
    assert_allclose(one_sphere_case([0.0, 0.0, -0.05], gap=0.001), 0.0)
    # approaching at 0.2 m/s (2 mm per step): slowed to what closes the remaining 1 mm exactly
    f = one_sphere_case([0.0, 0.0, -0.2], gap=0.001)[:, 0]
    # (this step's move is already fixed and overruns the gap, so the next move may close nothing)
    assert_allclose(f, [0.0, 0.0, 0.5 * 0.2 / 0.01])
    # approaching at 0.05 m/s from 0.3 mm: after this step's 0.5 mm move nothing is left to close
    f = one_sphere_case([0.0, 0.0, -0.05], gap=0.0003)[:, 0]
    assert_allclose(f, [0.0, 0.0, 0.5 * 0.05 / 0.01])


@pytest.mark.parametrize("name", ["default", "combined_xy", "small_object", "heavy_object"])
def test_contact_stops_the_palm(name):
    m = simulate([load_scenario(name)]).metrics[0]
    assert m.palm_speed_after_contact is not None and m.palm_speed_after_contact < 1e-9
    assert m.max_penetration < 1e-4
