"""The grasp chosen by the object (issue "Grasp any size"): power or pinch, the switch radius and the
pinch point from the hand's geometry (``sim.grasp``), checked against numbers worked out by hand, and
the pinch in the step: 1 cm and 1.5 cm balls pinched and lifted without pass-through at dt 0.01 and
0.02, a 7 cm ball power-grasped."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from records import par, vec

from sim import grasp
from sim.infra.errors import ConfigError
from sim.infra.paths import config_dir
from sim.kinematics import FINGER_Q0, FLEXION_INDEX, local_positions
from sim.model import build_model, grasp_choice
from sim.names import HAND_PARTICLES, OBJECT_INDEX
from sim.run import simulate
from sim.scenario import load_scenario
from sim.trajectory import trajectory_meta

THUMB_TIP = HAND_PARTICLES.index("thumb_intermediate")
INDEX_TIP = HAND_PARTICLES.index("index_distal")
MIDDLE_TIP = HAND_PARTICLES.index("middle_distal")


# A palm turned 90° about world y: its x axis is world −z, y is y, forward z is world +x,
# so R·(a, b, c) = (c, b, −a).
TURNED = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
P = (0.01, 0.02, 0.05)


# ---------------------------------------------------------------------- the step's pinch functions


def test_a_power_grasp_aims_at_and_goes_to_the_object_itself():
    aim, goal = np.full(3, np.nan), np.full(3, np.nan)
    grasp.approach_points(par(pinch=False, pinch_point=P), TURNED, vec(0.3, 0.1, 0.2), aim, goal)
    assert_allclose(aim, [0.3, 0.1, 0.2], atol=0)
    assert_allclose(goal, [0.3, 0.1, 0.2], atol=0)


def test_a_pinch_aims_past_the_sideways_offset_and_stops_the_palm_at_the_pinch_point():
    aim, goal = np.full(3, np.nan), np.full(3, np.nan)
    grasp.approach_points(par(pinch=True, pinch_point=P), TURNED, vec(0.3, 0.1, 0.2), aim, goal)
    # R·(Px, Py, 0) = (0, 0.02, −0.01); R·P = (0.05, 0.02, −0.01)
    assert_allclose(aim, [0.3, 0.08, 0.21], rtol=1e-14)
    assert_allclose(goal, [0.25, 0.08, 0.21], rtol=1e-14)


def test_the_pinch_closes_within_a_millimetre_of_its_point():
    p = par(pinch=True, pinch_point=P)
    pos = np.zeros((16, 3))
    pos[0] = [0.1, 0.2, 0.3]
    world_p = pos[0] + TURNED @ np.array(P)
    off = np.array([2.0, -1.0, 2.0]) / 3.0  # a unit vector on no axis
    pos[OBJECT_INDEX] = world_p + 0.0009 * off
    assert grasp.at_pinch(p, TURNED, pos)
    pos[OBJECT_INDEX] = world_p + 0.0011 * off
    assert not grasp.at_pinch(p, TURNED, pos)


def test_the_aim_error_of_a_pinch_is_measured_to_its_aim_point():
    palm, obj = vec(0, 0, 0), vec(0.01, 0.02, 0.3)
    # the aim point is obj − (0.01, 0.02, 0) = (0, 0, 0.3): straight ahead
    assert grasp.aim_error(par(pinch=True, pinch_point=P), np.eye(3), palm, obj) == pytest.approx(
        0, abs=1e-15
    )
    power = grasp.aim_error(par(pinch=False, pinch_point=P), np.eye(3), palm, obj)
    assert power == pytest.approx(math.atan2(math.sqrt(0.0005), 0.3), rel=1e-12)


# ---------------------------------------------------------------------- the choice, from geometry


def _path(**spheres):
    """A one-sample closing path: every hand sphere far away but those given (name: palm-frame xyz)."""
    path = np.full((1, 15, 3), 10.0)
    path[0, 0] = 0.0
    for name, xyz in spheres.items():
        path[0, HAND_PARTICLES.index(name)] = xyz
    return path


RADII = np.array(
    [0.04, 0.011, 0.01, 0.01, 0.009, 0.008, 0.0105, 0.0095, 0.0085, 0.01, 0.009, 0.008, 0.009, 0.008, 0.0075]
)


def test_the_switch_radius_is_where_thumb_and_an_opposing_finger_both_reach_a_ball_against_the_palm():
    path = _path(thumb_intermediate=(0, -0.03, 0.05), index_distal=(0, 0.03, 0.05))
    # the ball against the palm at (0, 0, 0.04 + r); the thumb tip (r 1 cm) touches it when
    # 0.03² + (0.01 − r)² <= (0.01 + r)², r >= 0.0225 m; the index tip (r 8 mm) when
    # 0.03² + (0.01 − r)² <= (0.008 + r)², r >= 0.000936 / 0.036 = 0.026 m: both from 0.026
    assert not grasp.power_closes(path, RADII, 0.0255)
    assert grasp.power_closes(path, RADII, 0.0265)
    assert grasp.switch_radius(path, RADII) == pytest.approx(0.026, abs=grasp.SWITCH_TOL)
    assert grasp.switch_radius(_path(thumb_intermediate=(0, -0.03, 0.05)), RADII) == math.inf  # no finger


def test_the_pinch_point_is_midway_between_the_thumb_tip_and_the_index_middle_tips_at_their_closest():
    path = np.concatenate(
        [
            _path(
                thumb_intermediate=(0, -0.05, 0.05),
                index_distal=(0.01, 0.05, 0.05),
                middle_distal=(-0.01, 0.05, 0.05),
            ),
            _path(
                thumb_intermediate=(0, -0.01, 0.06),
                index_distal=(0.01, 0.01, 0.06),
                middle_distal=(-0.01, 0.01, 0.06),
            ),
        ]
    )
    # closest at the second sample: the fingertips' middle (0, 0.01, 0.06), the thumb (0, −0.01, 0.06)
    assert_allclose(grasp.pinch_point(path, RADII, 0.01), [0, 0, 0.06], atol=1e-15)
    # a 2 cm ball cannot sit that deep: its centre 0.04 + 0.02 + 0.002 m from the palm's
    assert_allclose(grasp.pinch_point(path, RADII, 0.02), [0, 0, 0.062], atol=1e-15)


def test_auto_pinches_below_the_switch_radius_and_either_grasp_can_be_forced():
    path = _path(
        thumb_intermediate=(0, -0.03, 0.05), index_distal=(0, 0.03, 0.05), middle_distal=(0, 0.03, 0.05)
    )
    switch = grasp.switch_radius(path, RADII)
    assert grasp.choose("auto", 0.02, path, RADII, switch).kind == "pinch"
    assert grasp.choose("auto", 0.03, path, RADII, switch).kind == "power"
    assert grasp.choose("power", 0.02, path, RADII, switch).kind == "power"
    assert grasp.choose("pinch", 0.03, path, RADII, switch).kind == "pinch"
    with pytest.raises(ValueError, match=r"hand\.grasp"):
        grasp.choose("claw", 0.02, path, RADII, switch)


def test_the_closing_path_turns_every_flexion_at_one_rate_from_rest_up_to_its_limit():
    model = build_model(load_scenario("default"))
    path = grasp.closing_path(model.par[0])
    rest, top = model.par.joint_rest[0], model.par.joint_max[0]
    flex = FLEXION_INDEX[FLEXION_INDEX >= 0]
    assert path.shape[0] == math.ceil(max(top[flex] - rest[flex]) / grasp.PATH_STEP) + 1
    for k in (0, 100, path.shape[0] - 1):
        q = rest.copy()
        q[flex] = np.minimum(rest[flex] + k * grasp.PATH_STEP, top[flex])
        assert_allclose(path[k], local_positions(model, q[None])[0], atol=1e-12)


def test_human_right_pinches_below_its_own_power_limit_which_the_simulation_agrees_with():
    choice = grasp_choice(load_scenario("default"))
    assert choice.kind == "power" and choice.mode == "auto"
    assert 0.01 < choice.switch_radius < 0.015
    below = choice.switch_radius - 0.0005
    above = choice.switch_radius + 0.0005
    runs = [
        load_scenario("default", [f"object.radius={r}", f"object.position=[0, {r}, 0.3]", "hand.grasp=power"])
        for r in (below, above)
    ]
    m_below, m_above = simulate(runs).metrics
    assert not m_below.lifted and m_above.lifted and m_above.passed, (m_below.checks, m_above.checks)


def test_a_bad_grasp_is_a_config_error_naming_the_key():
    with pytest.raises(ConfigError, match=r"hand\.grasp"):
        load_scenario("default", ["hand.grasp=claw"])


# ---------------------------------------------------------------------- pinches in the step


def _ball(radius, *extra):
    return load_scenario(
        "default", [f"object.radius={radius}", f"object.position=[0, {radius}, 0.3]", *extra]
    )


@pytest.mark.parametrize("dt", [0.01, 0.02])
def test_a_1_cm_and_a_1_5_cm_ball_are_pinched_and_lifted_without_pass_through(dt):
    runs = [_ball(0.01, f"dt={dt}"), _ball(0.015, f"dt={dt}", "hand.grasp=pinch")]
    for sc, m in zip(runs, simulate(runs).metrics, strict=True):
        assert m.grasp == "pinch", sc.object.radius
        assert m.passed and m.grasped and m.lifted, (sc.object.radius, m.checks)
        assert m.max_penetration < 1e-3 and m.drift < 2e-3 and not m.pass_through
        assert "thumb" in m.fingers_in_contact and {"index", "middle"} & set(m.fingers_in_contact)


def test_a_pinch_stops_the_palm_short_of_the_ball_and_closes_only_the_fingertips_on_it():
    res = simulate(_ball(0.01), record=True)
    t = res.trajectory
    closing = int(np.argmax(t.phase[:, 0] == 1))  # the first state in close
    palm_gap = np.linalg.norm(t.pos[:, 0, 0] - t.pos[:, 0, OBJECT_INDEX], axis=1) - res.model.reach[0, 0]
    assert closing > 0 and (palm_gap > 0.001).all()  # the palm never touches
    lift = int(np.argmax(t.phase[:, 0] == 2))
    touching = {HAND_PARTICLES[i] for i in np.flatnonzero(t.contact[lift, 0, :15])}
    assert {"thumb_intermediate", "index_distal", "middle_distal"} <= touching, touching
    assert t.q[closing - 1, 0, FINGER_Q0:].max() == 0.0  # no finger moved before the palm had stopped


def test_a_7_cm_ball_is_power_grasped():
    m = simulate(_ball(0.07)).metrics[0]
    assert m.grasp == "power" and m.passed and m.lifted


def test_the_grasp_is_in_the_metrics_and_the_trajectory_sidecar():
    sc = load_scenario("pinch_small")
    res = simulate(sc)
    d = res.metrics[0].as_dict()
    assert d["grasp"] == "pinch" and d["pinch_below_m"] == pytest.approx(res.model.grasps[0].switch_radius)
    assert "pinch (pinch below" in res.metrics[0].table()
    meta = trajectory_meta(sc, res.model)
    assert meta["grasp"] == "pinch" and meta["grasp_mode"] == "auto" and len(meta["pinch_point_m"]) == 3
    assert res.metrics[0].passed and res.metrics[0].lifted


def test_on_the_papers_ground_a_pinch_holds_the_ball_from_its_first_fingertip_contact():
    # ground: paper switches the spring off at the first hand contact; a pinch's palm never touches,
    # so without Algorithm 3's second branch from the fingertips the ball falls through the floor
    m = simulate(_ball(0.01, "ground=paper", "object.mass=0.05")).metrics[0]
    assert m.grasp == "pinch" and m.passed and m.lifted, m.checks
    assert m.object_rise == pytest.approx(m.palm_rise, abs=1e-6)


def test_the_switch_radius_follows_the_hand_geometry(tmp_path):
    # the same hand with its thumb in the palm plane (no 0.6 rad tilt, as before the opposing thumb):
    # the thumb no longer reaches small balls against the palm, so the hand pinches bigger ones
    text = (config_dir() / "geometry" / "human_right.yaml").read_text()
    assert "base_rotation: [-0.6, 0.0, 3.6652]" in text
    flat = tmp_path / "flat_thumb.yaml"
    flat.write_text(text.replace("base_rotation: [-0.6, 0.0, 3.6652]", "base_rotation: [0.0, 0.0, 3.6652]"))
    tilted = grasp_choice(load_scenario("default")).switch_radius
    choice = grasp_choice(load_scenario("default", [f"hand.geometry={flat}", "object.radius=0.015"]))
    assert choice.switch_radius > 0.015 > tilted and choice.kind == "pinch"


def test_a_pinch_with_lift_force_auto_lifts_every_ball_under_max_force_and_reports_the_rest():
    masses = (0.01, 0.5, 1.0, 2.0, 3.0)
    runs = [_ball(0.01, f"object.mass={m}", "hand.lift_force=auto") for m in masses]
    for mass, m in zip(masses, simulate(runs).metrics, strict=True):
        assert m.grasp == "pinch" and m.passed, (mass, m.checks)
        if mass < 25.0 / 9.8:
            assert m.lifted and m.object_rise - m.palm_rise < 0.005, mass
        else:
            assert m.outcome == "stays" and m.note.startswith("too heavy for hand.max_force"), mass
