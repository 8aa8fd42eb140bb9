"""Algorithm 1 (explicit Euler, two passes), Algorithm 5 (collision cancellation), purity of step()."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sim import contact, integrate
from sim.model import build_model
from sim.names import HAND_PARTICLES, OBJECT_INDEX, PHASES
from sim.run import simulate
from sim.scenario import load_scenario
from sim.state import LIFT, initial_state
from sim.step import step


def test_one_euler_step_by_hand():
    # the paper's ground (a spring, on until the hand first touches the object) to check its numbers
    sc = load_scenario("default", ["ground=paper"])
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


def test_the_support_ground_holds_a_resting_object_exactly_whatever_its_mass():
    # ground: support is a rigid floor: F = m·((r − y')/dt − v)/dt − F_other, so gravity is cancelled
    for mass in (0.01, 0.5, 2.0):
        model = build_model(load_scenario("default", [f"object.mass={mass}", "duration=0.5"]))
        s = initial_state(model)
        for _ in range(30):
            s = step(model, s)
            assert_allclose(s.force[0, OBJECT_INDEX], [0.0, 0.0, 0.0], atol=1e-9)
            assert_allclose(s.vel[0, OBJECT_INDEX], 0.0, atol=1e-12)
            assert_allclose(s.pos[0, OBJECT_INDEX, 1], 0.04, atol=1e-12)


def test_the_support_ground_stops_a_falling_object_on_it_without_sinking_or_bouncing():
    sc = load_scenario("default", ["object.position=[0.0,0.1,0.3]", "object.mass=2.0", "duration=1.0"])
    r = simulate([sc], record=True)
    y = r.trajectory.pos[:, 0, OBJECT_INDEX, 1]
    assert y.min() >= 0.04 - 1e-9  # never below its radius
    landed = int(np.argmax(y <= 0.04 + 1e-9))
    assert 0 < landed and np.all(np.abs(y[landed:] - 0.04) < 1e-9)  # and stays, no bounce


def test_step_is_pure():
    model = build_model([load_scenario(n) for n in ("default", "small_object", "release")])
    state = initial_state(model)
    for _ in range(130):  # into closing for some of them
        state = step(model, state)
    copies = {k: np.array(v, copy=True) for k, v in state._asdict().items()}
    assert len(copies) == len(state._fields)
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
    """The object (r = 0.04, m = 0.5) beside the palm sphere (r = 0.04) along +z, the rest of the hand far
    away, dt = 0.01; the palm at rest. Returns the force the contact gives the object (N)."""
    p = build_model(load_scenario("default")).par[0]
    assert (p.object_mass, p.dt, p.reach[0]) == (0.5, 0.01, 0.08)
    pos = np.zeros((16, 3))
    pos[1:15] = 5.0
    pos[OBJECT_INDEX] = [0.0, 0.0, 0.08 + gap]
    gaps = np.linalg.norm(pos[:15] - pos[OBJECT_INDEX], axis=1) - p.reach
    f_obj_total = np.array(obj_force, dtype=float)
    stored = np.zeros(3)
    f_palm = np.zeros(3)
    vo = np.array(obj_vel, dtype=float)
    contact.cancel_into_hand(p, pos, gaps, np.zeros(3), vo, f_palm, f_obj_total, stored)
    assert_allclose(f_obj_total, np.add(obj_force, stored), atol=1e-15)  # added to the object's total
    assert_allclose(f_palm, 0.0, atol=0)  # the palm's is left alone
    return stored


def test_object_velocity_into_the_hand_is_cancelled_only_along_the_normal():
    # moving into the palm (−z) and sideways (+x): the normal part is removed, the tangential kept
    f = one_sphere_case([0.3, 0.0, -0.2])
    assert_allclose(f, [0.0, 0.0, 0.5 * 0.2 / 0.01])
    # gravity pushing it in is cancelled too (on the velocity it would get)
    f = one_sphere_case([0.0, 0.0, 0.0], obj_force=[0.0, 0.0, -4.9])
    assert_allclose(f, [0.0, 0.0, 4.9])


def test_object_contact_never_pulls_and_allows_closing_the_gap():
    assert_allclose(one_sphere_case([0.0, 0.0, 0.3]), 0.0)  # moving away: nothing
    # 1 mm away, approaching at 0.05 m/s (0.5 mm per step): allowed
    assert_allclose(one_sphere_case([0.0, 0.0, -0.05], gap=0.001), 0.0)
    # approaching at 0.2 m/s (2 mm per step): slowed to what closes the remaining 1 mm exactly
    f = one_sphere_case([0.0, 0.0, -0.2], gap=0.001)
    # (this step's move is already fixed and overruns the gap, so the next move may close nothing)
    assert_allclose(f, [0.0, 0.0, 0.5 * 0.2 / 0.01])
    # approaching at 0.05 m/s from 0.3 mm: after this step's 0.5 mm move nothing is left to close
    f = one_sphere_case([0.0, 0.0, -0.05], gap=0.0003)
    assert_allclose(f, [0.0, 0.0, 0.5 * 0.05 / 0.01])


@pytest.mark.parametrize("name", ["default", "combined_xy", "small_object", "heavy_object"])
def test_contact_stops_the_palm(name):
    m = simulate([load_scenario(name)]).metrics[0]
    assert m.palm_speed_after_contact is not None and m.palm_speed_after_contact < 1e-9
    assert m.max_penetration < 1e-4


def oblique_sphere_case(obj_vel, palm_vel=(0.0, 0.0, 0.0)):
    """The object touching the index distal sphere along n = (1, 2, 2)/3 (not a coordinate axis), every
    other hand sphere far away. Returns the force the contact gives the object (N)."""
    p = build_model(load_scenario("default")).par[0]
    i = HAND_PARTICLES.index("index_distal")
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    pos = np.full((16, 3), 5.0)
    pos[i] = [0.1, 0.2, 0.3]
    pos[OBJECT_INDEX] = pos[i] + p.reach[i] * n
    gaps = np.linalg.norm(pos[:15] - pos[OBJECT_INDEX], axis=1) - p.reach
    assert abs(gaps[i]) < 1e-15 and np.delete(gaps, i).min() > 1.0
    stored, f_obj_total = np.zeros(3), np.zeros(3)
    vp, vo = np.array(palm_vel, dtype=float), np.array(obj_vel, dtype=float)
    contact.cancel_into_hand(p, pos, gaps, vp, vo, np.zeros(3), f_obj_total, stored)
    assert_allclose(f_obj_total, stored, atol=0)
    return stored


def test_object_moving_into_a_sphere_is_pushed_out_along_its_normal():
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    t = np.array([2.0, -1.0, 0.0]) / np.sqrt(5.0)  # ⟂ n
    # into the sphere at 0.3 m/s (and sliding along it): F = m_o·0.3/dt along +n = 15·n = (5, 10, 10) N
    f = oblique_sphere_case(-0.3 * n + 0.1 * t)
    assert_allclose(f, [5.0, 10.0, 10.0], rtol=1e-12)
    assert f @ n > 0  # outward, away from the sphere's centre
    # the same approach made by the hand (the sphere moves with the palm into a resting object)
    assert_allclose(oblique_sphere_case([0.0, 0.0, 0.0], palm_vel=0.3 * n), [5.0, 10.0, 10.0], rtol=1e-12)
    # moving away from it: nothing, and a contact never pulls
    assert_allclose(oblique_sphere_case(0.3 * n + 0.1 * t), 0.0, atol=0)
    assert_allclose(oblique_sphere_case(0.3 * t), 0.0, atol=0)  # sliding along it


def test_euler_pass_moves_by_the_old_velocity_and_accelerates_by_the_force():
    x, v, f = np.array([1.0, 2.0, 3.0]), np.array([0.5, -1.0, 2.0]), np.array([3.0, 0.0, -6.0])
    x_new, v_new = np.full(3, np.nan), np.full(3, np.nan)
    integrate.euler_pass(x, v, f, 2.0, 0.1, x_new, v_new)
    assert_allclose(x_new, [1.05, 1.9, 3.2], rtol=1e-15)  # x + v·dt, the OLD velocity
    assert_allclose(v_new, [0.65, -1.0, 1.7], rtol=1e-15)  # v + F·dt/m
    assert_allclose(x, [1.0, 2.0, 3.0], atol=0)  # inputs untouched
    assert_allclose(v, [0.5, -1.0, 2.0], atol=0)


def test_step_integrates_palm_and_object_with_the_old_velocities():
    """In lift, away from the object: the palm feels only the arm's 12 N, the object only its weight."""
    model = build_model(load_scenario("default"))
    p = model.par[0]
    assert (p.lift_force, p.palm_mass, p.object_mass, p.dt) == (12.0, 1.0, 0.5, 0.01)
    s = initial_state(model)
    pos, vel = s.pos.copy(), np.zeros_like(s.vel)
    pos[0, OBJECT_INDEX] = [0.4, 0.5, 0.6]  # in the air, far from the hand
    vel[0, 0] = [0.2, -0.1, 0.05]
    vel[0, OBJECT_INDEX] = [-0.1, 0.3, 0.2]
    gap, col = s.gap.copy(), s.collided.copy()
    contact.contacts(p, pos[0], gap[0], col[0])
    assert not col.any()
    s = s._replace(
        pos=pos,
        vel=vel,
        gap=gap,
        collided=col,
        phase=np.array([LIFT], dtype=np.int8),
        lift_start=pos[:, 0, 1],
    )
    s1 = step(model, s)
    assert s1.phase[0] == LIFT
    assert_allclose(s1.pos[0, 0], [0.002, 0.149, 0.0005], rtol=1e-13)  # x + v·dt
    assert_allclose(s1.vel[0, 0], [0.2, 0.02, 0.05], rtol=1e-13)  # v + (0, 12, 0)·dt/1
    assert_allclose(s1.force[0, 0], [0.0, 12.0, 0.0], atol=0)
    assert_allclose(s1.pos[0, OBJECT_INDEX], [0.399, 0.503, 0.602], rtol=1e-13)
    assert_allclose(s1.vel[0, OBJECT_INDEX], [-0.1, 0.202, 0.2], rtol=1e-13)  # v + (0, −4.9, 0)·dt/0.5
    assert_allclose(s1.force[0, OBJECT_INDEX], [0.0, -4.9, 0.0], atol=1e-15)
    assert_allclose(s1.stored_force[0], 0.0, atol=0)
    # the kinematic phalanges move rigidly with the palm: by the palm's old velocity
    assert_allclose(s1.pos[0, 1:OBJECT_INDEX], pos[0, 1:OBJECT_INDEX] + [0.002, -0.001, 0.0005], atol=1e-15)
    assert_allclose(s1.vel[0, 1:OBJECT_INDEX], np.tile([0.2, -0.1, 0.05], (14, 1)), atol=1e-12)
    # the next step moves by the velocity the first one gave
    s2 = step(model, s1)
    assert_allclose(s2.pos[0, 0], [0.004, 0.1492, 0.001], rtol=1e-13)
    assert_allclose(s2.vel[0, 0], [0.2, 0.14, 0.05], rtol=1e-13)
    assert_allclose(s2.pos[0, OBJECT_INDEX], [0.398, 0.50502, 0.604], rtol=1e-13)
    assert_allclose(s2.vel[0, OBJECT_INDEX], [-0.1, 0.104, 0.2], rtol=1e-13)
