"""Forward kinematics (Algorithm 2), the Euler convention, the geometry file and the model."""

import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sim.geometry import load_geometry
from sim.infra.errors import ConfigError
from sim.kinematics import (
    CHAIN_ROWS,
    FINGER_Q0,
    euler_into,
    euler_of,
    euler_to_matrix,
    finger_local,
    forward_kinematics,
    forward_kinematics_q,
    local_positions,
    matrix_to_euler,
    to_world,
)
from sim.model import PARTICLE_TYPES, PTYPE, build_model
from sim.names import FINGER_JOINTS, HAND_PARTICLES, JOINT_INDEX, JOINTS, PARTICLES
from sim.scenario import load_scenario

P = {name: i for i, name in enumerate(HAND_PARTICLES)}


@pytest.fixture(scope="module")
def model():
    return build_model(load_scenario("default"))


@pytest.fixture(scope="module")
def geom():
    return load_geometry("human_right")


def finger_q(**joints):
    q = np.zeros((1, len(FINGER_JOINTS)))
    for name, value in joints.items():
        q[0, FINGER_JOINTS.index(name)] = value
    return q


def test_euler_convention_is_yaw_pitch_roll():
    # R = Ry(ry)·Rx(rx)·Rz(rz); forward (palm +z) = (sin ry cos rx, −sin rx, cos ry cos rx)
    rx, ry, rz = 0.3, -0.7, 1.1
    rot = euler_to_matrix(np.array([rx, ry, rz]))
    assert_allclose(rot[:, 2], [math.sin(ry) * math.cos(rx), -math.sin(rx), math.cos(ry) * math.cos(rx)])
    assert_allclose(rot @ rot.T, np.eye(3), atol=1e-15)
    # positive rx pitches the forward axis down, positive ry turns it toward +x
    assert euler_to_matrix(np.array([0.2, 0.0, 0.0]))[1, 2] < 0
    assert euler_to_matrix(np.array([0.0, 0.2, 0.0]))[0, 2] > 0
    # roll is about the forward axis: it leaves forward alone
    assert_allclose(euler_to_matrix(np.array([rx, ry, 0.0]))[:, 2], rot[:, 2])


def test_matrix_to_euler_round_trip():
    rng = np.random.default_rng(1)
    angles = rng.uniform([-1.5, -3.1, -3.1], [1.5, 3.1, 3.1], size=(200, 3))
    assert_allclose(matrix_to_euler(euler_to_matrix(angles)), angles, atol=1e-12)


def test_rest_pose_phalanges_sit_mid_bone_along_the_finger(model, geom):
    local = local_positions(model, model.joint_rest)[0]
    assert_allclose(local[P["palm"]], 0.0)
    base = geom.base[1]  # index, identity base frame
    l1, l2, l3 = geom.length[1]
    assert_allclose(local[P["index_proximal"]], base + np.array([0, l1 / 2, 0]), atol=1e-15)
    assert_allclose(local[P["index_intermediate"]], base + np.array([0, l1 + l2 / 2, 0]), atol=1e-15)
    assert_allclose(local[P["index_distal"]], base + np.array([0, l1 + l2 + l3 / 2, 0]), atol=1e-15)


def test_flexion_curls_toward_the_palm_forward_axis(model, geom):
    base = geom.base[1]
    l1, l2, l3 = geom.length[1]
    q = finger_q(index_proximal_x=math.pi / 2)
    local = local_positions(model, q)[0]
    assert_allclose(local[P["index_proximal"]], base + np.array([0, 0, l1 / 2]), atol=1e-15)
    assert_allclose(local[P["index_distal"]], base + np.array([0, 0, l1 + l2 + l3 / 2]), atol=1e-15)
    # proximal and intermediate at 90° each: the intermediate bone points back along −y
    q = finger_q(index_proximal_x=math.pi / 2, index_intermediate_x=math.pi / 2)
    local = local_positions(model, q)[0]
    assert_allclose(local[P["index_intermediate"]], base + np.array([0, -l2 / 2, l1]), atol=1e-15)
    assert_allclose(local[P["index_distal"]], base + np.array([0, -(l2 + l3 / 2), l1]), atol=1e-15)
    # a general angle: distal at cumulative angle 0.3 + 0.4 + 0.5
    a, b, c = 0.3, 0.4, 0.5
    q = finger_q(index_proximal_x=a, index_intermediate_x=b, index_distal_x=c)
    u = [np.array([0, math.cos(x), math.sin(x)]) for x in (a, a + b, a + b + c)]
    expected = base + l1 * u[0] + l2 * u[1] + l3 / 2 * u[2]
    assert_allclose(local_positions(model, q)[0, P["index_distal"]], expected, atol=1e-15)


