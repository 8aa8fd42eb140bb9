"""The hand file: one YAML file that describes a servo hand — its buses, its servos, how each servo
relates to the 25 joints of the simulated hand, its calibration and its limits.

``load_hand(path_or_name)`` reads and validates the whole file and returns a frozen ``Hand``. Every
problem is reported at once, one line each, ``file:line: field: problem``, in a ``HandFileError``.

Hand file reference
===================

Top-level keys (units: rad, rad/s, ticks)::

    name: sim25                  # optional label (default: the file name without .yaml)
    speed_limit: 3.0             # optional; rad/s at the servo shaft, every servo (default 2.0)
    models:                      # optional; name -> a model the shipped data lacks, or replaces
      acme-x1: {like: xl330-m288, model_number: 4321, sources: {model_number: its datasheet}}
    setup:                       # optional; registers written at start (torque off), every servo
      operating_mode: 5          # e.g. current-based position; a servo's own setup: goes over it
      return_delay_time: 0
    buses:                       # at least one; name -> bus
      main: {protocol: dynamixel2, port: /dev/ttyUSB0, baud: 1000000}
    joints:                      # limits [lo, hi] (rad) of every joint a servo drives
      index_proximal_x: [-0.3, 1.6]
    unmapped: [palm, thumb]      # joints no servo drives: joint names, or groups (palm, a finger)
    servos:                      # at least one
      - id: 1
        model: xl330-m288
        bus: main
        name: index_mcp          # optional label used in messages
        joints: {index_proximal_x: 1.0}   # this servo's row of the linear map: joint -> ratio
        offset: 0.0              # optional (default 0); rad, servo angle when all its joints are 0
        calibration: {zero: 2048, direction: 1, min: 1500, max: 3500}   # optional until calibrated
        load_threshold: 300      # optional; model's load units (below); "closed on contact" above it
        speed_limit: 2.0         # optional; overrides the top-level speed_limit for this servo
      - id: 2                    # an extra servo: instead of joints:, one of
        follow: {index_proximal_x: 0.5}   # copy joints other servos drive (own ratios, no coupling rule)
        hold: 0.3                # or keep this servo angle (rad; + offset) whatever the joints do
    health:                      # optional; servo temperature and input voltage (bridge.health)
      every: 50                  # cycles between two health reads (default 50)
      max_temperature: 60        # °C (default 60); min_voltage / max_voltage: V (default: none)

``buses.<name>``
    ``protocol``: one of ``dynamixel1``, ``dynamixel2``, ``feetech-sts``, ``feetech-scs``, ``mock``.
    ``port``: any string pyserial opens (``/dev/ttyUSB0``, a pty path, a pyserial URL).
    ``baud``: an integer the protocol's SDK accepts (``BAUD_RATES``). For ``mock`` buses ``port`` and
    ``baud`` are optional (defaults ``mock`` and 1000000) and any positive baud is accepted.
    ``sync_read``: ``auto`` (default: the first read probes whether the servos answer the group read
    their model data claims, and falls back), ``on`` (trust the model data), ``off`` (one READ per
    servo). See ``bridge.buses.base.Bus``.

``models.<name>``
    A servo model in the form of ``config/servo_models/*.yaml`` (see ``bridge.model_data``): either
    ``like: <model>`` and the facts that differ, or ``family: <layout>`` (``x_series``,
    ``x_series_load``, ``xl320``, ``ax_series``, ``sts_series``, ``scs_series``) and every fact with its
    source. Checked like the shipped data; a name of a shipped model replaces it in this hand only.

``servos[]``
    ``id``: unique in the whole file (across buses); 0–252 on Dynamixel Protocol 2.0, 0–253 on
    Protocol 1.0 and Feetech (``ID_RANGES``; the broadcast ID is never a servo).
    ``model``: a shipped model (``bridge.servo_models.MODELS``: ``xl330-m288``, ``xm430-w350``, ...
    ``ax-12a``, ``sts3215``, ``scs0009`` ...) or one of ``models:``. The bus's protocol must speak the
    model; a ``mock`` bus speaks every model (its IDs follow the model's own protocol).
    ``joints``: ``{joint: ratio}``, non-zero finite ratios over joint names of ``sim.names.JOINTS``.
    ``calibration``: ``zero`` (ticks at servo angle 0), ``direction`` (1 or -1), ``min`` and ``max``
    (ticks, the servo's allowed range, ``min <= max``). All three tick values lie in the model's
    tick range (0..4095 for XL330/XM430/STS3215, 0..1023 for AX-12A/SCS0009). It may be left out
    before the first ``graspbridge calibrate``: the servo then has the model's nominal values (zero
    at the middle tick, direction 1, the whole tick range; ``nominal_calibration``), which
    ``dry-run`` uses and says so, and which ``drive`` refuses unless ``--nominal`` is given.
    ``load_threshold``: in the raw units of the model's load register — XL330 present current in mA,
    XM430 in 2.69 mA steps, AX-12A/STS3215/SCS0009 present load in 0.1 % of the maximum torque.

The map (applied in this order)
    servo_angle_i = Σ_j ratio_ij · q_j + offset_i                     (rad; offset is in servo space)
    ticks_i       = zero_i + direction_i · servo_angle_i / rad_per_tick  (rad_per_tick = 2π / ticks_per_rev)

    The offset is added to the servo angle *before* the direction inverts it, and the zero tick is
    added last. So with ``direction: -1`` a positive offset lowers the ticks, and ``zero`` is the tick
    the servo reads at servo angle 0 whatever the direction.

    This one form covers one servo per joint (``{j: 1.0}``), a differential pair (AmazingHand:
    ``s1 = flex + spread``, ``s2 = -flex + spread``, so flex = (s1 - s2)/2, spread = (s1 + s2)/2), a
    tendon curling several joints (one servo, ratios over 3 joints) and a linkage.

Joints
    Every one of the 25 joints is either mapped (appears in some servo's ``joints``) or listed in
    ``unmapped`` — never both, never neither (validation names the missing ones). Every mapped joint
    has limits in ``joints:``; unmapped joints have none (they never reach a bus). Limits satisfy
    ``lo <= hi`` and lie within [-π, π].

Sharing a joint (the coupling rule)
    Servos that share a joint form a coupled group (servos are linked when their rows have a joint in
    common, transitively). A group is allowed only if its rows are linearly independent (rank = number
    of servos): then every servo pose is reachable and no two servos fight over one degree of freedom.
    A differential pair (2 servos over the same 2 joints, rows [1, 1] and [-1, 1]) passes; two servos
    both driving ``index_proximal_x`` alone (rows [1] and [1]) do not.

Servo setup (``setup:``, top level and per servo)
    Register name -> integer value, among ``bridge.servo_setup.SETUP_REGISTERS`` (operating mode,
    current / torque limits, goal current, position gains, Feetech P/I/D coefficients, return delay
    time), in the register's raw units. Each must be a register of the servo's model and fit it. At
    the start of a drive the values are written with torque off and read back
    (``bridge.servo_setup``); equal values are not rewritten; ``--no-setup`` skips it.

Extra servos (``follow``, ``hold``)
    A servo has exactly one of ``joints``, ``follow`` and ``hold``. A ``follow`` row names joints that
    some servo's ``joints:`` row drives (LEAP's fourth thumb motor following
    ``thumb_intermediate_x``); it is left out of the coupling rule and of the inverse map (joint
    angles are read from the servos that drive). A ``hold`` servo keeps the servo angle ``hold +
    offset``. Both are clamped to their joints' limits and their tick range, speed-limited, torqued,
    logged and turned off like every other servo.

Speed limit
    ``speed_limit`` is in rad/s of the *servo shaft* (not of a joint), so it bounds what reaches each
    servo whatever the coupling: the per-cycle step is ``floor(speed_limit · dt / rad_per_tick)``
    ticks, at least 1 (``bridge.jointmap``).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from sim.infra.errors import ConfigError
from sim.infra.paths import resolve_config
from sim.infra.yamlio import Locations, decode_text, parse_yaml, read_config_bytes
from sim.names import FINGERS, JOINT_INDEX, JOINTS, PALM_JOINTS, finger_joints

from .buses.base import SYNC_READ_MODES
from .errors import HandFileError
from .health import MAX_EVERY as MAX_HEALTH_EVERY
from .health import HealthLimits
from .model_data import ModelParser
from .servo_models import FAMILIES, MODELS, PROTOCOLS, ServoModel, encode_value
from .servo_setup import SETUP_REGISTERS

# Valid servo IDs per protocol (inclusive). Dynamixel 2.0 reserves 0xFD..0xFF; P1 and Feetech 0xFE.
ID_RANGES: Mapping[str, tuple[int, int]] = MappingProxyType(
    {"dynamixel1": (0, 253), "dynamixel2": (0, 252), "feetech-sts": (0, 253), "feetech-scs": (0, 253)}
)
# Baud rates each SDK's PortHandler accepts (dynamixel_sdk 4.1, scservo_sdk 1.0; see docs/protocols.md §4).
_DXL_BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600, 1000000, 1152000)
_DXL_BAUDS += (2000000, 2500000, 3000000, 3500000, 4000000)
_SCS_BAUDS = (4800, 9600, 14400, 19200, 38400, 57600, 115200, 128000, 250000, 500000, 1000000)
BAUD_RATES: Mapping[str, tuple[int, ...]] = MappingProxyType(
    {"dynamixel1": _DXL_BAUDS, "dynamixel2": _DXL_BAUDS, "feetech-sts": _SCS_BAUDS, "feetech-scs": _SCS_BAUDS}
)
DEFAULT_SPEED_LIMIT = 2.0  # rad/s at the servo shaft
MOCK_PORT = "mock"
MOCK_BAUD = 1000000
# Names accepted in ``unmapped`` besides joint names: "palm" and each finger.
JOINT_GROUPS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {"palm": PALM_JOINTS, **{f: finger_joints(f) for f in FINGERS}}
)

_TOP_KEYS = ("name", "speed_limit", "models", "setup", "buses", "joints", "unmapped", "servos", "health")
_BUS_KEYS = ("protocol", "port", "baud", "sync_read")
_SERVO_KEYS = (
    "id",
    "model",
    "bus",
    "name",
    "joints",
    "follow",
    "hold",
    "offset",
    "calibration",
    "load_threshold",
    "speed_limit",
    "setup",
)
_CAL_KEYS = ("zero", "direction", "min", "max")


@dataclass(frozen=True)
class BusSpec:
    """One bus of a hand: the protocol that speaks on it, the port string and the baud rate."""

    name: str
    protocol: str
    port: str
    baud: int
    sync_read: str = "auto"  # "auto" (probe once at start), "on" (as the model data says), "off"


@dataclass(frozen=True)
class Calibration:
    """Per-servo calibration: ``zero`` is the tick at servo angle 0; ``min``/``max`` the allowed ticks."""

    zero: int
    direction: int  # 1 or -1
    min: int
    max: int
    # True when the hand file has no calibration for the servo: the model's nominal values
    # (``nominal_calibration``), which ``drive`` refuses without ``--nominal``
    nominal: bool = False


def nominal_calibration(model: ServoModel) -> Calibration:
    """What a servo with no ``calibration:`` uses: zero at the model's middle tick, direction 1, and
    the model's whole tick range (the joint limits still clamp every goal)."""
    lo, hi = model.tick_range
    return Calibration(model.center_tick, 1, lo, hi, nominal=True)


