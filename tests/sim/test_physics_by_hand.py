"""The step's physics, function by function, against numbers worked out by hand (each in a comment):
contact detection and the grasp proxy, the ground, the arm's forces, the hand's stop, the object's
contact cancellation. No second implementation is compared: a wrong formula, sign, mass or axis
fails here on its own. Found by mutation testing (tools/mutate.py sim/forces.py, sim/contact.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from records import par, vec

from sim import contact, forces, integrate
from sim.names import HAND_PARTICLES, OBJECT_INDEX

N = np.array([1.0, 2.0, 2.0]) / 3.0  # a unit normal on no coordinate axis
FAR = 5.0


# ---------------------------------------------------------------------- contact detection


def _placed(p, offsets):
    """Every hand sphere far away but those in ``offsets`` {i: surface distance}, each along its own
    non-axis direction from the object at (0.1, 0.2, 0.3)."""
    pos = np.full((16, 3), FAR)
    pos[OBJECT_INDEX] = [0.1, 0.2, 0.3]
    dirs = [vec(3, 4, 12) / 13, vec(12, -3, 4) / 13, vec(-4, 12, 3) / 13]
    for k, (i, surface) in enumerate(offsets.items()):
        pos[i] = pos[OBJECT_INDEX] + (p.reach[i] + surface) * dirs[k % 3]
    return pos


def test_contacts_measure_the_surface_gap_and_flag_within_each_epsilon():
    p = par()
    assert p.eps[0] == 0.001 and p.eps[1] == 0.0005
    # the palm 0.9 mm off (eps 1 mm: contact); thumb_proximal 0.6 mm off (eps 0.5 mm: none);
    # thumb_intermediate 0.4 mm off (contact)
    pos = _placed(p, {0: 0.0009, 1: 0.0006, 2: 0.0004})
    gap, col = np.full(15, np.nan), np.zeros(16, dtype=bool)
    contact.contacts(p, pos, gap, col)
    assert_allclose(gap[:3], [0.0009, 0.0006, 0.0004], atol=1e-15)
    far = math.dist(pos[5], pos[OBJECT_INDEX]) - p.reach[5]
    assert_allclose(gap[5], far, rtol=1e-14) and far > 1.0
    assert list(col[:4]) == [True, False, True, False]
    assert not col[3:15].any()
    assert col[OBJECT_INDEX]  # any hand particle in contact


def test_the_objects_flag_is_any_contact_up_to_the_last_sphere():
    p = par()
    gap, col = np.full(15, np.nan), np.ones(16, dtype=bool)
    contact.contacts(p, _placed(p, {}), gap, col)
    assert not col.any()  # nothing near: every flag cleared, the object's too
    contact.contacts(p, _placed(p, {14: -0.0001}), gap, col)
    assert col[14] and col[OBJECT_INDEX] and not col[:14].any()
    contact.contacts(p, _placed(p, {7: 0.0005}), gap, col)  # exactly eps: not below it
    assert not col.any()


def _flags(*names):
    col = np.zeros(16, dtype=bool)
    for n in names:
        col[HAND_PARTICLES.index(n)] = True
    return col


@pytest.mark.parametrize(
    ("touching", "held"),
    [
        ((), False),
        (("palm",), False),
        (("thumb_intermediate",), False),
        (("index_proximal",), False),
        (("index_proximal", "pinky_distal"), False),  # fingers alone: nothing backs the object
        (("palm", "index_proximal"), True),
        (("thumb_intermediate", "index_proximal"), True),  # the last back particle, the first front one
        (("thumb_proximal", "pinky_distal"), True),  # the last hand particle
    ],
)
def test_held_needs_the_palm_or_thumb_and_an_opposing_finger(touching, held):
    assert bool(contact.held(_flags(*touching))) is held
    col = _flags(*touching)
    col[OBJECT_INDEX] = True  # the object's own flag plays no part
    assert bool(contact.held(col)) is held


def test_held_all_over_a_batch():
    batch = np.array([_flags("palm"), _flags("palm", "ring_distal"), _flags()])
    out = contact.held_all(batch)
    assert out.dtype == np.bool_ and list(out) == [False, True, False]


def test_deeper_is_a_sphere_going_further_in_than_it_was_by_more_than_a_micrometre():
    p = par()
    i = 5
    obj = vec(0.1, 0.2, 0.3)

    def depth_case(depth, gap_i):
        local = np.full((15, 3), FAR)
        local[i] = obj - (p.reach[i] - depth) * N
        gap = np.full(15, 1.0)
        gap[i] = gap_i
        return contact.deeper(p, local, obj, gap)

    # outside before (gap 1 mm): in by 2 µm is deeper, by 0.5 µm is within the tolerance
    assert depth_case(2e-6, 0.001)
    assert not depth_case(0.5e-6, 0.001)
    # 2 mm in already (gap −2 mm): 2.5 mm is deeper, 2 mm + 0.5 µm is not
    assert depth_case(0.0025, -0.002)
    assert not depth_case(0.002 + 0.5e-6, -0.002)
    assert not depth_case(-0.001, 0.001)  # still outside


def test_deeper_checks_every_sphere_to_the_last():
    p = par()
    obj = vec(0.0, 0.0, 0.0)
    local = np.full((15, 3), FAR)
    local[14] = obj - (p.reach[14] - 0.001) * N  # 1 mm in, was outside
    assert contact.deeper(p, local, obj, np.full(15, 0.01))


def test_may_reach_bounds_the_relative_speed_over_two_steps():
    eps = np.full(15, 0.0005)
    eps[7] = 0.004  # the largest epsilon, on neither end
    p = par(speed_bound=0.1, eps=eps)
    vo, vp = vec(0.3, 0.4, 0.0), vec(0.0, 0.0, 0.2)  # |vo| 0.5, |vp| 0.2
    # reach within (0.5 + 0.2 + 0.1)·2·0.01 + 0.004 = 0.02 m
    for i in (0, 9, 14):
        gap = np.full(15, 1.0)
        gap[i] = 0.0199
        assert contact.may_reach(p, vp, vo, gap)
        gap[i] = 0.0201
        assert not contact.may_reach(p, vp, vo, gap)
    assert not contact.may_reach(p, vec(0, 0, 0), vo, np.full(15, 0.0199))  # without |vp|: 0.016


# ---------------------------------------------------------------------- the object's contact


def _cancel(p, gaps_at, vp=(0, 0, 0), vo=(0, 0, 0), f_palm=(0, 0, 0), f_obj=(0, 0, 0)):
    """cancel_into_hand with hand spheres {i: unit normal n_i (sphere -> object)} touching the object
    (gap 0), every other sphere far away. Returns (f_obj_total, stored)."""
    pos = np.full((16, 3), FAR)
    pos[OBJECT_INDEX] = [0.1, 0.2, 0.3]
    for i, n in gaps_at.items():
        pos[i] = pos[OBJECT_INDEX] - p.reach[i] * np.asarray(n)
    gaps = np.linalg.norm(pos[:15] - pos[OBJECT_INDEX], axis=1) - p.reach
    f_total, stored = vec(*f_obj), vec(0.5, -0.5, 0.25)
    contact.cancel_into_hand(p, pos, gaps, vec(*vp), vec(*vo), vec(*f_palm), f_total, stored)
    return f_total, stored - vec(0.5, -0.5, 0.25)


def test_a_palm_pushed_into_the_object_pushes_it_by_the_palm_mass_ratio():
    p = par(palm_mass=2.0)
    # the arm pushes the palm along n at 20 N: the palm's next velocity 20·0.01/2 = 0.1 m/s into the
    # object; the object (m 0.5) gets −(0.5/0.01)·(−0.1)·n = 5·n
    f_total, stored = _cancel(p, {0: N}, f_palm=20 * N)
    assert_allclose(stored, 5 * N, rtol=1e-12)
    assert_allclose(f_total, 5 * N, rtol=1e-12)
    # pulled away: nothing (a contact never pulls)
    assert_allclose(_cancel(p, {0: N}, f_palm=-20 * N)[1], 0.0, atol=1e-15)


def test_the_objects_own_force_counts_at_its_own_mass():
    p = par(object_mass=0.25)
    # 10 N on the object into the sphere (along −n): its next velocity 10·0.01/0.25 = 0.4 m/s in;
    # cancelled by −(0.25/0.01)·(−0.4)·n = 10·n, on top of the 10 N it had
    f_total, stored = _cancel(p, {3: N}, f_obj=-10 * N)
    assert_allclose(stored, 10 * N, rtol=1e-12)
    assert_allclose(f_total, 0.0, atol=1e-12)


def test_contacts_with_two_spheres_are_summed():
    p = par()
    a, b = vec(0, 0, 1), vec(1, 0, 0)
    # the object moves at (−0.2, 0, −0.1): into b at 0.2, into a at 0.1; each cancelled on its own
    # normal, summed: 50·(0.2·b + 0.1·a) = (10, 0, 5)
    _, stored = _cancel(p, {4: a, 10: b}, vo=(-0.2, 0.0, -0.1))
    assert_allclose(stored, [10.0, 0.0, 5.0], rtol=1e-12, atol=1e-12)
    # the same moving hand: the palm at (0.2, 0, 0.1), object at rest: the same force
    f_total, stored = _cancel(p, {4: a, 10: b}, vp=(0.2, 0.0, 0.1))
    assert_allclose(stored, [10.0, 0.0, 5.0], rtol=1e-12, atol=1e-12)
    assert_allclose(f_total, stored, atol=1e-15)


def test_normal_and_next_gap_by_hand():
    p = par()
    pos = np.full((16, 3), FAR)
    pos[OBJECT_INDEX] = [0.4, 0.5, 0.6]
    pos[2] = pos[OBJECT_INDEX] - 0.3 * N  # 0.3 m from the object along n
    gap = np.zeros(15)
    gap[2] = 0.002
    vp, vo = vec(0.3, 0.0, 0.0), vec(0.0, 0.0, -0.3)
    n0, n1, n2, g = forces.normal_and_next_gap(p, pos, gap, 2, vp, vo)
    assert_allclose([n0, n1, n2], N, rtol=1e-14)
    # closing speed (vo − vp)·n = (−0.3·1 − 0.3·2)/3 = −0.3 m/s: 3 mm a step, from 2 mm
    assert_allclose(g, 0.002 - 0.003, rtol=1e-12)


# ---------------------------------------------------------------------- the hand stopped by the arm


def _hand_stop(p, spheres, vp=(0, 0, 0), vo=(0, 0, 0), f_arm=(0, 0, 0), gap=0.0):
    pos = np.full((16, 3), FAR)
    pos[OBJECT_INDEX] = [0.1, 0.2, 0.3]
    for i in spheres:
        pos[i] = pos[OBJECT_INDEX] - p.reach[i] * N
    gaps = np.linalg.norm(pos[:15] - pos[OBJECT_INDEX], axis=1) - p.reach
    gaps[list(spheres)] = gap
    f = vec(*f_arm)
    forces.hand_stop(p, pos, gaps, vec(*vp), vec(*vo), f)
    return f


def test_hand_stop_removes_the_approach_speed_the_gap_cannot_take():
    p = par(palm_mass=2.0)
    # the palm moving into the object at 0.3 m/s, touching: −m_h·0.3/dt along n = −60·n
    assert_allclose(_hand_stop(p, [0], vp=0.3 * N), -60 * N, rtol=1e-12)
    # 1 mm away at 0.1 m/s: this step closes it, so the next may close nothing: −20·n
    assert_allclose(_hand_stop(p, [0], vp=0.1 * N, gap=0.001), -20 * N, rtol=1e-12)
    # 1 mm away at 0.05 m/s: 0.5 mm left, 0.05 m/s may close it: untouched
    assert_allclose(_hand_stop(p, [0], vp=0.05 * N, gap=0.001), 0.0, atol=1e-12)
    # the arm's own 10 N into it: the palm's next velocity 10·0.01/2 = 0.05 m/s, removed: 0
    assert_allclose(_hand_stop(p, [0], f_arm=10 * N), 0.0, atol=1e-12)
    # the object coming at the palm at 0.3 m/s: the same −60·n
    assert_allclose(_hand_stop(p, [0], vo=-0.3 * N), -60 * N, rtol=1e-12)
    # moving away, or sideways: untouched
    assert_allclose(_hand_stop(p, [0], vp=-0.3 * N, f_arm=(1, 2, 3)), [1, 2, 3], atol=0)


def test_hand_stop_takes_two_spheres_on_one_normal_once():
    p = par(palm_mass=2.0)
    # sphere by sphere: the second sees the velocity the first left (none into the object)
    assert_allclose(_hand_stop(p, [0, 6, 14], vp=0.3 * N), -60 * N, rtol=1e-12)


# ---------------------------------------------------------------------- the ground


def test_support_push_is_the_least_force_that_keeps_the_object_on_the_floor():
    p = par()
    # 1 mm below r after this move, falling at 0.1 m/s, 4.9 N down: m·((r − y')/dt − v)/dt − F
    # = 0.5·(0.1 + 0.1)/0.01 + 4.9 = 14.9 N
    assert forces.support_push(p, 0.039, -0.1, -4.9, 0.5) == pytest.approx(14.9, rel=1e-12)
    assert forces.support_push(p, 0.039, -0.1, -4.9, 1.5) == pytest.approx(34.9, rel=1e-12)
    assert forces.support_push(p, 0.05, -0.1, -4.9, 0.5) == 0.0  # 1 cm above: never pulls


def test_spring_push_is_backward_euler_in_the_height():
    p = par()
    assert (p.spring_k, p.spring_damping) == (1000.0, 20.0)
    # 2 mm deep: (k·d − c·(v + F·dt/m)) / (1 + c·dt/m) = (2 + 20·0.198) / 1.4 = 4.2571 N
    assert forces.spring_push(p, 0.038, -0.1, -4.9, 0.5) == pytest.approx(5.96 / 1.4, rel=1e-12)
    assert forces.spring_push(p, 0.038, -0.1, -4.9, 1.0) == pytest.approx(
        (2 + 20 * (0.1 + 0.049)) / 1.2, rel=1e-12
    )
    assert forces.spring_push(p, 0.04, -1.0, -4.9, 0.5) == 0.0  # at r: not below it
    assert forces.spring_push(p, 0.0399, 1.0, 0.0, 0.5) == 0.0  # rising fast: clamped, never pulls


def test_object_external_is_gravity_alone_without_the_ground():
    p = par(palm_mass=2.0)
    out = np.full(3, np.nan)
    forces.object_external(p, vec(0, 0.0, 0), vec(0.3, -1, 0.4), False, False, 0.0, out)
    assert_allclose(out, [0.0, -4.9, 0.0], atol=0)


def test_object_external_on_the_floor_with_friction():
    p = par(palm_mass=2.0)  # friction 0.5
    out = np.full(3, np.nan)
    # resting on it, sliding at (0.3, 0, 0.4) (0.5 m/s): push 4.9 N; friction min(0.5·4.9, m·v/dt)
    # = 2.45 N against the velocity
    forces.object_external(p, vec(0, 0.04, 0), vec(0.3, 0, 0.4), True, False, 0.0, out)
    assert_allclose(out, [-0.3 * 4.9, 0.0, -0.4 * 4.9], rtol=1e-12, atol=1e-12)
    # slow: friction stops it within the step and no more: m·v/dt = 0.5·0.005/0.01 = 0.25 N
    forces.object_external(p, vec(0, 0.04, 0), vec(0.003, 0, 0.004), True, False, 0.0, out)
    assert_allclose(out, [-0.15, 0.0, -0.2], rtol=1e-12, atol=1e-12)
    # the arm's lift counts only for a held object
    forces.object_external(p, vec(0, 0.04, 0), vec(0, 0, 0), True, False, 2.0, out)
    assert_allclose(out, [0.0, 0.0, 0.0], atol=1e-12)


def test_object_external_held_counts_the_pair_and_the_lift():
    p = par(palm_mass=2.0)
    out = np.full(3, np.nan)
    # held, lift 2 N: other = −4.9 + 2 = −2.9, push 2.9 N; friction min(1.45, 2.5·0.5/0.01) = 1.45 N
    forces.object_external(p, vec(0, 0.04, 0), vec(0.3, 0, 0.4), True, True, 2.0, out)
    assert_allclose(out, [-0.3 * 2.9, -2.0, -0.4 * 2.9], rtol=1e-12)
    # held and falling at 0.1 m/s, 1 mm below after the move: the pair's mass m_h + m_o = 2.5 kg
    # push = 2.5·(0.001/0.01 + 0.1)/0.01 + 2.9 = 52.9 N
    forces.object_external(p, vec(0, 0.04, 0), vec(0, -0.1, 0), True, True, 2.0, out)
    assert_allclose(out, [0.0, -4.9 + 52.9, 0.0], rtol=1e-12)
    # lifted clear: no push, no friction
    forces.object_external(p, vec(0, 0.1, 0), vec(0.3, 0.5, 0), True, True, 2.0, out)
    assert_allclose(out, [0.0, -4.9, 0.0], atol=0)


def test_object_external_on_the_papers_spring():
    p = par(ground_paper=True, ground_friction=0.0)
    out = np.full(3, np.nan)
    # y' = 0.038 − 0.001: 3 mm deep: (3 + 20·(0.1 + 0.098)) / 1.4
    forces.object_external(p, vec(0, 0.038, 0), vec(0.0, -0.1, 0.0), True, False, 0.0, out)
    assert_allclose(out, [0.0, -4.9 + 6.96 / 1.4, 0.0], rtol=1e-12)


def test_floor_holds_against_the_hand_pushing_down():
    p = par(palm_mass=2.0)
    f = vec(1.0, -10.0, 2.0)
    forces.floor_holds(p, vec(0, 0.04, 0), vec(0, 0, 0), f)  # on the floor, 10 N down: +10 N
    assert_allclose(f, [1.0, 0.0, 2.0], atol=1e-12)
    f = vec(1.0, -10.0, 2.0)
    # falling at 0.1 m/s, 1 mm below after the move, object mass 0.5: 0.5·0.2/0.01 + 10 = 20 N
    forces.floor_holds(p, vec(0, 0.04, 0), vec(0, -0.1, 0), f)
    assert_allclose(f, [1.0, 10.0, 2.0], rtol=1e-12)


def test_palm_holds_gives_the_object_the_palms_next_velocity():
    p = par(palm_mass=2.0)
    f_palm, f_total, stored = np.full(3, np.nan), np.full(3, np.nan), np.full(3, np.nan)
    f_arm, vp, vo, f_obj = vec(2, 4, -6), vec(0.1, 0, 0.2), vec(0, -0.1, 0.2), vec(0, -4.9, 0)
    forces.palm_holds(p, f_arm, f_obj, vp, vo, f_palm, f_total, stored)
    # the palm's next velocity vp + F·dt/m_h = (0.11, 0.02, 0.17); the object's force to reach it
    # m_o·(v' − vo)/dt = 0.5·(0.11, 0.12, −0.03)/0.01 = (5.5, 6, −1.5)
    assert_allclose(f_palm, f_arm, atol=0)
    assert_allclose(f_total, [5.5, 6.0, -1.5], rtol=1e-12)
    assert_allclose(stored, [5.5, 10.9, -1.5], rtol=1e-12)


# ---------------------------------------------------------------------- the arm


def _approach(p, forward=(0, 0, 1), palm=(0, 0, 0), vp=(0, 0, 0), obj=(0.3, 0, 0.4), vo=(0, 0, 0)):
    out = np.full(3, np.nan)
    forces.approach_force(p, vec(*forward), vec(*palm), vec(*vp), vec(*obj), vec(*obj), vec(*vo), out)
    return out


def _pinch_approach(p, aim, goal, forward=(0, 0, 1)):
    out = np.full(3, np.nan)
    forces.approach_force(
        p, vec(*forward), vec(0, 0, 0), vec(0, 0, 0), vec(*aim), vec(*goal), vec(0, 0, 0), out
    )
    return out


def test_a_pinch_approach_goes_all_the_way_to_its_goal_a_power_one_stops_at_the_surface():
    # 4 mm to go, from rest: 0.5·0.004/0.01 = 0.2 m/s (under the 0.25 top), F = 1 kg·0.2/0.01 = 20 N
    pinch = par(pinch=True, rotation_paper=True, palm_mass=1.0)
    assert_allclose(_pinch_approach(pinch, (0, 0, 0.1), (0, 0, 0.004)), [0, 0, 20.0], atol=1e-12)
    power = par(pinch=False, rotation_paper=True, palm_mass=1.0)  # 4 mm is inside the palm's reach
    assert_allclose(_pinch_approach(power, (0, 0, 0.004), (0, 0, 0.004)), [0, 0, 0], atol=0)


def test_a_pinch_approach_slows_by_how_far_the_aim_point_is_off_its_forward_axis():
    # the aim point 45° off forward: top speed 0.25·cos 45°; the goal 1 m away along z
    p = par(pinch=True, rotation_paper=False, palm_mass=1.0, approach_speed=0.25)
    out = _pinch_approach(p, (0.1, 0, 0.1), (0, 0, 1.0))
    assert_allclose(out, [0, 0, 0.25 * math.sqrt(0.5) / 0.01], rtol=1e-12)


def test_a_pinch_approach_facing_and_distance_come_from_the_predicted_aim_and_goal_points():
    """Every term of the predicted points counts: the palm at (0.1, 0.2, 0.3) moving at (1, 2, 3) m/s
    and the object at (−2, 1, 4) m/s move 1 cm-scale amounts in the 0.01 s step."""
    p = par(pinch=True, rotation_paper=False, palm_mass=1.0, approach_speed=0.25)
    palm, vp, vo = vec(0.1, 0.2, 0.3), vec(1, 2, 3), vec(-2, 1, 4)
    shift = palm + 0.01 * vp - 0.01 * vo  # a point x is predicted at x + vo·dt − (palm + vp·dt)
    # the aim point predicted at (0.3, 0.4, 1.2) from the palm: |A| = 1.3, facing 12/13, top 0.25·12/13
    aim = vec(0.3, 0.4, 1.2) + shift
    # the goal predicted at (0, 0.3, 0.4): 0.5 m, so the top speed binds: v = (0, 0.6, 0.8)·3/13
    out = np.full(3, np.nan)
    forces.approach_force(p, vec(0, 0, 1), palm, vp, aim, vec(0, 0.3, 0.4) + shift, vo, out)
    v = np.array([0.0, 0.6, 0.8]) * 0.25 * 12 / 13
    assert_allclose(out, (v - vp) / 0.01, rtol=1e-12)
    # the goal predicted 3 mm away, (0, 1.8, 2.4) mm: the distance binds, 0.5·0.003/0.01 = 0.15 m/s,
    # all the way to it (a power grasp would stop r_palm + r_o = 8 cm short: no speed at all)
    forces.approach_force(p, vec(0, 0, 1), palm, vp, aim, vec(0, 0.0018, 0.0024) + shift, vo, out)
    assert_allclose(out, (np.array([0.0, 0.6, 0.8]) * 0.15 - vp) / 0.01, rtol=1e-12)
    forces.approach_force(
        par(pinch=False, rotation_paper=False),
        vec(0, 0, 1),
        palm,
        vp,
        aim,
        vec(0, 0.0018, 0.0024) + shift,
        vo,
        out,
    )
    assert_allclose(out, -vp / 0.01 * par()["palm_mass"], rtol=1e-12)


def test_approach_at_full_speed_as_the_paper_moves():
    p = par(palm_mass=2.0, rotation_paper=True)
    # 0.5 m away along (0.6, 0, 0.8): 0.25 m/s toward it from rest, 2·(0.15, 0, 0.2)/0.01
    assert_allclose(_approach(p), [30.0, 0.0, 40.0], rtol=1e-12)
    # the palm at 0.1 m/s along x and the object at −0.1 along z, each moving 1 mm this step
    out = _approach(p, vp=(0.1, 0, 0), obj=(0.301, 0, 0.401), vo=(0, 0, -0.1))
    assert_allclose(out, [10.0, 0.0, 40.0], rtol=1e-9)
    # facing away does not matter with rotation: paper
    assert_allclose(_approach(p, forward=(0, 0, -1)), [30.0, 0.0, 40.0], rtol=1e-12)


def test_approach_slows_to_half_the_gap_a_step_and_stops_at_contact():
    p = par(palm_mass=2.0, rotation_paper=True)
    assert p.reach[0] == 0.08
    # 2 mm of surface gap: 0.5·0.002/0.01 = 0.1 m/s
    out = _approach(p, obj=(0.6 * 0.082, 0, 0.8 * 0.082))
    assert_allclose(out, [12.0, 0.0, 16.0], rtol=1e-9)
    # inside the reach: stop (−m_h·v/dt)
    out = _approach(p, obj=(0.6 * 0.07, 0, 0.8 * 0.07), vp=(0.01, 0.02, 0))
    assert_allclose(out, [-2.0, -4.0, 0.0], rtol=1e-12, atol=1e-12)


def test_approach_with_aim_scales_the_speed_by_the_facing():
    p = par(palm_mass=2.0, rotation_paper=False)
    # forward +z, the object along (0.6, 0, 0.8): cos = 0.8, 0.2 m/s: 2·(0.12, 0, 0.16)/0.01
    assert_allclose(_approach(p), [24.0, 0.0, 32.0], rtol=1e-12)
    assert_allclose(_approach(p, forward=(1, 0, 0)), [18.0, 0.0, 24.0], rtol=1e-12)  # cos 0.6
    # facing away: no approach at all, only the stop of what it has
    assert_allclose(_approach(p, forward=(0, 0, -1), vp=(0.01, 0, 0)), [-2.0, 0.0, 0.0], atol=1e-12)


def test_auto_lift_ramps_then_lifts_at_the_set_acceleration():
    p = par(palm_mass=1.0, lift_force=12.0)
    # not risen (vo_y at the 1 mm/s threshold): ramp by 40 N/s · 0.01 s
    assert forces.auto_lift(p, 4.9, False, 0.001) == pytest.approx((5.3, False))
    assert forces.auto_lift(p, 11.9, False, 0.0) == (12.0, False)  # never above the cap
    # risen: the weight felt 4.9 N → m_est 0.5 kg; push 4.9 + (1 + 0.5)·2 = 7.9 N
    force, lifted = forces.auto_lift(p, 4.9, False, 0.002)
    assert force == pytest.approx(7.9, rel=1e-12) and lifted is True
    assert forces.auto_lift(par(lift_force=7.0), 4.9, False, 0.002) == (7.0, True)
    assert forces.auto_lift(par(palm_mass=2.0), 4.9, False, 0.002)[0] == pytest.approx(9.9, rel=1e-12)
    assert forces.auto_lift(p, 3.3, True, -1.0) == (3.3, True)  # once lifted, the force is kept


def test_follow_force_tracks_the_recording():
    p = par(palm_mass=2.0, lift_force=100.0)
    out = np.full(3, np.nan)
    target, previous = vec(0.01, 0, 0), vec(0.009, 0, 0)
    palm, vp = vec(0.008, 0, 0), vec(0.1, 0, 0)
    # the recording's 0.1 m/s plus the error 1 mm / 0.1 s = 0.11 m/s; 2·(0.11 − 0.1)/0.01 = 2 N
    forces.follow_force(p, target, previous, palm, vp, False, vec(0, -4.9, 0), out)
    assert_allclose(out, [2.0, 0.0, 0.0], rtol=1e-9)
    # the first frame (previous nan): the correction alone, 0.01 m/s: 2·(0.01 − 0.1)/0.01 = −18 N
    forces.follow_force(p, target, np.full(3, np.nan), palm, vp, False, vec(0, -4.9, 0), out)
    assert_allclose(out, [-18.0, 0.0, 0.0], rtol=1e-9)
    # held: the pair's 2.5 kg, and the object's weight carried
    forces.follow_force(p, target, previous, palm, vp, True, vec(0, -4.9, 0), out)
    assert_allclose(out, [2.5, 4.9, 0.0], rtol=1e-9)


def test_follow_force_is_capped_at_the_track_speed_and_the_force():
    p = par(palm_mass=2.0, lift_force=100.0, track_speed=0.5)
    out = np.full(3, np.nan)
    # 0.1 m away: 1 m/s asked, 0.5 m/s allowed along (0.6, 0, 0.8): 2·0.5·(0.6, 0, 0.8)/0.01
    target = vec(0.06, 0, 0.08)
    forces.follow_force(p, target, np.full(3, np.nan), vec(0, 0, 0), vec(0, 0, 0), False, vec(0, 0, 0), out)
    assert_allclose(out, [60.0, 0.0, 80.0], rtol=1e-12)
    p = par(palm_mass=2.0, lift_force=40.0, track_speed=0.5)
    forces.follow_force(p, target, np.full(3, np.nan), vec(0, 0, 0), vec(0, 0, 0), False, vec(0, 0, 0), out)
    assert_allclose(out, [24.0, 0.0, 32.0], rtol=1e-12)  # |F| capped at 40 N


def test_carry_force_in_three_dimensions():
    p = par(palm_mass=2.0, lift_force=100.0)
    out = np.full(3, np.nan)
    # 3 mm short along (0.6, 0, 0.8), moving 0.01 m/s along x (0.1 mm this step): e = (1.7, 0, 2.4) mm,
    # |e| = 2.9394 mm → 0.029394 m/s along e; F = 2·(v − vp)/0.01
    target, vp = vec(0.0018, 0, 0.0024), vec(0.01, 0, 0)
    forces.carry_force(p, target, vec(0, 0, 0), vp, False, vec(0, 0, 0), out)
    e = vec(0.0017, 0, 0.0024)
    assert_allclose(out, 2 * (e / 0.1 - vp) / 0.01, rtol=1e-9)


def test_euler_pass_divides_by_the_mass_not_the_step():
    x_new, v_new = np.full(3, np.nan), np.full(3, np.nan)
    integrate.euler_pass(vec(0, 0, 0), vec(1, 2, 3), vec(4, 8, -2), 4.0, 0.5, x_new, v_new)
    assert_allclose(x_new, [0.5, 1.0, 1.5], rtol=1e-15)
    assert_allclose(v_new, [1.5, 3.0, 2.75], rtol=1e-15)  # v + F·0.5/4


def test_deeper_by_exactly_the_tolerance_is_not_deeper():
    reach = par()["reach"].copy()
    reach[4] = 2e-6  # 2 µm reach, its centre 1 µm from the object's: 1 µm in, exactly (binary-exact)
    p = par(reach=reach)
    local = np.full((15, 3), FAR)
    local[4] = [1e-6, 0.0, 0.0]
    gap = np.full(15, 0.001)
    assert not contact.deeper(p, local, np.zeros(3), gap)
    local[4] = [0.5e-6, 0.0, 0.0]  # 1.5 µm in
    assert contact.deeper(p, local, np.zeros(3), gap)


def test_the_objects_own_force_counts_on_every_axis():
    p = par(object_mass=0.25)
    n = vec(2, 3, 6) / 7  # three different components
    f_total, stored = _cancel(p, {3: n}, f_obj=-10 * n)
    assert_allclose(stored, 10 * n, rtol=1e-12)
    assert_allclose(f_total, 0.0, atol=1e-12)
    # and the palm's force on every axis: 20 N along n at m_h 2 kg: 0.1 m/s into the object
    p = par(palm_mass=2.0)
    assert_allclose(_cancel(p, {0: n}, f_palm=20 * n)[1], 5 * n, rtol=1e-12)


def test_a_palm_moving_into_the_object_on_three_distinct_axes():
    p = par()
    n = vec(2, 3, 6) / 7
    # the palm at 0.3 m/s along n into a resting object (m 0.5): 0.5·0.3/0.01 = 15 N along n
    assert_allclose(_cancel(p, {5: n}, vp=0.3 * n)[1], 15 * n, rtol=1e-12)


@pytest.mark.parametrize("vp", [(0.2, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, 0.0, 0.2)])
def test_may_reach_takes_the_palm_speed_on_every_axis(vp):
    p = par(speed_bound=0.1, eps=np.full(15, 0.004))
    vo = vec(0.3, 0.4, 0.0)
    # (0.5 + 0.2 + 0.1)·0.02 + 0.004 = 0.02 m
    assert contact.may_reach(p, vec(*vp), vo, np.full(15, 0.0199))


@pytest.mark.parametrize("widest", [0, 1, 14])
def test_may_reach_takes_the_largest_epsilon_and_the_smallest_gap_of_all_spheres(widest):
    eps = np.full(15, 0.0005)
    eps[widest] = 0.004
    p = par(speed_bound=0.1, eps=eps)
    vo, vp = vec(0.3, 0.4, 0.0), vec(0.0, 0.0, 0.2)
    gap = np.full(15, 1.0)
    gap[widest] = 0.0199  # reached only with this sphere's epsilon (0.016 + 0.004)
    assert contact.may_reach(p, vp, vo, gap)
    eps[widest] = 0.0005
    other = (widest + 1) % 15
    eps[other] = 0.004  # the widest epsilon elsewhere still counts for the smallest gap
    assert contact.may_reach(par(speed_bound=0.1, eps=eps), vp, vo, gap)
    assert not contact.may_reach(par(speed_bound=0.1, eps=np.full(15, 0.0005)), vp, vo, gap)


def test_a_gap_of_exactly_epsilon_is_not_a_contact():
    reach, eps = par()["reach"].copy(), par()["eps"].copy()
    reach[7], eps[7] = 0.5, 2.0**-11  # binary-exact: the gap below is exactly eps
    p = par(reach=reach, eps=eps)
    pos = np.full((16, 3), FAR)
    pos[OBJECT_INDEX] = 0.0
    pos[7] = [0.5 + 2.0**-11, 0.0, 0.0]
    gap, col = np.full(15, np.nan), np.zeros(16, dtype=bool)
    contact.contacts(p, pos, gap, col)
    assert gap[7] == eps[7] and not col[7] and not col[OBJECT_INDEX]
    pos[7, 0] = 0.5 + 2.0**-12  # inside eps
    contact.contacts(p, pos, gap, col)
    assert col[7] and col[OBJECT_INDEX]


def test_may_reach_exactly_at_the_bound_is_not_reaching():
    p = par(speed_bound=0.5, eps=np.zeros(15))
    # 0.5 m/s · 2 · 0.01 s = 0.01 m exactly (binary-exact halvings of 0.02)
    still = vec(0, 0, 0)
    assert not contact.may_reach(p, still, still, np.full(15, 0.01))
    assert contact.may_reach(p, still, still, np.full(15, 0.0099))


# ---------------------------------------------------------------------- every axis on its own
# (vectors with three different components: a swapped index cannot give the same numbers)
M = vec(2, 3, 6) / 7


def test_approach_with_aim_uses_the_whole_facing():
    p = par(palm_mass=2.0, rotation_paper=False)
    forward = vec(6, 2, 3) / 7
    # d = 0.5·m along m = (2, 3, 6)/7; cos = forward·m = (12 + 6 + 18)/49 = 36/49; speed 0.25·36/49;
    # F = m_h · speed · m / dt = 2 · 0.25 · (36/49) / 0.01 · m = 50·36/49 · m
    out = _approach(p, forward=forward, obj=0.5 * M)
    assert_allclose(out, 50 * 36 / 49 * M, rtol=1e-12)


def test_auto_lift_takes_the_weight_at_a_weak_gravity():
    p = par(gravity_y=-0.5, palm_mass=1.0, lift_force=12.0)
    # 0.25 N felt at g = 0.5 m/s² is m_est = 0.5 kg: 0.25 + (1 + 0.5)·2 = 3.25 N
    force, lifted = forces.auto_lift(p, 0.25, False, 0.002)
    assert force == pytest.approx(3.25, rel=1e-12) and lifted


def test_the_arm_force_cap_below_one_newton():
    p = par(palm_mass=2.0, lift_force=0.5)
    out = np.full(3, np.nan)
    # 0.04 mm short along x: 0.0004 m/s, 2·0.0004/0.01 = 0.08 N: under the 0.5 N cap, kept
    forces.carry_force(p, vec(0.00004, 0, 0), vec(0, 0, 0), vec(0, 0, 0), False, vec(0, 0, 0), out)
    assert_allclose(out, [0.08, 0.0, 0.0], rtol=1e-9)
    # 0.4 mm short: 0.004 m/s, 0.8 N asked, capped at 0.5 N
    forces.carry_force(p, vec(0.0004, 0, 0), vec(0, 0, 0), vec(0, 0, 0), False, vec(0, 0, 0), out)
    assert_allclose(out, [0.5, 0.0, 0.0], rtol=1e-9)


def test_carry_at_its_top_speed_in_three_dimensions():
    p = par(palm_mass=2.0, lift_force=1000.0)
    out = np.full(3, np.nan)
    # 0.1 m away along m: 1 m/s asked, 0.2 m/s allowed: F = 2·0.2·m/0.01 = 40·m
    forces.carry_force(p, 0.1 * M, vec(0, 0, 0), vec(0, 0, 0), False, vec(0, 0, 0), out)
    assert_allclose(out, 40 * M, rtol=1e-12)


def test_follow_at_the_track_speed_in_three_dimensions():
    p = par(palm_mass=2.0, lift_force=1000.0, track_speed=0.5)
    out = np.full(3, np.nan)
    # 0.1 m away along m, no earlier frame: 1 m/s asked, 0.5 allowed: F = 2·0.5·m/0.01 = 100·m
    forces.follow_force(p, 0.1 * M, np.full(3, np.nan), vec(0, 0, 0), vec(0, 0, 0), False, vec(0, 0, 0), out)
    assert_allclose(out, 100 * M, rtol=1e-12)


def test_normal_and_next_gap_on_three_distinct_axes():
    p = par()
    pos = np.full((16, 3), FAR)
    pos[OBJECT_INDEX] = [0.4, 0.5, 0.6]
    pos[2] = pos[OBJECT_INDEX] - 0.3 * M
    gap = np.zeros(15)
    gap[2] = 0.002
    vp, vo = vec(0.3, -0.1, 0.05), vec(0.1, 0.2, -0.3)
    n0, n1, n2, g = forces.normal_and_next_gap(p, pos, gap, 2, vp, vo)
    assert_allclose([n0, n1, n2], M, rtol=1e-14)
    # (vo − vp)·m = (−0.2·2 + 0.3·3 − 0.35·6)/7 = −1.6/7 m/s, for 0.01 s
    assert_allclose(g, 0.002 - 1.6 / 7 * 0.01, rtol=1e-12)


def test_hand_stop_on_three_distinct_axes():
    p = par(palm_mass=2.0)
    pos = np.full((16, 3), FAR)
    pos[OBJECT_INDEX] = [0.1, 0.2, 0.3]
    pos[0] = pos[OBJECT_INDEX] - p.reach[0] * M
    gaps = np.linalg.norm(pos[:15] - pos[OBJECT_INDEX], axis=1) - p.reach
    gaps[0] = 0.0
    # the palm's next velocity vp + F·dt/m_h = (0.1, 0.2, 0.3) + (2, −4, 6)·0.005 = (0.11, 0.18, 0.33),
    # the object's (0.05, −0.1, 0.02): the approach (0.06, 0.28, 0.31)·m = (0.12 + 0.84 + 1.86)/7
    # = 2.82/7 m/s, all of it removed: F −= 2·(2.82/7)/0.01 · m
    f = vec(2, -4, 6)
    forces.hand_stop(p, pos, gaps, vec(0.1, 0.2, 0.3), vec(0.05, -0.1, 0.02), f)
    assert_allclose(f, vec(2, -4, 6) - 200 * 2.82 / 7 * M, rtol=1e-12)
