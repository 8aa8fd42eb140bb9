"""Per-model servo facts: the record types, the registry of shipped models, and value encoding.

The facts themselves are data: ``config/servo_models/*.yaml`` (ROBOTIS e-manual control tables,
Feetech memory tables, the SDKs, LeRobot and rustypot, each cited beside the fact), read and checked
once by ``bridge.model_data`` when this module is imported. A hand file may add or override models
in its ``models:`` section (``bridge.handfile``); those live in the ``Hand``, not in ``MODELS``.

Nothing here talks to hardware. Buses, the emulator and the joint map all read these records, so a
model's addresses, widths, byte order, sign encoding and sync-read support are written down once.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Generic, Literal, TypeVar

Access = Literal["r", "rw"]
Area = Literal["eeprom", "ram"]


@dataclass(frozen=True)
class Register:
    """One control-table item: address, width in bytes, access, and how a signed value is encoded.

    ``sign_bit`` is None for unsigned items; for two's complement items it is ``8*size - 1``; for
    Feetech sign-magnitude items it is the bit that carries the sign (``sign_magnitude=True``).
    """

    address: int
    size: int
    access: Access = "rw"
    area: Area = "ram"
    sign_bit: int | None = None
    sign_magnitude: bool = False
    default: int = 0
    # what the firmware takes (a write of anything else is refused where ``FirmwareRules`` says so):
    values: tuple[int, ...] | None = None  # these values only
    range: tuple[int, int] | None = None  # lo..hi inclusive
    max_from: str | None = None  # |value| at most this other register's value (Goal Current <= Limit)

    def allows(self, value: int) -> bool:
        """``value`` is one the item takes by its own table (``max_from`` aside)."""
        if self.values is not None and value not in self.values:
            return False
        return self.range is None or self.range[0] <= value <= self.range[1]

    def allowed_text(self) -> str:
        if self.values is not None:
            return ", ".join(map(str, self.values))
        return f"{self.range[0]}..{self.range[1]}" if self.range else "any"


@dataclass(frozen=True)
class ServoModel:
    """Everything the bridge needs to know about one servo model."""

    name: str
    protocol: str  # the bus protocol that speaks to it: dynamixel1, dynamixel2, feetech-sts/scs
    model_number: int | None  # None: no public source states it (a hand file must give it)
    ticks_per_rev: float  # ticks for a full turn (AX-12A/SCS0009: 1024 ticks span 300° -> 1228.8)
    tick_range: tuple[int, int]  # lowest and highest goal the firmware accepts by default
    byte_order: Literal["little", "big"]
    sync_read: bool  # the firmware answers SYNC_READ (0x82)
    load_register: str | None  # "present_current" or "present_load", or None
    load_unit: str  # what one load tick means
    registers: MappingProxyType = field(repr=False)  # name -> Register
    error_bits: MappingProxyType = field(repr=False)  # bit mask -> name, of the status ERR byte
    hardware_error_bits: MappingProxyType = field(repr=False)  # for X-series register 70
    # the firmware answers FAST_SYNC_READ (0x8A, Dynamixel 2.0): one merged status for all servos
    fast_sync_read: bool = False
    # Baud Rate register value -> bit/s (the firmware's table); empty where the data gives none
    baud_rates: MappingProxyType = field(default_factory=lambda: MappingProxyType({}), repr=False)
    sources: MappingProxyType = field(
        default_factory=lambda: MappingProxyType({}), repr=False
    )  # fact -> source
    emulator: MappingProxyType = field(
        default_factory=lambda: MappingProxyType({}), repr=False
    )  # emulator facts
    defined_at: str = ""  # file:line of its definition

    @property
    def rad_per_tick(self) -> float:
        """Angle of one tick (rad)."""
        return 2.0 * math.pi / self.ticks_per_rev

    @property
    def center_tick(self) -> int:
        return (self.tick_range[0] + self.tick_range[1] + 1) // 2

    def reg(self, name: str) -> Register:
        try:
            return self.registers[name]
        except KeyError:
            raise KeyError(f"servo model {self.name} has no register {name!r}") from None

    def has(self, name: str) -> bool:
        return name in self.registers

    def baud_code(self, baud: int) -> int | None:
        """The Baud Rate register value for ``baud`` bit/s, or None if the firmware has none for it."""
        return next((code for code, bps in self.baud_rates.items() if bps == baud), None)


T = TypeVar("T")


class PerModel(Generic[T]):
    """``make(model)`` worked out once per model record: ``PerModel(make)(model)``. Keyed by the
    record's identity, not its name (a hand file may define a model under a shipped model's name
    with other registers); the cache holds the record, so its id is never reused while it is kept."""

    def __init__(self, make: Callable[[ServoModel], T]):
        self._make = make
        self._cache: dict[int, tuple[ServoModel, T]] = {}

    def __call__(self, model: ServoModel) -> T:
        hit = self._cache.get(id(model))
        if hit is None:
            hit = self._cache[id(model)] = (model, self._make(model))
        return hit[1]

    def clear(self) -> None:
        self._cache.clear()


def _load_shipped() -> tuple[MappingProxyType, MappingProxyType]:
    from sim.infra.paths import config_dir

    from .model_data import load_model_files

    models, families = load_model_files(sorted((config_dir() / "servo_models").glob("*.yaml")))
    return MappingProxyType(models), MappingProxyType(families)


# ``MODELS`` (name -> ServoModel) and ``FAMILIES`` (the register layouts a hand file's ``models:`` may
# build on) are read from the data files on first use, not at import: checking them costs about 0.3 s,
# which every command's start-up (``graspbridge simulate --help`` included) would otherwise pay.
_shipped: tuple[MappingProxyType, MappingProxyType] | None = None


def _shipped_models() -> tuple[MappingProxyType, MappingProxyType]:
    global _shipped
    if _shipped is None:
        _shipped = _load_shipped()
    return _shipped


def __getattr__(name: str):
    if name == "MODELS":
        return _shipped_models()[0]
    if name == "FAMILIES":
        return _shipped_models()[1]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# Which protocols can talk to which models. "mock" talks to any model.
PROTOCOLS: tuple[str, ...] = ("dynamixel1", "dynamixel2", "feetech-sts", "feetech-scs", "mock")


def get_model(name: str) -> ServoModel:
    """The model called ``name``; an unknown name raises KeyError listing the known ones."""
    models = _shipped_models()[0]
    try:
        return models[name.lower()]
    except KeyError:
        raise KeyError(f"unknown servo model {name!r}; known: {', '.join(models)}") from None


def model_by_number(protocol: str, number: int) -> ServoModel | None:
    """The model a ping's model number identifies on a protocol, or None."""
    for m in _shipped_models()[0].values():
        if m.model_number == number and (m.protocol == protocol or protocol == "mock"):
            return m
    return None