def test_abduction_turns_about_the_palm_normal(model, geom):
    base = geom.base[2]  # middle
    l1 = geom.length[2, 0]
    q = finger_q(middle_proximal_y=0.3, middle_proximal_x=0.5)
    # abduction first (Rz(0.3)), then flexion about the abducted lateral axis
    rz = np.array([[math.cos(0.3), -math.sin(0.3), 0], [math.sin(0.3), math.cos(0.3), 0], [0, 0, 1]])
    expected = base + rz @ (np.array([0, math.cos(0.5), math.sin(0.5)]) * l1 / 2)
    assert_allclose(local_positions(model, q)[0, P["middle_proximal"]], expected, atol=1e-15)


def test_thumb_opposes_the_fingers(model, geom):
    rest = local_positions(model, model.joint_rest)[0]
    # open thumb points down (−y) and out (+x) -- its base frame is turned 210° about the palm normal --
    # and stands forward out of the palm plane: the frame is then tilted by −0.6 rad about the palm's
    # lateral x axis, which takes (1/2, −√3/2, 0) to (1/2, −√3/2·cos 0.6, √3/2·sin 0.6)
    d = rest[P["thumb_proximal"]] - geom.base[0]
    c, s = math.cos(0.6), math.sin(0.6)
    assert_allclose(d / np.linalg.norm(d), [0.5, -math.sqrt(3) / 2 * c, math.sqrt(3) / 2 * s], atol=1e-4)
    # flexing curls it up toward the fingers (+y), across the palm (−x) and further forward (+z)
    q = finger_q(thumb_proximal_x=1.2, thumb_intermediate_x=1.2)
    moved = local_positions(model, q)[0, P["thumb_intermediate"]] - rest[P["thumb_intermediate"]]
    assert moved[1] > 0.05 and moved[0] < -0.02 and moved[2] > 0.01
    # and opposes: flexed across the palm its tip meets the index tip (a pinch of a 1 cm ball needs
    # the two sphere centres within 3.8 cm; the thumb's untilted frame never came within 4 cm)
    q = finger_q(thumb_proximal_x=1.3, thumb_proximal_y=0.4, thumb_intermediate_x=0.4, index_proximal_x=1.6,
                 index_intermediate_x=1.52)  # fmt: skip
    tips = local_positions(model, q)[0]
    assert np.linalg.norm(tips[P["thumb_intermediate"]] - tips[P["index_distal"]]) < 0.02


def test_world_positions_apply_palm_rotation_then_translation(model):
    q = np.zeros((1, len(JOINTS)))
    q[0, :3] = [0.1, 0.2, 0.3]
    q[0, JOINT_INDEX["palm_ry"]] = math.pi / 2  # palm forward (+z) -> world +x
    q[0, JOINT_INDEX["index_proximal_x"]] = math.pi / 2
    local = local_positions(model, q[:, FINGER_Q0:])[0]
    world = forward_kinematics_q(model, q)[0]
    rot = euler_to_matrix(q[0, 3:6])
    assert_allclose(world, q[0, :3] + local @ rot.T, atol=1e-15)
    # the curled index proximal (local +z offset) is now ahead in world +x
    assert world[P["index_proximal"], 0] > q[0, 0] + 0.01
    same = forward_kinematics(model, q[:, :3], rot[None], q[:, FINGER_Q0:])
    assert_allclose(same[0], world)


