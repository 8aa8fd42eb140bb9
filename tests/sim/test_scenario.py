"""Scenario files and --set overrides: defaults, every shipped file, and clear errors with file:line."""

import math

import pytest

from sim.infra.errors import ConfigError
from sim.infra.paths import config_dir
from sim.infra.yamlio import parse_yaml
from sim.run import simulate
from sim.scenario import SCHEMA, load_scenario, with_overrides

SHIPPED = sorted(p.stem for p in (config_dir() / "scenarios").glob("*.yaml"))


def test_paper_cases_are_shipped():
    assert {"default", "combined_xy", "small_object", "heavy_object", "gravity_off"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_loads(name):
    s = load_scenario(name)
    assert s.name == name
    assert s.dt > 0 and s.steps == round(s.duration / s.dt)


def test_defaults_follow_the_paper():
    s = load_scenario("default")
    assert s.dt == 0.01
    assert s.ground_spring.k == 1000.0 and s.ground_spring.damping == 20.0
    assert math.isclose(math.degrees(s.hand.aim_rate) * s.dt, 1.0)  # the paper's 1° per step
    assert s.hand.start_position == (0.0, 0.15, 0.0)
    assert s.rotation == "aim" and s.ground == "support"


def test_override_parses_yaml_values_and_records_source():
    s = load_scenario("default", ["object.position=[0.1,0.05,0.3]", "gravity=false", "object.mass=2"])
    assert s.object.position == (0.1, 0.05, 0.3)
    assert s.gravity is False and s.object.mass == 2.0
    assert s.where("object.mass") == "--set"
    lines = (config_dir() / "scenarios" / "default.yaml").read_text().splitlines()
    radius_line = next(i for i, line in enumerate(lines, 1) if line.strip().startswith("radius:"))
    assert s.where("object.radius").endswith(f"default.yaml:{radius_line}")


def test_flat_round_trips_through_with_overrides():
    s = load_scenario("combined_xy")
    again = with_overrides(s, {"object.mass": 0.7})
    assert again.object.mass == 0.7
    assert {k: v for k, v in again.flat().items() if k != "object.mass"} == {
        k: v for k, v in s.flat().items() if k != "object.mass"
    }
    assert set(s.flat()) == set(SCHEMA)


def _write(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


def test_unknown_key_names_file_line_and_suggests(tmp_path):
    path = _write(tmp_path, "object:\n  mass: 1\n  raduis: 0.1\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert str(err.value) == f"{path}:3: object.raduis: unknown key"


def test_wrong_type_and_negative_values_are_all_reported(tmp_path):
    path = _write(tmp_path, "object:\n  mass: -1\n  radius: big\ngravity: 3\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    lines = str(err.value).splitlines()
    assert f"{path}:2: object.mass: must be > 0, got -1.0" in lines
    assert f"{path}:3: object.radius: expected a number, got 'big'" in lines
    assert f"{path}:4: gravity: expected true or false, got 3" in lines


def test_bad_vector_and_choice(tmp_path):
    path = _write(tmp_path, "object:\n  position: [1, 2]\nrotation: quaternion\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    text = str(err.value)
    assert f"{path}:2: object.position: expected [x, y, z]" in text
    assert f"{path}:3: rotation: expected one of aim, paper; got 'quaternion'" in text


def test_yaml_syntax_error_has_a_line(tmp_path):
    path = _write(tmp_path, "object:\n  mass: [1,\n")
    with pytest.raises(ConfigError, match=rf"^{path}:\d+: YAML syntax error"):
        load_scenario(path)


def test_duplicate_key_is_an_error():
    with pytest.raises(ConfigError, match=r"^x.yaml:3: a.b: duplicate key$"):
        parse_yaml("a:\n  b: 1\n  b: 2\n", "x.yaml")


def test_missing_file_is_one_line():
    with pytest.raises(ConfigError, match="cannot read file"):
        load_scenario("/nonexistent/scenario.yaml")


def test_bad_override_syntax():
    with pytest.raises(ConfigError, match=r"^--set: expected KEY=VALUE"):
        load_scenario("default", ["object.mass"])


def test_light_objects_rest_on_the_ground_spring_without_diverging():
    # The ground spring is evaluated at the end of the step (sim.forces), so even a 10 g ball, for
    # which a plain explicit Euler spring at k=1000, c=20, dt=0.01 would diverge, comes to rest.
    s = load_scenario("default", ["object.mass=0.01", "object.radius=0.03", "object.position=[0,0.03,0.3]"])
    y = simulate([s], record=True).trajectory.pos[:80, 0, -1, 1]
    assert abs(y[-1] - y[-2]) < 1e-9
    assert 0.028 < y.min() <= y.max() <= 0.03 + 1e-12


def test_object_below_ground_is_refused():
    with pytest.raises(ConfigError, match=r"object\.position: object starts below the ground"):
        load_scenario("default", ["object.position=[0,0.01,0.3]"])


@pytest.mark.parametrize("y", [-1.0, 0.0, 0.039])
def test_a_hand_that_starts_below_the_ground_is_refused(y):
    with pytest.raises(ConfigError, match=r"^--set: hand\.start_position: the hand starts below the ground"):
        load_scenario("default", [f"hand.start_position=[0,{y},0]"])


def test_a_hand_resting_on_the_ground_is_a_scenario():
    assert load_scenario("default", ["hand.start_position=[0,0.04,0]"]).hand.start_position[1] == 0.04


def test_a_carry_target_inside_the_ground_is_refused(tmp_path):
    path = _write(tmp_path, "hand:\n  carry_to: [0, -0.02, 0.3]\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}:2: hand.carry_to: the carry target is inside the ground")
    # a big object needs more room than the palm: its own radius
    with pytest.raises(ConfigError, match=r"carry target is inside the ground \(y=0\.05 < 0\.06"):
        load_scenario(
            "default", ["object.radius=0.06", "object.position=[0,0.06,0.3]", "hand.carry_to=[0,0.05,0.3]"]
        )
    assert load_scenario("default", ["hand.carry_to=[0,0.2,0.3]"]).hand.carry_to == (0.0, 0.2, 0.3)


def test_both_ground_problems_are_reported_together():
    with pytest.raises(ConfigError) as err:
        load_scenario("default", ["hand.start_position=[0,-1,0]", "hand.carry_to=[0,-1,0]"])
    lines = str(err.value).splitlines()
    assert len(lines) == 2 and "hand.start_position" in lines[0] and "hand.carry_to" in lines[1]
