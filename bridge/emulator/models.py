"""What the emulator needs beyond a model's registers: its motion facts (from the model data) and
the per-protocol firmware rules (data here).

Motion facts come from the ``emulator:`` entries of ``config/servo_models/*.yaml`` (a family gives the
speed registers and their unit, a model its top speed, contact load and power-on register values);
they only have to be plausible and bounded:
- X-series: Profile Velocity and Velocity Limit in 0.229 rpm; Profile Velocity 0 means "up to the
  Velocity Limit" (and a Velocity Limit of 0, "up to the model's top speed").
- AX-12A / XL-320: Moving Speed in 0.111 rpm; 0 means "as fast as it goes".
- Feetech STS/SCS: Goal Speed in ticks/s ("steps/s"); 0 means the servo's top speed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

from ..servo_models import MODELS, ServoModel

RPM_X = 0.229 / 60.0 * 4096  # ticks/s per 0.229 rpm unit
RPM_AX = 0.111 / 60.0 * 1228.8  # ticks/s per 0.111 rpm unit


@dataclass(frozen=True)
class MotionFacts:
    """How a model moves and what it reports at power-on."""

    speed_register: str  # the register that limits speed on the way to the goal
    speed_unit: float  # ticks/s per unit of that register (and of the present-velocity register)
    max_speed: float  # ticks/s when the speed register is 0 and nothing else limits it
    speed_limit_register: str | None  # X-series Velocity Limit: caps the profile, replaces 0
    velocity_register: str  # present velocity/speed, same unit as ``speed_unit``
    load_register: str  # present current or load
    contact_load: int  # load reported when pressed against an obstacle (register units)
    power_on: MappingProxyType = field(repr=False)  # register name -> host value at power-on


def motion_facts(model: ServoModel) -> MotionFacts:
    """The motion facts of ``model`` from its ``emulator`` data (checked by ``bridge.model_data``)."""
    emu: Mapping = model.emulator
    per_rpm = model.ticks_per_rev / 60.0  # ticks/s per rpm
    if "speed_unit_rpm" in emu:
        unit = emu["speed_unit_rpm"] * per_rpm
    else:
        unit = float(emu["speed_unit_ticks_per_s"])
    return MotionFacts(
        speed_register=emu["speed_register"],
        speed_unit=unit,
        max_speed=emu["max_speed_rpm"] * per_rpm,
        speed_limit_register=emu.get("speed_limit_register"),
        velocity_register=emu["velocity_register"],
        load_register=model.load_register or emu["velocity_register"],
        contact_load=int(emu["contact_load"]),
        power_on=MappingProxyType(dict(emu.get("power_on") or {})),
    )


# The shipped models' facts by name (a hand file's own models: ``motion_facts(model)``).
MOTION: MappingProxyType = MappingProxyType({name: motion_facts(m) for name, m in MODELS.items()})


@dataclass(frozen=True)
class FirmwareRules:
    """How one protocol family's firmware treats writes, limits and replies.

    ``eeprom_locked_by``: the register that, when non-zero, forbids EEPROM writes (X-series: Torque
    Enable -> Access Error; AX-12A: Lock); None: EEPROM is always writable (Feetech stores the value;
    its Lock only stops it being saved across power-off, which the emulator does not model).
    ``partial_writes``: writing part of a multi-byte item is allowed (P1, Feetech) or a Data Length
    Error (P2). ``goal_outside_limits``: "refuse" (P2 Data Limit Error; P1 Angle Limit error bit) or
    "clamp" (Feetech moves to the nearest limit; the register keeps the written value).
    ``read_only_writes``: "error" or "ignore" (Feetech: nothing changes, no error bit).
    ``srl_replies``: status return level -> the instruction kinds answered ("ping" is always answered).
    ``broadcast_ping``: every servo answers a PING to 0xFE, in ID order.
    ``sync_read``: the protocol has SYNC_READ at all; whether a servo answers it is its model's
    ``sync_read`` (and ``fast_sync_read`` for 0x8A).
    ``memory_size``: bytes of control table (reads beyond are an error).
    ``torque_values``: the values Torque Enable accepts (others: Data Range error); empty: any.
    ``homing_offset``: how the ``homing_offset`` register moves the readings (see the field).
    """

    name: str
    eeprom_locked_by: str | None
    partial_writes: bool
    goal_outside_limits: Literal["refuse", "clamp"]
    read_only_writes: Literal["error", "ignore"]
    srl_register: str
    srl_replies: MappingProxyType
    broadcast_ping: bool
    sync_read: bool
    bulk_read: bool
    memory_size: int
    torque_values: frozenset = frozenset({0, 1})
    # the firmware refuses a value outside an item's table (``Register.values``/``range``: a Data Range
    # error; ``max_from``: a Data Limit error), as ROBOTIS documents for Protocol 2.0 ("Data Range
    # Error: data to be written is out of the range"; /docs/en/dxl/protocol2/#error)
    value_checks: bool = False
    # how a model's homing_offset register moves its readings: "add" (Dynamixel X: present = encoder
    # + offset), "subtract_wrapped" (Feetech STS: (encoder - offset) mod one turn), or None
    homing_offset: str | None = None


_ALL = frozenset({"read", "write"})
RULES: MappingProxyType = MappingProxyType(
    {
        "dynamixel2": FirmwareRules(
            name="dynamixel2",
            # "Data in the EEPROM Area can only be written to if Torque Enable(64) is cleared to 0"
            # (ROBOTIS e-manual, X series control table, e.g. /docs/en/dxl/x/xc330-m288/#control-table):
            # Operating Mode (11), Current Limit (38), Return Delay Time (9) among them; an attempt
            # with torque on is an Access Error (0x07, /docs/en/dxl/protocol2/#error)
            eeprom_locked_by="torque_enable",
            partial_writes=False,
            goal_outside_limits="refuse",
            read_only_writes="error",
            srl_register="status_return_level",
            srl_replies=MappingProxyType({0: frozenset(), 1: frozenset({"read"}), 2: _ALL}),
            broadcast_ping=True,
            sync_read=True,
            bulk_read=True,
            memory_size=228,
            # "Present Position(132) = Actual Position + Homing Offset(20)": e-manual X series,
            # e.g. /docs/en/dxl/x/xc330-m288/#homing-offset
            homing_offset="add",
            value_checks=True,
        ),
        "dynamixel1": FirmwareRules(
            name="dynamixel1",
            eeprom_locked_by="lock",
            partial_writes=True,
            goal_outside_limits="refuse",
            read_only_writes="error",
            srl_register="status_return_level",
            srl_replies=MappingProxyType({0: frozenset(), 1: frozenset({"read"}), 2: _ALL}),
            broadcast_ping=False,
            sync_read=False,
            bulk_read=False,
            memory_size=50,
        ),
        "feetech-sts": FirmwareRules(
            name="feetech-sts",
            eeprom_locked_by=None,
            partial_writes=True,
            goal_outside_limits="clamp",
            read_only_writes="ignore",
            srl_register="status_return_level",
            srl_replies=MappingProxyType({0: frozenset({"read"}), 1: _ALL}),
            broadcast_ping=True,
            sync_read=True,
            bulk_read=False,
            memory_size=86,
            torque_values=frozenset(),  # 128 = "calibrate the middle" on STS; stored, torque stays off
            # register 31, "position correction": the reading is the encoder minus it, within a turn
            homing_offset="subtract_wrapped",
        ),
        "feetech-scs": FirmwareRules(
            name="feetech-scs",
            eeprom_locked_by=None,
            partial_writes=True,
            goal_outside_limits="clamp",
            read_only_writes="ignore",
            srl_register="status_return_level",
            srl_replies=MappingProxyType({0: frozenset({"read"}), 1: _ALL}),
            broadcast_ping=True,
            sync_read=True,
            bulk_read=False,
            memory_size=86,
            torque_values=frozenset(),  # 128 = "calibrate the middle" on STS; stored, torque stays off
            # register 31, "position correction": the reading is the encoder minus it, within a turn
            homing_offset="subtract_wrapped",
        ),
    }
)

# The default model of each protocol (``graspbridge emulate --protocol P`` without ``--model``).
DEFAULT_MODEL: MappingProxyType = MappingProxyType(
    {"dynamixel2": "xl330-m288", "dynamixel1": "ax-12a", "feetech-sts": "sts3215", "feetech-scs": "scs0009"}
)