def test_model_arrays_and_units(model, geom):
    assert model.mass.shape == model.radius.shape == (1, len(PARTICLES))
    assert model.mass[0, 0] == 1.0  # hand.palm_mass
    assert (model.mass[0, 1:15] == 1.0).all()  # the paper's phalanx mass
    assert model.mass[0, 15] == 0.5 and model.radius[0, 15] == 0.04
    assert model.radius[0, 0] == 0.04
    assert 0.007 <= model.radius[0, 1:15].min() and model.radius[0, 1:15].max() <= 0.012
    types = [PARTICLE_TYPES[t] for t in PTYPE]
    assert types[0] == "palm" and types[15] == "object"
    assert types[P["thumb_intermediate"]] == "intermediate" and types[P["pinky_distal"]] == "distal"
    assert model.gravity_y[0] == -9.8  # on the object only, along −y
    assert build_model(load_scenario("default", ["gravity=false"])).gravity_y[0] == 0.0
    # the hand's forward vector at t = 0 (the paper rotation's reference): palm +z
    assert_allclose(euler_to_matrix(model.start_euler[0])[:, 2], [0, 0, 1])
    # one record per scenario, read the same by field or by record
    p = model.par[0]
    assert p.dt == model.dt[0] == 0.01 and p.object_mass == 0.5 and p.palm_mass == 1.0
    assert_allclose(p.reach, model.radius[0, :15] + 0.04)
    assert_allclose(p.knuckle, geom.base) and (p.slot_radius[0, 2], p.length[0, 2]) == (0.0, 0.0)


def test_object_overlapping_the_hand_is_a_config_error(tmp_path):
    path = tmp_path / "inside.yaml"
    path.write_text("name: inside\nobject:\n  position: [0.0, 0.15, 0.05]\n  radius: 0.04\n")
    with pytest.raises(ConfigError) as err:
        build_model(load_scenario(path))
    assert err.value.key == "object.position"
    assert f"{path}:3" in str(err.value) and "overlapping" in str(err.value)


def write_geometry(tmp_path, edit):
    text = Path(load_geometry("human_right").source).read_text()
    path = tmp_path / "hand.yaml"
    path.write_text(edit(text))
    return path


def test_geometry_errors_name_file_and_line(tmp_path):
    bad = write_geometry(tmp_path, lambda t: t.replace("length: 0.045", "length: -0.045"))
    with pytest.raises(ConfigError) as err:
        load_geometry(bad)
    line = next(i for i, ln in enumerate(bad.read_text().splitlines(), 1) if "-0.045" in ln)
    assert f"{bad}:{line}" in str(err.value) and "must be > 0" in str(err.value)

    bad = write_geometry(
        tmp_path,
        lambda t: t.replace(
            "index_distal_x: {min: 0.0, max: 1.4, rest: 0.0}",
            "index_distal_x: {min: 0.0, max: 1.4, rest: 2.0}",
        ),
    )
    with pytest.raises(ConfigError, match=r"joints\.index_distal_x\.rest: rest 2\.0 is outside"):
        load_geometry(bad)

    bad = write_geometry(
        tmp_path, lambda t: t.replace("palm_radius: 0.04", "palm_radius: 0.04\npalm_raduis: 1")
    )
    with pytest.raises(ConfigError, match=r"palm_raduis: unknown key"):
        load_geometry(bad)


def test_missing_geometry_file_names_the_scenario_key():
    with pytest.raises(ConfigError) as err:
        build_model(load_scenario("default", ["hand.geometry=no_such_hand"]))
    assert err.value.key == "hand.geometry" and err.value.where == "--set"


