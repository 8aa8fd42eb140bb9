"""The YAML loaders (scenario, geometry, hand file) on hostile or careless input: every problem is one
``ConfigError`` line, within bounded time and memory, and plain scientific notation is a number."""

from __future__ import annotations

import itertools
import resource
import time

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bridge.errors import HandFileError
from bridge.handfile import load_hand, parse_hand
from sim.geometry import load_geometry
from sim.infra.errors import ConfigError
from sim.infra.yamlio import MAX_BYTES, MAX_DEPTH, decode_text, parse_override, parse_yaml
from sim.scenario import load_scenario


def alias_bomb(levels: int = 9, width: int = 9) -> str:
    names = [f"a{i}" for i in range(levels)]
    lines = [f"{names[0]}: &{names[0]} [{', '.join(['x'] * width)}]"]
    for prev, name in itertools.pairwise(names):
        lines.append(f"{name}: &{name} [{', '.join(['*' + prev] * width)}]")
    return "\n".join(lines) + "\n"


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def test_an_alias_bomb_is_refused_quickly_and_without_eating_memory(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(alias_bomb())
    before, t0 = peak_rss_mib(), time.monotonic()
    with pytest.raises(ConfigError, match=r"bomb\.yaml:\d+: the document expands to more than"):
        load_scenario(path)
    assert time.monotonic() - t0 < 5.0
    assert peak_rss_mib() - before < 200  # the unbounded walk took over 1 GB


def test_deep_nesting_is_refused_not_a_recursion_error(tmp_path):
    path = tmp_path / "deep.yaml"
    path.write_text("a: " + "[" * 3000 + "]" * 3000 + "\n")
    with pytest.raises(ConfigError, match=rf"deep\.yaml:1: nested more than {MAX_DEPTH} levels"):
        load_scenario(path)
    ok = "a: " + "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1)
    assert parse_yaml(ok)[0]["a"] is not None  # the limit itself is fine


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"dt: 0.01\nname: a\x00b\n", r"x\.yaml:2: contains a NUL byte"),
        (b"dt: 0.01\nname: caf\xe9\n", r"x\.yaml:2: not UTF-8 text \(byte 0xe9"),
        (b"dt: 0.01\nname: \x1b[31m\n", r"x\.yaml:2: contains the control character U\+001B"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", r"x\.yaml:\d+: (contains a NUL byte|not UTF-8 text)"),
        (b"{[1, 2]: 3}\n", r"x\.yaml:1: a key must be a plain value"),
        (b"when: !!timestamp 2001-13-45\n", r"x\.yaml:1: cannot read value"),
        (b"a: !!python/name:os.system\n", r"x\.yaml:1: YAML syntax error"),
    ],
)
def test_binary_and_odd_files_are_one_line_errors(tmp_path, data, message):
    path = tmp_path / "x.yaml"
    path.write_bytes(data)
    for load in (load_scenario, load_geometry):
        with pytest.raises(ConfigError, match=message) as err:
            load(path)
        assert "\n" not in str(err.value)
    with pytest.raises(HandFileError, match=message):
        load_hand(path)


def test_an_oversized_file_is_refused_before_parsing(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_bytes(b"# " + b"x" * MAX_BYTES + b"\n")
    with pytest.raises(ConfigError, match=rf"big\.yaml: larger than {MAX_BYTES} bytes"):
        load_scenario(path)


def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbfobject:\n  mass: 2\n")
    s = load_scenario(path)
    assert s.object.mass == 2.0 and s.where("object.mass").endswith("bom.yaml:2")


@pytest.mark.parametrize(
    ("text", "value"),
    [("1e-12", 1e-12), ("2E6", 2e6), (".5e3", 500.0), ("-1e+3", -1000.0), ("1.5e-3", 1.5e-3), ("3", 3)],
)
def test_plain_scientific_notation_is_a_number(text, value):
    assert parse_yaml(f"v: {text}")[0]["v"] == value
    assert parse_override(f"dt={text}") == ("dt", value)


def test_a_scenario_with_scientific_notation_loads(tmp_path):
    path = tmp_path / "sci.yaml"
    path.write_text("dt: 1e-3\nepsilon:\n  finger: 5e-4\n")
    s = load_scenario(path, ["ground_spring.k=1e3"])
    assert (s.dt, s.epsilon.finger, s.ground_spring.k) == (1e-3, 5e-4, 1000.0)


def test_words_that_look_like_numbers_stay_words():
    data = parse_yaml("a: e5\nb: 1e\nc: 1.2.3e4\nd: '1e5'\n")[0]
    assert data == {"a": "e5", "b": "1e", "c": "1.2.3e4", "d": "1e5"}


def test_an_override_alias_bomb_is_refused():
    with pytest.raises(ConfigError, match=r"^--set: object\.mass: cannot parse value"):
        parse_override("object.mass=" + alias_bomb().replace("\n", ", ").join("{}"))


# ------------------------------------------------------------------ property tests

LOADERS = {
    "scenario": lambda path: load_scenario(path),
    "geometry": lambda path: load_geometry(path),
    "hand": lambda path: load_hand(path),
}


def _bounded(fn, path) -> None:
    """``fn(path)`` either loads or raises ConfigError, within 2 s and without a big jump in memory."""
    before, t0 = peak_rss_mib(), time.monotonic()
    try:
        fn(path)
    except ConfigError as err:
        assert str(err).strip(), "an error must say something"
    assert time.monotonic() - t0 < 2.0
    assert peak_rss_mib() - before < 100


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=2000))
def test_random_bytes_never_trace_back(tmp_path, data):
    path = tmp_path / "random.yaml"
    path.write_bytes(data)
    for fn in LOADERS.values():
        _bounded(fn, path)


_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
)
_keys = st.one_of(
    st.sampled_from(
        ["dt", "object", "hand", "mass", "radius", "position", "servos", "buses", "joints", "id", "fingers"]
    ),
    st.text(max_size=8),
)
_values = st.recursive(
    _scalars,
    lambda children: st.one_of(st.lists(children, max_size=5), st.dictionaries(_keys, children, max_size=5)),
    max_leaves=40,
)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=st.dictionaries(_keys, _values, max_size=6))
def test_random_yaml_never_traces_back(tmp_path, doc):
    path = tmp_path / "random.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True))
    for fn in LOADERS.values():
        _bounded(fn, path)


@settings(max_examples=40, deadline=None)
@given(text=st.text(max_size=300))
def test_random_text_as_a_hand_file_or_override_never_traces_back(text):
    for fn in (lambda: parse_hand(text, "h.yaml"), lambda: parse_override("dt=" + text)):
        try:
            fn()
        except ConfigError:
            pass


def test_decode_text_names_the_line_of_the_bad_byte():
    with pytest.raises(ConfigError, match=r"^f:3: not UTF-8 text"):
        decode_text(b"a: 1\nb: 2\nc: \xff\n", "f")