# What a servo's row of the map is (``ServoSpec.role``): ``joints`` (a row of the linear map, under the
# coupling rule), ``follow`` (a row outside it: the servo copies joints other servos drive) or ``hold``
# (no row: a fixed servo angle).
ROLES = ("joints", "follow", "hold")


@dataclass(frozen=True)
class ServoSpec:
    """One servo: its ID, model, bus, its row of the joint map (joint -> ratio), offset and calibration.

    ``role`` (``ROLES``): ``joints`` for a servo of the map; ``follow`` for one whose row copies joints
    that other servos drive (left out of the coupling rule and of ``JointMap.to_joints``); ``hold``
    for one that keeps the servo angle ``hold`` + ``offset`` (rad) whatever the joints do (``joints``
    is then empty)."""

    id: int
    model: ServoModel
    bus: str
    name: str | None
    joints: Mapping[str, float]  # joint name -> ratio (rad of servo per rad of joint)
    offset: float  # rad, servo angle when all its joints are 0
    calibration: Calibration
    load_threshold: float | None  # in the model's load units, or None
    speed_limit: float  # rad/s at the shaft (the servo's own, else the hand's)
    role: str = "joints"
    hold: float = 0.0  # rad of servo angle, for role "hold" (added to ``offset``)
    # register name -> value written at start with torque off, verified (``bridge.servo_setup``):
    # the file's top-level ``setup:`` with this servo's own ``setup:`` over it
    setup: Mapping[str, int] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def drives(self) -> bool:
        """Its row is part of the map's inverse (role ``joints``)."""
        return self.role == "joints"

    @property
    def joint_text(self) -> str:
        """Its joints joined by ``+``; ``follows j`` for a follower; ``holds 0.3 rad`` for a hold."""
        joints = "+".join(self.joints)
        if self.role == "follow":
            return f"follows {joints}"
        if self.role == "hold":
            return f"holds {self.hold + self.offset:.4g} rad"
        return joints

    @property
    def label(self) -> str:
        """``name`` if given, else its joints joined by ``+`` (for messages)."""
        return self.name or self.joint_text

    def describe(self) -> str:
        """``servo 3 (index_proximal_x)`` — how messages name this servo."""
        joints = self.joint_text
        if self.name and self.name != joints:
            return f"servo {self.id} ({self.name}: {joints})"
        return f"servo {self.id} ({joints})"