def rodrigues(axis, angle):
    """The rotation by ``angle`` about the unit ``axis``: cos·I + sin·[k]× + (1 − cos)·k kᵀ."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return math.cos(angle) * np.eye(3) + math.sin(angle) * cross + (1 - math.cos(angle)) * np.outer(k, k)


def elementary(axis, a):
    c, s = math.cos(a), math.sin(a)
    return {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


@pytest.mark.parametrize("angles", [(0.3, -0.7, 1.1), (-1.2, 2.5, -0.4), (math.pi / 2, 0.2, 0.0)])
def test_euler_into_is_ry_rx_rz(angles):
    rx, ry, rz = angles
    r = np.full((3, 3), np.nan)
    euler_into(rx, ry, rz, r)
    assert_allclose(r, elementary("y", ry) @ elementary("x", rx) @ elementary("z", rz), atol=1e-15)
    out = np.full(3, np.nan)
    euler_of(r, out)
    r2 = np.full((3, 3), np.nan)
    euler_into(*out, r2)
    assert_allclose(r2, r, atol=1e-12)  # euler_of inverts it (in gimbal lock: another triple, same R)


@pytest.fixture(scope="module")
def tilted():
    """The default scenario's record with the index finger's base frame tilted in every axis, so the
    frame's x, y, z are none of the palm's axes."""
    par = build_model(load_scenario("default")).par.copy()
    par.base_rotation[0, 1] = rodrigues([1.0, -2.0, 0.5], 0.9)
    return par[0]


def index_local(p, **joints):
    local = np.full((15, 3), np.nan)
    finger_local(p, finger_q(**joints)[0], local, np.empty((CHAIN_ROWS, 3)))
    return local


def test_flexion_turns_the_finger_onto_its_frames_closing_axis(tilted):
    p = tilted
    frame = rodrigues([1.0, -2.0, 0.5], 0.9)
    y, z = frame[:, 1], frame[:, 2]  # open direction, closing direction
    k = p.knuckle[1]
    (l1, l2, _), (e1, e2, e3) = p.length[1], p.ell[1]
    rest = index_local(p)
    assert_allclose(rest[P["index_proximal"]], k + e1 * y, atol=1e-15)
    assert_allclose(rest[P["index_distal"]], k + (l1 + l2 + e3) * y, atol=1e-15)
    # +90° at the proximal joint: the whole finger lies along the frame's z, straight out from the knuckle
    bent = index_local(p, index_proximal_x=math.pi / 2)
    assert_allclose(bent[P["index_proximal"]], k + e1 * z, atol=1e-15)
    assert_allclose(bent[P["index_intermediate"]], k + (l1 + e2) * z, atol=1e-15)
    assert_allclose(bent[P["index_distal"]], k + (l1 + l2 + e3) * z, atol=1e-15)
    # the other fingers are not moved by it
    assert_allclose(
        np.delete(bent, [P["index_proximal"], P["index_intermediate"], P["index_distal"]], 0),
        np.delete(rest, [P["index_proximal"], P["index_intermediate"], P["index_distal"]], 0),
    )


def test_abduction_turns_the_finger_about_its_frames_z(tilted):
    p = tilted
    frame = rodrigues([1.0, -2.0, 0.5], 0.9)
    x, y, z = frame.T
    k, e1 = p.knuckle[1], p.ell[1, 0]
    turn = rodrigues(z, 0.4)  # right-handed about the frame's z
    spread = index_local(p, index_proximal_y=0.4)
    assert_allclose(spread[P["index_proximal"]], k + e1 * (turn @ y), atol=1e-15)
    # the open direction turns toward −x for a positive angle (Rz: y -> cos·y − sin·x)
    assert_allclose(turn @ y, math.cos(0.4) * y - math.sin(0.4) * x, atol=1e-15)
    # abducted, then flexed: about the abducted lateral axis, toward the same closing axis z
    both = index_local(p, index_proximal_y=0.4, index_proximal_x=0.7)
    expected = k + e1 * (math.cos(0.7) * (turn @ y) + math.sin(0.7) * z)
    assert_allclose(both[P["index_proximal"]], expected, atol=1e-15)
    # and in the world: palm + R·local
    r = elementary("y", 0.5) @ elementary("x", -0.3)
    world = np.full((16, 3), np.nan)
    to_world(np.array([0.1, 0.2, 0.3]), r, both, world)
    assert_allclose(world[P["index_proximal"]], [0.1, 0.2, 0.3] + r @ expected, atol=1e-15)
