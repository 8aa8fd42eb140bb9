"""What the emulator needs beyond ``bridge.servo_models``: power-on register values, speed units, and
the per-protocol firmware rules. Data only.

Speeds are approximations from the datasheets (ticks/s); they only have to be plausible and bounded.
- X-series (XL330/XM430): Profile Velocity and Velocity Limit in 0.229 rpm (4096 ticks/rev); Profile
  Velocity 0 means "up to the Velocity Limit".
- AX-12A: Moving Speed in 0.111 rpm (1228.8 ticks/rev); 0 means "as fast as it goes" (~51 rpm at 12 V).
- Feetech STS/SCS: Goal Speed in ticks/s ("steps/s"); 0 means the servo's top speed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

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


def _facts(**kw) -> MotionFacts:
    kw["power_on"] = MappingProxyType(dict(kw.get("power_on", {})))
    return MotionFacts(**kw)


MOTION: MappingProxyType = MappingProxyType(
    {
        "xl330-m288": _facts(
            speed_register="profile_velocity",
            speed_unit=RPM_X,
            max_speed=445 * RPM_X,
            speed_limit_register="velocity_limit",
            velocity_register="present_velocity",
            load_register="present_current",
            contact_load=900,  # mA
            power_on={
                "firmware_version": 46,
                "velocity_limit": 445,
                "current_limit": 1750,
                "shutdown": 53,
                "present_input_voltage": 50,
                "present_temperature": 30,
            },
        ),
        "xm430-w350": _facts(
            speed_register="profile_velocity",
            speed_unit=RPM_X,
            max_speed=350 * RPM_X,
            speed_limit_register="velocity_limit",
            velocity_register="present_velocity",
            load_register="present_current",
            contact_load=500,  # 2.69 mA units
            power_on={
                "firmware_version": 46,
                "velocity_limit": 350,
                "current_limit": 1193,
                "shutdown": 52,
                "present_input_voltage": 120,
                "present_temperature": 30,
            },
        ),
        "ax-12a": _facts(
            speed_register="moving_speed",
            speed_unit=RPM_AX,
            max_speed=51 / 60.0 * 1228.8,
            speed_limit_register=None,
            velocity_register="present_speed",
            load_register="present_load",
            contact_load=800,  # 0.1 %
            power_on={"firmware_version": 24, "present_voltage": 120, "present_temperature": 30},
        ),
        "sts3215": _facts(
            speed_register="goal_speed",
            speed_unit=1.0,
            max_speed=3072.0,  # ~45 rpm at 7.4 V
            speed_limit_register=None,
            velocity_register="present_speed",
            load_register="present_load",
            contact_load=800,
            power_on={
                "firmware_major": 3,
                "firmware_minor": 6,
                "present_voltage": 74,
                "present_temperature": 30,
            },
        ),
        "scs0009": _facts(
            speed_register="goal_speed",
            speed_unit=1.0,
            max_speed=2048.0,  # 0.1 s/60° at 4.8 V
            speed_limit_register=None,
            velocity_register="present_speed",
            load_register="present_load",
            contact_load=800,
            power_on={
                "firmware_major": 3,
                "firmware_minor": 6,
                "present_voltage": 50,
                "present_temperature": 30,
            },
        ),
    }
)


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
    ``memory_size``: bytes of control table (reads beyond are an error).
    ``torque_values``: the values Torque Enable accepts (others: Data Range error); empty: any.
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


_ALL = frozenset({"read", "write"})
RULES: MappingProxyType = MappingProxyType(
    {
        "dynamixel2": FirmwareRules(
            name="dynamixel2",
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
        ),
    }
)

# The default model of each protocol (``graspbridge emulate --protocol P`` without ``--model``).
DEFAULT_MODEL: MappingProxyType = MappingProxyType(
    {"dynamixel2": "xl330-m288", "dynamixel1": "ax-12a", "feetech-sts": "sts3215", "feetech-scs": "scs0009"}
)