@dataclass(frozen=True)
class Hand:
    """A validated hand file. ``sha256`` is of the file's bytes, ``text`` the file itself (for log sidecars).

    ``servos`` keep the file's order; ``unmapped`` and ``mapped_joints`` follow ``sim.names.JOINTS``.
    """

    path: str
    sha256: str
    text: str
    name: str
    buses: Mapping[str, BusSpec]
    servos: tuple[ServoSpec, ...]
    joint_limits: Mapping[str, tuple[float, float]]  # rad, for every mapped joint
    unmapped: tuple[str, ...]
    speed_limit: float  # rad/s at the shaft, the file's default
    health: HealthLimits = field(default_factory=HealthLimits)  # the health: section (bridge.health)
    _by_id: Mapping[int, ServoSpec] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_by_id", MappingProxyType({s.id: s for s in self.servos}))

    @property
    def ids(self) -> tuple[int, ...]:
        """Servo IDs in file order."""
        return tuple(s.id for s in self.servos)

    @property
    def mapped_joints(self) -> tuple[str, ...]:
        """The joints some servo drives, in ``JOINTS`` order."""
        used = {j for s in self.servos for j in s.joints}
        return tuple(j for j in JOINTS if j in used)

    def servo(self, servo_id: int) -> ServoSpec:
        """The servo with this ID; KeyError if the hand has none."""
        try:
            return self._by_id[servo_id]
        except KeyError:
            raise KeyError(f"hand {self.name} has no servo {servo_id}") from None

    @property
    def uncalibrated(self) -> tuple[ServoSpec, ...]:
        """The servos the file gives no calibration: they run on their model's nominal values."""
        return tuple(s for s in self.servos if s.calibration.nominal)

    def servos_on(self, bus: str) -> tuple[ServoSpec, ...]:
        """The servos on one bus, in file order."""
        return tuple(s for s in self.servos if s.bus == bus)

    def servos_of_joint(self, joint: str) -> tuple[ServoSpec, ...]:
        """The servos whose row includes ``joint`` (empty for an unmapped joint), followers too."""
        return tuple(s for s in self.servos if joint in s.joints)

    @property
    def extra_servos(self) -> tuple[ServoSpec, ...]:
        """The servos outside the map's inverse: followers and holds (file order)."""
        return tuple(s for s in self.servos if not s.drives)

    def with_mock_buses(self) -> Hand:
        """The same hand with every bus's protocol replaced by ``mock`` (ports and bauds kept): dry-runs."""
        buses = {n: replace(b, protocol="mock") for n, b in self.buses.items()}
        return replace(self, buses=MappingProxyType(buses))

    def bus_name(self, bus: str | None = None) -> str:
        """``bus`` if the hand has it; with None, the hand's only bus. HandFileError otherwise."""
        if bus is None:
            if len(self.buses) != 1:
                raise HandFileError(
                    f"the hand has {len(self.buses)} buses ({', '.join(self.buses)}); name one",
                    where=self.path,
                    key="buses",
                )
            return next(iter(self.buses))
        if bus not in self.buses:
            raise HandFileError(
                f"no bus {bus!r}; buses: {', '.join(self.buses)}", where=self.path, key="buses"
            )
        return bus

    def with_port(self, port: str | None = None, baud: int | None = None, bus: str | None = None) -> Hand:
        """The same hand with one bus's port and/or baud replaced (``drive --port --baud``).

        ``bus`` may be omitted when the hand has one bus. Raises HandFileError for an unknown bus, an
        empty port or a baud the bus's protocol cannot use.
        """
        bus = self.bus_name(bus)
        spec = self.buses[bus]
        if port is not None:
            if not isinstance(port, str) or not port.strip():
                raise HandFileError("the port must be a non-empty string", where="--port")
            spec = replace(spec, port=port)
        if baud is not None:
            problem = _baud_problem(spec.protocol, baud)
            if problem:
                raise HandFileError(problem, where="--baud")
            spec = replace(spec, baud=baud)
        return replace(self, buses=MappingProxyType({**self.buses, bus: spec}))