def value_range(reg: Register) -> tuple[int, int]:
    """The host integers ``reg`` holds, ``(lo, hi)`` inclusive: unsigned, sign-magnitude (the sign
    bit apart: ±(2^sign_bit − 1)) or two's complement."""
    bits = 8 * reg.size
    if reg.sign_bit is None:
        return 0, (1 << bits) - 1
    if reg.sign_magnitude:
        limit = (1 << reg.sign_bit) - 1
        return -limit, limit
    return -(1 << (bits - 1)), (1 << (bits - 1)) - 1


def _misfit(reg: Register, value: int) -> ValueError:
    lo, hi = value_range(reg)
    bits = 8 * reg.size
    if reg.sign_bit is None:
        return ValueError(f"{value} does not fit an unsigned {bits}-bit register (0..{hi})")
    if reg.sign_magnitude:
        return ValueError(f"{value} exceeds the sign-magnitude limit ±{hi}")
    return ValueError(f"{value} does not fit a signed {bits}-bit register ({lo}..{hi})")


def encode_value(reg: Register, value: int) -> int:
    """A signed host integer -> the register's raw unsigned form (two's complement or sign-magnitude).

    Raises ValueError naming the limit when the value does not fit (``value_range``).
    """
    lo, hi = value_range(reg)
    if not lo <= value <= hi:
        raise _misfit(reg, value)
    if reg.sign_bit is None:
        return value
    if reg.sign_magnitude:
        return (-value) | (1 << reg.sign_bit) if value < 0 else value
    return value & ((1 << (8 * reg.size)) - 1)


def decode_value(reg: Register, raw: int) -> int:
    """The register's raw unsigned form -> a signed host integer."""
    if reg.sign_bit is None:
        return raw
    if reg.sign_magnitude:
        if raw & (1 << reg.sign_bit):
            return -(raw & ((1 << reg.sign_bit) - 1))
        return raw
    bits = 8 * reg.size
    return raw - (1 << bits) if raw & (1 << (bits - 1)) else raw


def encode_all(reg: Register, values: list[int]) -> list[int]:
    """``encode_value(reg, v)`` of each value (the same errors, for the first that does not fit)."""
    lo, hi = value_range(reg)
    if not values or not (lo <= min(values) and max(values) <= hi):
        return [encode_value(reg, v) for v in values]
    if reg.sign_bit is None:
        return list(values)
    if reg.sign_magnitude:
        sign = 1 << reg.sign_bit
        return [(-v) | sign if v < 0 else v for v in values]
    mask = (1 << (8 * reg.size)) - 1
    return [v & mask for v in values]


def decode_all(reg: Register, raws: list[int]) -> list[int]:
    """``decode_value(reg, raw)`` of each raw value."""
    if reg.sign_bit is None:
        return list(raws)
    if reg.sign_magnitude:
        sign = 1 << reg.sign_bit
        return [-(r & (sign - 1)) if r & sign else r for r in raws]
    half = 1 << (8 * reg.size - 1)  # two's complement: minus 2^bits where the top bit is set
    return [r - ((r & half) << 1) for r in raws]


def to_bytes(model: ServoModel, reg: Register, raw: int) -> bytes:
    """Raw register value -> bytes in the model's byte order."""
    return raw.to_bytes(reg.size, model.byte_order)