# --------------------------------------------------------------------------------------------------
# Loading


def load_hand(path_or_name: str | Path) -> Hand:
    """Read and validate a hand file: a path, or the name of a shipped hand (``mock25``, ``sim25``...).

    Raises HandFileError (every problem, one line each) or, for an unreadable file, HandFileError too.
    """
    path = resolve_config(path_or_name, "hands")
    try:
        raw = read_config_bytes(path, "hand file")
        text = decode_text(raw, str(path))
    except ConfigError as err:
        raise HandFileError(str(err)) from None
    return parse_hand(text, str(path), sha256=hashlib.sha256(raw).hexdigest())


def parse_hand(text: str, file: str = "<string>", *, sha256: str | None = None) -> Hand:
    """Validate hand-file text (``file`` names it in messages). See the module docstring for the schema."""
    try:
        data, loc = parse_yaml(text, file)
    except ConfigError as err:
        raise HandFileError(str(err)) from err
    if sha256 is None:
        sha256 = hashlib.sha256(text.encode("utf-8")).hexdigest()
    default_name = Path(file).stem if file and not file.startswith("<") else "hand"
    return _Validator(file, loc, text, sha256, default_name).run(data)


# --------------------------------------------------------------------------------------------------
# Validation


def _baud_problem(protocol: str, baud: Any) -> str | None:
    if not _is_int(baud) or baud <= 0:
        return f"baud must be a positive integer, got {baud!r}"
    allowed = BAUD_RATES.get(protocol)
    if allowed is not None and baud not in allowed:
        return f"baud {baud} is not one {protocol} accepts: {', '.join(map(str, allowed))}"
    return None


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class _Validator:
    """Walks the parsed YAML once, collecting every problem with its file:line and field."""

    def __init__(self, file: str, loc: Locations, text: str, sha256: str, default_name: str):
        self.file = file
        self.loc = loc
        self.text = text
        self.sha256 = sha256
        self.default_name = default_name
        self.problems: list[tuple[int, str]] = []

    # -- reporting --------------------------------------------------------------------------------
    def problem(self, key: str, message: str) -> None:
        where = self.loc.where(key) if key else self.file
        line = int(where.rpartition(":")[2]) if where != self.file else 0
        self.problems.append((line, f"{where}: {key}: {message}" if key else f"{where}: {message}"))

    def unknown_keys(self, mapping: dict, allowed: tuple[str, ...], prefix: str) -> None:
        for k in mapping:
            if k not in allowed:
                self.problem(f"{prefix}{k}", f"unknown key; expected one of: {', '.join(allowed)}")

    def number(self, value: Any, key: str, *, positive: bool = False) -> float | None:
        if not _is_num(value):
            self.problem(key, f"must be a number, got {value!r}")
            return None
        if not math.isfinite(value):
            self.problem(key, f"must be finite, got {value!r}")
            return None
        if positive and value <= 0:
            self.problem(key, f"must be > 0, got {value!r}")
            return None
        return float(value)

    def integer(self, value: Any, key: str) -> int | None:
        if not _is_int(value):
            self.problem(key, f"must be an integer, got {value!r}")
            return None
        return int(value)

    def mapping(self, value: Any, key: str) -> dict | None:
        if not isinstance(value, dict):
            self.problem(key, f"must be a mapping, got {type(value).__name__}")
            return None
        return value

    # -- the file ---------------------------------------------------------------------------------
    def run(self, data: Any) -> Hand:
        if not isinstance(data, dict):
            self.problem("", f"a hand file is a mapping with keys {', '.join(_TOP_KEYS)}")
            self.raise_if_any()
        self.unknown_keys(data, _TOP_KEYS, "")
        for k in ("buses", "joints", "servos"):
            if k not in data:
                self.problem("", f"missing required key {k!r}")

        name = data.get("name", self.default_name)
        if not isinstance(name, str) or not name.strip():
            self.problem("name", f"must be a non-empty string, got {name!r}")
            name = self.default_name
        speed = DEFAULT_SPEED_LIMIT
        if "speed_limit" in data:
            speed = self.number(data["speed_limit"], "speed_limit", positive=True) or DEFAULT_SPEED_LIMIT

        health = self.health(data.get("health"))
        self.known_models = self.models(data.get("models"))
        self.hand_setup = self.setup_map(data.get("setup"), "setup")
        buses = self.buses(data.get("buses"))
        limits = self.joint_limits(data.get("joints"))
        unmapped = self.unmapped(data.get("unmapped", []))
        servos = self.servos(data.get("servos"), buses, speed)
        self.cross_check(servos, limits, unmapped, data)
        self.raise_if_any()

        return Hand(
            path=self.file,
            sha256=self.sha256,
            text=self.text,
            name=name,
            buses=MappingProxyType(buses),
            servos=tuple(s for _, s in servos),
            joint_limits=MappingProxyType({j: limits[j] for j in JOINTS if j in limits}),
            unmapped=tuple(j for j in JOINTS if j in unmapped),
            speed_limit=speed,
            health=health,
        )

    def health(self, value: Any) -> HealthLimits:
        """The ``health:`` section (``bridge.health``); defaults where it is left out."""
        if value is None:
            return HealthLimits()
        raw = self.mapping(value, "health")
        if raw is None:
            return HealthLimits()
        self.unknown_keys(raw, ("every", "max_temperature", "min_voltage", "max_voltage"), "health.")
        out: dict[str, Any] = {}
        if "every" in raw:
            every = self.integer(raw["every"], "health.every")
            if every is not None and not 1 <= every <= MAX_HEALTH_EVERY:
                self.problem("health.every", f"must be 1..{MAX_HEALTH_EVERY} cycles, got {every}")
            elif every is not None:
                out["every"] = every
        for key in ("max_temperature", "min_voltage", "max_voltage"):
            if key in raw:
                v = self.number(raw[key], f"health.{key}", positive=True)
                if v is not None:
                    out[key] = v
        lo, hi = out.get("min_voltage"), out.get("max_voltage")
        if lo is not None and hi is not None and not lo < hi:
            self.problem("health.max_voltage", f"must be > health.min_voltage {lo:g}, got {hi:g}")
        return HealthLimits(**out)

    def raise_if_any(self) -> None:
        if self.problems:
            lines = [msg for _, msg in sorted(self.problems, key=lambda p: p[0])]
            err = HandFileError("\n".join(lines))
            err.problems = lines  # type: ignore[attr-defined]
            raise err

    def buses(self, value: Any) -> dict[str, BusSpec]:
        out: dict[str, BusSpec] = {}
        if value is None:
            return out
        raw = self.mapping(value, "buses")
        if raw is None:
            return out
        if not raw:
            self.problem("buses", "no buses defined")
        for name, spec in raw.items():
            key = f"buses.{name}"
            if not isinstance(name, str):
                self.problem(key, "a bus name must be a string")
                continue
            spec = self.mapping(spec, key)
            if spec is None:
                continue
            self.unknown_keys(spec, _BUS_KEYS, f"{key}.")
            protocol = spec.get("protocol")
            if protocol is None:
                self.problem(key, "missing required key 'protocol'")
                continue
            if protocol not in PROTOCOLS:
                self.problem(
                    f"{key}.protocol", f"unknown protocol {protocol!r}; known: {', '.join(PROTOCOLS)}"
                )
                continue
            mock = protocol == "mock"
            port = spec.get("port", MOCK_PORT if mock else None)
            baud = spec.get("baud", MOCK_BAUD if mock else None)
            ok = True
            if port is None:
                self.problem(key, "missing required key 'port'")
                ok = False
            elif not isinstance(port, str) or not port.strip():
                self.problem(f"{key}.port", f"must be a non-empty string, got {port!r}")
                ok = False
            if baud is None:
                self.problem(key, "missing required key 'baud'")
                ok = False
            else:
                problem = _baud_problem(protocol, baud)
                if problem:
                    self.problem(f"{key}.baud", problem)
                    ok = False
            sync_read = spec.get("sync_read", "auto")
            if isinstance(sync_read, bool):  # YAML 1.1 reads a bare on/off as true/false
                sync_read = "on" if sync_read else "off"
            if sync_read not in SYNC_READ_MODES:
                self.problem(f"{key}.sync_read", f"{sync_read!r} is not one of {', '.join(SYNC_READ_MODES)}")
                ok = False
            if ok:
                out[name] = BusSpec(name, protocol, port, int(baud), sync_read)
            else:
                # Keep the bus known so its servos are still checked against its protocol.
                out[name] = BusSpec(name, protocol, "", 0)
        return out

    def models(self, value: Any) -> dict[str, ServoModel]:
        """The shipped models plus the file's own ``models:`` (added, or replacing a shipped one of the
        same name), each checked as the shipped data is (``bridge.model_data``)."""
        known = dict(MODELS)
        if value is None:
            return known
        raw = self.mapping(value, "models")
        if raw is None:
            return known
        parser = ModelParser(known=MODELS, families=FAMILIES, report=self.problem)
        for name, entry in raw.items():
            parser.model(str(name), entry, self.loc, f"models.{name}")
        known.update(parser.models)
        return known

    def joint_limits(self, value: Any) -> dict[str, tuple[float, float]]:
        out: dict[str, tuple[float, float]] = {}
        if value is None:
            return out
        raw = self.mapping(value, "joints")
        if raw is None:
            return out
        for joint, pair in raw.items():
            key = f"joints.{joint}"
            if joint not in JOINT_INDEX:
                self.problem(key, f"unknown joint {joint!r}")
                continue
            if not isinstance(pair, list) or len(pair) != 2:
                self.problem(key, f"limits must be a list [lo, hi] (rad), got {pair!r}")
                continue
            lo = self.number(pair[0], f"{key}.0")
            hi = self.number(pair[1], f"{key}.1")
            if lo is None or hi is None:
                continue
            bad = False
            for end, v in (("lo", lo), ("hi", hi)):
                if not -math.pi <= v <= math.pi:
                    self.problem(key, f"{end} = {v} rad is outside [-π, π]")
                    bad = True
            if lo > hi:
                self.problem(key, f"inverted limits: lo {lo} > hi {hi}")
                bad = True
            if not bad:
                out[joint] = (lo, hi)
        return out

    def unmapped(self, value: Any) -> dict[str, str]:
        """Joint -> the dotted key that listed it."""
        out: dict[str, str] = {}
        if value is None:
            return out
        if not isinstance(value, list):
            self.problem("unmapped", f"must be a list of joint or group names, got {value!r}")
            return out
        for i, item in enumerate(value):
            key = f"unmapped.{i}"
            if item in JOINT_GROUPS:
                for j in JOINT_GROUPS[item]:
                    out.setdefault(j, key)
            elif item in JOINT_INDEX:
                out.setdefault(item, key)
            else:
                groups = ", ".join(JOINT_GROUPS)
                self.problem(key, f"unknown joint {item!r} (a joint name or a group: {groups})")
        return out

    def servos(self, value: Any, buses: dict[str, BusSpec], speed: float) -> list[tuple[str, ServoSpec]]:
        """Valid servos with their dotted key (``servos.3``)."""
        out: list[tuple[str, ServoSpec]] = []
        if value is None:
            return out
        if not isinstance(value, list):
            self.problem("servos", f"must be a list of servos, got {type(value).__name__}")
            return out
        if not value:
            self.problem("servos", "no servos defined")
        first_seen: dict[int, str] = {}
        for i, raw in enumerate(value):
            key = f"servos.{i}"
            raw = self.mapping(raw, key)
            if raw is None:
                continue
            spec = self.servo(raw, key, buses, speed)
            sid = raw.get("id")
            if _is_int(sid):
                if sid in first_seen:
                    self.problem(
                        f"{key}.id", f"duplicate servo ID {sid} (first at {self.loc.where(first_seen[sid])})"
                    )
                    continue
                first_seen[sid] = f"{key}.id"
            if spec is not None:
                out.append((key, spec))
        return out

    def servo(self, raw: dict, key: str, buses: dict[str, BusSpec], speed: float) -> ServoSpec | None:
        self.unknown_keys(raw, _SERVO_KEYS, f"{key}.")
        missing = [k for k in ("id", "model", "bus") if k not in raw]
        for k in missing:
            self.problem(key, f"missing required key {k!r}")
        rows = [k for k in ROLES if k in raw]
        if not rows:
            self.problem(key, "missing required key 'joints'")  # or follow / hold, for an extra servo
            missing.append("joints")
        elif len(rows) > 1:
            self.problem(
                f"{key}.{rows[1]}", f"a servo has one of {', '.join(ROLES)}; this one has {rows[0]} too"
            )
            missing.append(rows[1])
        n_before = len(self.problems)

        model: ServoModel | None = None
        known = getattr(self, "known_models", MODELS)
        if "model" in raw:
            name = raw["model"]
            if isinstance(name, str) and name.lower() in known:
                model = known[name.lower()]
            else:
                self.problem(f"{key}.model", f"unknown servo model {name!r}; known: {', '.join(known)}")
        bus: BusSpec | None = None
        if "bus" in raw:
            bus = buses.get(raw["bus"]) if isinstance(raw["bus"], str) else None
            if bus is None:
                known = ", ".join(buses) or "none"
                self.problem(f"{key}.bus", f"servo on an undefined bus {raw['bus']!r}; buses: {known}")
        if model is not None and bus is not None and bus.protocol not in ("mock", model.protocol):
            self.problem(
                f"{key}.model",
                f"{model.name} speaks {model.protocol}; bus {bus.name!r} is {bus.protocol}",
            )
        sid = None
        if "id" in raw:
            sid = self.integer(raw["id"], f"{key}.id")
            protocol = bus.protocol if bus is not None else None
            if protocol == "mock" or protocol is None:
                protocol = model.protocol if model is not None else None
            if sid is not None and protocol in ID_RANGES:
                lo, hi = ID_RANGES[protocol]
                if not lo <= sid <= hi:
                    self.problem(f"{key}.id", f"ID {sid} is not valid on {protocol} ({lo}..{hi})")
        label = raw.get("name")
        if label is not None and (not isinstance(label, str) or not label.strip()):
            self.problem(f"{key}.name", f"must be a non-empty string, got {label!r}")
        role = rows[0] if len(rows) == 1 else "joints"
        hold = 0.0
        joints: dict[str, float] = {}
        if role == "hold":
            hold_value = self.number(raw["hold"], f"{key}.hold")
            if hold_value is not None and not -math.pi <= hold_value <= math.pi:
                self.problem(f"{key}.hold", f"{hold_value} rad of servo angle is outside [-π, π]")
            elif hold_value is not None:
                hold = hold_value
        elif role in raw:
            joints = self.row(raw.get(role), f"{key}.{role}")
        offset = self.number(raw.get("offset", 0.0), f"{key}.offset")
        if "calibration" in raw:
            cal = self.calibration(raw.get("calibration"), f"{key}.calibration", model)
        else:  # not calibrated yet: the model's nominal values (``drive`` refuses them without --nominal)
            cal = nominal_calibration(model) if model is not None else None
        threshold = None
        if raw.get("load_threshold") is not None:
            threshold = self.number(raw["load_threshold"], f"{key}.load_threshold", positive=True)
        own_speed = None
        if "speed_limit" in raw:
            own_speed = self.number(raw["speed_limit"], f"{key}.speed_limit", positive=True)
        setup = self.servo_setup(raw, key, model, sid, label, joints, role)

        if missing or len(self.problems) != n_before:
            return None
        if model is None or bus is None or cal is None or sid is None or offset is None:
            return None
        if not joints and role != "hold":
            return None
        return ServoSpec(
            id=sid,
            model=model,
            bus=bus.name,
            name=label,
            joints=MappingProxyType(joints),
            offset=offset,
            calibration=cal,
            load_threshold=threshold,
            speed_limit=own_speed if own_speed is not None else speed,
            role=role,
            hold=hold,
            setup=MappingProxyType(setup),
        )

    def setup_map(self, value: Any, key: str) -> dict[str, tuple[int, str]]:
        """A ``setup:`` mapping: register name -> (integer value, its dotted key)."""
        out: dict[str, tuple[int, str]] = {}
        if value is None:
            return out
        raw = self.mapping(value, key)
        if raw is None:
            return out
        for name, v in raw.items():
            vkey = f"{key}.{name}"
            if name not in SETUP_REGISTERS:
                self.problem(vkey, f"not a setup register; setup takes: {', '.join(SETUP_REGISTERS)}")
                continue
            n = self.integer(v, vkey)
            if n is not None:
                out[str(name)] = (n, vkey)
        return out

    def servo_setup(
        self, raw: dict, key: str, model: ServoModel | None, sid: Any, label: Any, joints: dict, role: str
    ) -> dict[str, int]:
        """The servo's setup: the file's ``setup:`` with its own over it, each register one its model
        has and each value one the register holds. A problem names the servo ID, its joints, the
        register and the value."""
        merged = dict(self.hand_setup)
        merged.update(self.setup_map(raw.get("setup"), f"{key}.setup"))
        if model is None:
            return {}
        joint_text = "+".join(joints) if role != "hold" else "hold"
        named = f"{label}: " if isinstance(label, str) and label.strip() else ""
        who = (
            f"servo {sid} ({named}{joint_text})"
            if sid is not None
            else f"the servo at {key} ({named}{joint_text})"
        )
        out: dict[str, int] = {}
        for name, (value, vkey) in merged.items():
            if not model.has(name):
                self.problem(vkey, f"{who}: {model.name} has no register {name} (cannot set it to {value})")
                continue
            reg = model.reg(name)
            try:
                encode_value(reg, value)
            except ValueError as err:
                self.problem(vkey, f"{who}: {name} = {value} does not fit the {model.name}'s register: {err}")
                continue
            if not reg.allows(value):
                self.problem(
                    vkey,
                    f"{who}: {name} = {value} is not a value the {model.name} takes ({reg.allowed_text()})",
                )
                continue
            out[name] = value
        return out

    def row(self, value: Any, key: str) -> dict[str, float]:
        raw = self.mapping(value, key)
        if raw is None:
            return {}
        if not raw:
            self.problem(key, "the servo drives no joint")
        out: dict[str, float] = {}
        for joint, ratio in raw.items():
            jkey = f"{key}.{joint}"
            if joint not in JOINT_INDEX:
                self.problem(jkey, f"unknown joint {joint!r}")
                continue
            r = self.number(ratio, jkey)
            if r is None:
                continue
            if r == 0:
                self.problem(jkey, "ratio 0 maps nothing; remove the joint from this servo")
                continue
            out[joint] = r
        return out

    def calibration(self, value: Any, key: str, model: ServoModel | None) -> Calibration | None:
        raw = self.mapping(value, key)
        if raw is None:
            return None
        self.unknown_keys(raw, _CAL_KEYS, f"{key}.")
        vals: dict[str, int] = {}
        for k in _CAL_KEYS:
            if k not in raw:
                self.problem(key, f"missing required key {k!r}")
                continue
            v = self.integer(raw[k], f"{key}.{k}")
            if v is None:
                continue
            if k == "direction":
                if v not in (1, -1):
                    self.problem(f"{key}.direction", f"must be 1 or -1, got {v}")
                    continue
            elif model is not None:
                lo, hi = model.tick_range
                if not lo <= v <= hi:
                    self.problem(f"{key}.{k}", f"{v} ticks is outside the {model.name} tick range {lo}..{hi}")
                    continue
            vals[k] = v
        if "min" in vals and "max" in vals and vals["min"] > vals["max"]:
            self.problem(key, f"inverted tick limits: min {vals['min']} > max {vals['max']}")
            return None
        if len(vals) != len(_CAL_KEYS):
            return None
        return Calibration(vals["zero"], vals["direction"], vals["min"], vals["max"])

    def cross_check(
        self,
        servos: list[tuple[str, ServoSpec]],
        limits: dict[str, tuple[float, float]],
        unmapped: dict[str, str],
        data: dict,
    ) -> None:
        mapped: dict[str, str] = {}  # joint -> key of the first servo row that maps it
        for key, s in servos:
            if not s.drives:
                continue
            for j in s.joints:
                mapped.setdefault(j, f"{key}.joints.{j}")
                if j not in limits and not self.loc.lines.get(f"joints.{j}"):
                    self.problem(
                        f"{key}.joints.{j}", f"{s.describe()}: joint {j} has no limits under 'joints:'"
                    )
        for key, s in servos:
            for j in s.joints if s.role == "follow" else ():
                if j not in mapped:
                    self.problem(
                        f"{key}.follow.{j}",
                        f"{s.describe()}: follows {j}, which no servo drives (a follower copies a joint "
                        "that a servo's joints: row drives; give this servo joints: instead)",
                    )
        for j, ukey in unmapped.items():
            if j in mapped:
                self.problem(ukey, f"joint {j} is listed as unmapped but {mapped[j]} maps it")
        if isinstance(data.get("joints"), dict):
            for j in data["joints"]:
                if j in unmapped and j not in mapped:
                    self.problem(
                        f"joints.{j}", f"limits for an unmapped joint are never used; remove them or map {j}"
                    )
        # Only complain about unlisted joints when the servos themselves were all valid: otherwise the
        # joints of a broken servo would be reported twice.
        if isinstance(data.get("servos"), list) and len(servos) == len(data["servos"]):
            missing = [j for j in JOINTS if j not in mapped and j not in unmapped]
            if missing:
                key = "unmapped" if "unmapped" in data else ""
                self.problem(
                    key,
                    f"joints neither mapped by a servo nor listed in 'unmapped': {', '.join(missing)}",
                )
        self.coupling([(k, s) for k, s in servos if s.drives])

    def coupling(self, servos: list[tuple[str, ServoSpec]]) -> None:
        """Servos sharing joints must have linearly independent rows (see the module docstring)."""
        n = len(servos)
        parent = list(range(n))

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        owner: dict[str, int] = {}
        for i, (_, s) in enumerate(servos):
            for j in s.joints:
                if j in owner:
                    parent[find(i)] = find(owner[j])
                else:
                    owner[j] = i
        groups: dict[int, list[int]] = {}
        for i in range(n):
            groups.setdefault(find(i), []).append(i)
        for members in groups.values():
            if len(members) < 2:
                continue
            joints = [j for j in JOINTS if any(j in servos[i][1].joints for i in members)]
            rows = np.array([[servos[i][1].joints.get(j, 0.0) for j in joints] for i in members])
            rank = int(np.linalg.matrix_rank(rows))
            if rank < len(members):
                ids = ", ".join(str(servos[i][1].id) for i in members)
                key, _ = servos[members[-1]]
                self.problem(
                    f"{key}.joints",
                    f"servos {ids} share joints {', '.join(joints)} but their ratio rows are linearly "
                    f"dependent (rank {rank} < {len(members)} servos): they would fight over the same "
                    "motion. A joint may be shared only by a coupled group with independent rows "
                    "(e.g. a differential pair)",
                )
