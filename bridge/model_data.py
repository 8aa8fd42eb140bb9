"""Servo models read from data: the shipped ``config/servo_models/*.yaml`` and a hand file's ``models:``.

One job: turn the YAML form of a model (see ``config/servo_models/dynamixel.yaml`` for the fields)
into frozen ``ServoModel`` records, checking everything once and reporting every problem in one
``ModelDataError``, one line each, ``file:line: field: problem``.

A *family* is a control-table layout (protocol, byte order, registers, status bits); a family may
start from another (``base``) and change registers (a register set to null is removed). A *model*
names its ``family`` -- or, in a hand file, ``like: <a known model>`` to start from that model -- and
gives what is its own. Nothing here talks to hardware; ``bridge.servo_models`` holds the records'
types and the registry of shipped models.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

from sim.infra.errors import ConfigError
from sim.infra.yamlio import Locations, load_yaml

__all__ = [
    "MAX_BLOCK_SPAN",
    "REQUIRED_REGISTERS",
    "ModelDataError",
    "ModelParser",
    "load_model_files",
]

PROTOCOLS = ("dynamixel1", "dynamixel2", "feetech-sts", "feetech-scs")
# What the bridge and the emulator read or write on every model.
REQUIRED_REGISTERS = (
    "model_number",
    "id",
    "return_delay_time",
    "status_return_level",
    "min_position_limit",
    "max_position_limit",
    "torque_enable",
    "goal_position",
    "present_position",
)
MAX_BLOCK_SPAN = 32  # bytes from present position to present load (bridge.buses.present.MAX_SPAN)
_FAMILY_KEYS = (
    "base",
    "protocol",
    "byte_order",
    "eeprom_end",
    "sources",
    "error_bits",
    "hardware_error_bits",
    "baud_rates",
    "registers",
    "emulator",
)
_MODEL_KEYS = (
    "family",
    "like",
    "model_number",
    "ticks_per_rev",
    "tick_range",
    "load_register",
    "load_unit",
    "sync_read",
    "fast_sync_read",
    "sources",
    "registers",
    "emulator",
)
_REGISTER_KEYS = ("address", "size", "access", "sign", "sign_bit", "default", "values", "range", "max_from")
_FAMILY_EMULATOR_KEYS = (
    "speed_register",
    "speed_unit_rpm",
    "speed_unit_ticks_per_s",
    "speed_limit_register",
    "velocity_register",
)
_MODEL_EMULATOR_KEYS = ("max_speed_rpm", "contact_load", "power_on")
_MODEL_SOURCES = ("model_number", "sync_read", "fast_sync_read")


class ModelDataError(ConfigError):
    """Servo model data is wrong; may hold several problems, one a line (``file:line: field: ...``)."""


class ModelParser:
    """Collects families and models from one or more YAML documents, then builds the records.

    ``known``: models already defined (the shipped ones, for a hand file's ``like:``); ``families``:
    families already defined. Problems are collected in ``problems`` (``raise_problems`` raises them).
    """

    def __init__(
        self,
        known: Mapping[str, Any] | None = None,
        families: Mapping[str, dict] | None = None,
        report: Callable[[str, str], None] | None = None,
    ):
        self.known = dict(known or {})
        self.families: dict[str, dict] = dict(families or {})
        self.models: dict[str, Any] = {}
        self.problems: list[str] = []
        self._report = report  # (key, message): a caller's own collector (the hand file validator)

    # ---------------------------------------------------------------- reporting
    def problem(self, loc: Locations, key: str, message: str) -> None:
        if self._report is not None:
            self._report(key, message)
        self.problems.append(f"{loc.where(key)}: {key}: {message}")

    def raise_problems(self) -> None:
        """Raise every problem found, once each (a family's are met again by each of its models)."""
        if self.problems:
            raise ModelDataError("\n".join(dict.fromkeys(self.problems)))

    # ---------------------------------------------------------------- documents
    def add_document(self, data: Any, loc: Locations, prefix: str = "") -> None:
        """A file's ``families:`` and ``models:`` (``prefix``: the key path of the section, for a hand
        file ``models.``; the shipped files have top-level ``families``/``models``/``notes``)."""
        if not isinstance(data, Mapping):
            self.problem(loc, prefix.rstrip(".") or "(file)", "must be a mapping")
            return
        for key in data:
            if key not in ("families", "models", "notes"):
                self.problem(loc, f"{prefix}{key}", "unknown key; expected families, models, notes")
        for name, raw in _mapping(self, loc, data.get("families", {}), f"{prefix}families").items():
            self._family(str(name), raw, loc, f"{prefix}families.{name}")
        for name, raw in _mapping(self, loc, data.get("models", {}), f"{prefix}models").items():
            self.model(str(name), raw, loc, f"{prefix}models.{name}")

    def _family(self, name: str, raw: Any, loc: Locations, key: str) -> None:
        if not isinstance(raw, Mapping):
            self.problem(loc, key, "a family must be a mapping")
            return
        self._unknown(raw, _FAMILY_KEYS, loc, key)
        fam: dict = {}
        base = raw.get("base")
        if base is not None:
            if base not in self.families:
                self.problem(
                    loc, f"{key}.base", f"unknown family {base!r}; known: {', '.join(self.families)}"
                )
                return
            parent = self.families[base]
            fam = {k: (dict(v) if isinstance(v, dict) else v) for k, v in parent.items()}
        for k in ("protocol", "byte_order", "eeprom_end"):
            if k in raw:
                fam[k] = raw[k]
        for k in ("sources", "error_bits", "hardware_error_bits", "baud_rates", "emulator"):
            if k in raw:
                merged = dict(fam.get(k, {}))
                merged.update(_mapping(self, loc, raw[k], f"{key}.{k}"))
                fam[k] = merged
        regs = dict(fam.get("registers", {}))
        for rname, rraw in _mapping(self, loc, raw.get("registers", {}), f"{key}.registers").items():
            if rraw is None:
                regs.pop(rname, None)
            else:
                regs[rname] = (rraw, loc, f"{key}.registers.{rname}")
        fam["registers"] = regs
        fam["where"] = (loc, key)
        protocol = fam.get("protocol")
        if protocol not in PROTOCOLS:
            self.problem(loc, f"{key}.protocol", f"{protocol!r} is not one of {', '.join(PROTOCOLS)}")
        if fam.get("byte_order") not in ("little", "big"):
            self.problem(loc, f"{key}.byte_order", f"{fam.get('byte_order')!r} is not little or big")
        if not _is_int(fam.get("eeprom_end")) or not 0 <= fam["eeprom_end"] <= 0xFFFF:
            self.problem(loc, f"{key}.eeprom_end", f"{fam.get('eeprom_end')!r} is not an address 0..65535")
        if not isinstance(fam.get("sources", {}).get("registers"), str):
            self.problem(loc, f"{key}.sources.registers", "missing: the page the register table comes from")
        for k in ("error_bits", "hardware_error_bits"):
            for bit, text in fam.get(k, {}).items():
                if not (_is_int(bit) and 0 < bit <= 0xFF and bin(bit).count("1") == 1) or not isinstance(
                    text, str
                ):
                    self.problem(loc, f"{key}.{k}.{bit}", "must map one bit (0x01..0x80) to a name")
        for code, bps in fam.get("baud_rates", {}).items():
            if not (_is_int(code) and 0 <= code <= 0xFF and _is_int(bps) and bps > 0):
                self.problem(
                    loc, f"{key}.baud_rates.{code}", "must map a register value 0..255 to a baud (bit/s)"
                )
        self.families[name] = fam

    # ---------------------------------------------------------------- models
    def model(self, name: str, raw: Any, loc: Locations, key: str) -> None:
        """Check one model entry and, if it is sound, build it into ``self.models[name]``."""
        from bridge.servo_models import Register, ServoModel

        if name != name.lower() or not name or any(c.isspace() for c in name):
            self.problem(loc, key, f"model name {name!r} must be lower case without spaces")
        if not isinstance(raw, Mapping):
            self.problem(loc, key, "a model must be a mapping")
            return
        self._unknown(raw, _MODEL_KEYS, loc, key)
        before = len(self.problems)
        like, fam = raw.get("like"), raw.get("family")
        base: dict[str, Any] = {}
        if (like is None) == (fam is None):
            self.problem(loc, key, "give exactly one of family (a register layout) or like (a known model)")
            return
        if like is not None:
            parent = self.models.get(like) or self.known.get(like)
            if parent is None:
                known = ", ".join(sorted({*self.known, *self.models}))
                self.problem(loc, f"{key}.like", f"unknown model {like!r}; known: {known}")
                return
            base = _model_fields(parent)
        else:
            family = self.families.get(fam)
            if family is None:
                self.problem(
                    loc, f"{key}.family", f"unknown family {fam!r}; known: {', '.join(self.families)}"
                )
                return
            base = {
                "protocol": family["protocol"],
                "byte_order": family["byte_order"],
                "error_bits": dict(family.get("error_bits", {})),
                "hardware_error_bits": dict(family.get("hardware_error_bits", {})),
                "baud_rates": dict(family.get("baud_rates", {})),
                "registers": {},
                "emulator": dict(family.get("emulator", {})),
                "sources": {"registers": family.get("sources", {}).get("registers")},
            }
            for rname, (rraw, rloc, rkey) in family["registers"].items():
                reg = self._register(rraw, rloc, rkey, family.get("eeprom_end", 0))
                if reg is not None:
                    base["registers"][rname] = reg
            base["eeprom_end"] = family.get("eeprom_end", 0)
        eeprom_end = base.get("eeprom_end", _eeprom_end_of(base["registers"]))
        for rname, rraw in _mapping(self, loc, raw.get("registers", {}), f"{key}.registers").items():
            if rraw is None:
                base["registers"].pop(rname, None)
                continue
            reg = self._register(rraw, loc, f"{key}.registers.{rname}", eeprom_end)
            if reg is not None:
                base["registers"][rname] = reg
        for k in ("model_number", "ticks_per_rev", "tick_range", "load_register", "load_unit"):
            if k in raw:
                base[k] = raw[k]
        for k in ("sync_read", "fast_sync_read"):
            if k in raw:
                base[k] = raw[k]
        sources = dict(base.get("sources", {}))
        sources.update(
            {str(k): v for k, v in _mapping(self, loc, raw.get("sources", {}), f"{key}.sources").items()}
        )
        emulator = dict(base.get("emulator", {}))
        emulator.update(_mapping(self, loc, raw.get("emulator", {}), f"{key}.emulator"))
        regs: dict[str, Register] = base["registers"]
        self._check_model(name, base, sources, emulator, regs, loc, key, like is not None)
        if len(self.problems) > before:
            return
        lo, hi = base["tick_range"]
        self.models[name] = ServoModel(
            name=name,
            protocol=base["protocol"],
            model_number=base["model_number"],
            ticks_per_rev=float(base["ticks_per_rev"])
            if base["ticks_per_rev"] % 1
            else int(base["ticks_per_rev"]),
            tick_range=(int(lo), int(hi)),
            byte_order=base["byte_order"],
            sync_read=bool(base["sync_read"]),
            fast_sync_read=bool(base["fast_sync_read"]),
            load_register=base.get("load_register"),
            load_unit=str(base.get("load_unit", "")),
            registers=MappingProxyType(dict(regs)),
            error_bits=MappingProxyType(dict(base["error_bits"])),
            hardware_error_bits=MappingProxyType(dict(base["hardware_error_bits"])),
            baud_rates=MappingProxyType(dict(base.get("baud_rates", {}))),
            sources=MappingProxyType({k: str(v) for k, v in sources.items() if v is not None}),
            emulator=MappingProxyType(_frozen(emulator)),
            defined_at=loc.where(key),
        )

    def _check_model(self, name, m, sources, emulator, regs, loc, key, inherited) -> None:
        number = m.get("model_number", "missing")
        if number == "missing":
            self.problem(loc, f"{key}.model_number", "missing (give null when no public source states it)")
        elif number is not None and not (_is_int(number) and 0 <= number <= 0xFFFF):
            self.problem(loc, f"{key}.model_number", f"{number!r} is not a whole number 0..65535 (or null)")
        tpr = m.get("ticks_per_rev")
        if not isinstance(tpr, int | float) or isinstance(tpr, bool) or not math.isfinite(tpr) or tpr <= 0:
            self.problem(loc, f"{key}.ticks_per_rev", f"{tpr!r} must be a positive number")
        tr = m.get("tick_range")
        pos = regs.get("goal_position")
        if not (
            isinstance(tr, list | tuple) and len(tr) == 2 and all(_is_int(v) for v in tr) and tr[0] < tr[1]
        ):
            self.problem(loc, f"{key}.tick_range", f"{tr!r} must be [lo, hi] ticks with lo < hi")
        elif pos is not None and pos.sign_bit is None and not (0 <= tr[0] and tr[1] < 1 << (8 * pos.size)):
            self.problem(
                loc, f"{key}.tick_range", f"{list(tr)} does not fit the {pos.size}-byte goal position"
            )
        for k in ("sync_read", "fast_sync_read"):
            if not isinstance(m.get(k), bool):
                self.problem(loc, f"{key}.{k}", f"{m.get(k)!r} must be true or false")
        protocol = m.get("protocol")
        if m.get("sync_read") is True and protocol == "dynamixel1":
            self.problem(loc, f"{key}.sync_read", "Dynamixel Protocol 1.0 has no SYNC_READ")
        if m.get("fast_sync_read") is True and protocol != "dynamixel2":
            self.problem(
                loc, f"{key}.fast_sync_read", f"FAST_SYNC_READ is a Dynamixel 2.0 instruction, not {protocol}"
            )
        if m.get("fast_sync_read") is True and m.get("sync_read") is False:
            self.problem(loc, f"{key}.fast_sync_read", "a model with fast sync read has sync read too")
        for rname, reg in regs.items():
            if reg.max_from is not None and reg.max_from not in regs:
                self.problem(
                    loc, f"{key}.registers.{rname}.max_from", f"{reg.max_from!r} is not one of its registers"
                )
        missing = [r for r in REQUIRED_REGISTERS if r not in regs]
        if missing:
            self.problem(loc, f"{key}.registers", f"missing registers the bridge needs: {', '.join(missing)}")
        load = m.get("load_register")
        if load is not None and load not in regs:
            self.problem(loc, f"{key}.load_register", f"{load!r} is not one of its registers")
        elif load is not None and "present_position" in regs:
            span = _span(regs["present_position"], regs[load])
            if span > MAX_BLOCK_SPAN:
                self.problem(
                    loc,
                    f"{key}.load_register",
                    f"{load} lies {span} bytes from present_position: more than one read ({MAX_BLOCK_SPAN})",
                )
        if not isinstance(m.get("load_unit", ""), str):
            self.problem(loc, f"{key}.load_unit", "must be text, e.g. '1 mA'")
        if not inherited:
            for s in _MODEL_SOURCES:
                if not isinstance(sources.get(s), str) or not sources[s].strip():
                    self.problem(loc, f"{key}.sources.{s}", "missing: where this fact comes from")
        self._check_emulator(emulator, regs, loc, f"{key}.emulator")

    def _check_emulator(self, emu: dict, regs, loc, key) -> None:
        for k in emu:
            if k not in _FAMILY_EMULATOR_KEYS + _MODEL_EMULATOR_KEYS:
                self.problem(loc, f"{key}.{k}", "unknown key")
        for k in ("speed_register", "velocity_register"):
            if emu.get(k) not in regs:
                self.problem(loc, f"{key}.{k}", f"{emu.get(k)!r} is not one of its registers")
        limit = emu.get("speed_limit_register")
        if limit is not None and limit not in regs:
            self.problem(loc, f"{key}.speed_limit_register", f"{limit!r} is not one of its registers")
        units = [k for k in ("speed_unit_rpm", "speed_unit_ticks_per_s") if k in emu]
        if len(units) != 1 or not _positive(emu[units[0]]):
            self.problem(
                loc, f"{key}.speed_unit_rpm", "give one positive speed_unit_rpm or speed_unit_ticks_per_s"
            )
        if not _positive(emu.get("max_speed_rpm")):
            self.problem(loc, f"{key}.max_speed_rpm", f"{emu.get('max_speed_rpm')!r} must be a positive rpm")
        if not _is_int(emu.get("contact_load")) or emu["contact_load"] < 0:
            self.problem(loc, f"{key}.contact_load", "must be a whole number >= 0 (load register units)")
        for rname, value in (emu.get("power_on") or {}).items():
            if rname not in regs:
                self.problem(loc, f"{key}.power_on.{rname}", "not one of its registers")
            elif not _is_int(value):
                self.problem(loc, f"{key}.power_on.{rname}", f"{value!r} is not a whole number")

    def _register(self, raw: Any, loc: Locations, key: str, eeprom_end: int):
        from bridge.servo_models import Register

        if not isinstance(raw, Mapping):
            self.problem(loc, key, "a register must be a mapping {address, size, ...} (or null to remove it)")
            return None
        self._unknown(raw, _REGISTER_KEYS, loc, key)
        address, size = raw.get("address"), raw.get("size")
        ok = True
        if not _is_int(address) or not 0 <= address <= 0xFFFF:
            self.problem(loc, f"{key}.address", f"{address!r} is not an address 0..65535")
            ok = False
        if size not in (1, 2, 4):
            self.problem(loc, f"{key}.size", f"{size!r} is not 1, 2 or 4 bytes")
            ok = False
        access = raw.get("access", "rw")
        if access not in ("r", "rw"):
            self.problem(loc, f"{key}.access", f"{access!r} is not r or rw")
            ok = False
        sign, sign_bit = raw.get("sign", "none"), raw.get("sign_bit")
        if sign not in ("none", "twos"):
            self.problem(loc, f"{key}.sign", f"{sign!r} is not none or twos (sign-magnitude: sign_bit: N)")
            ok = False
        if sign_bit is not None and (
            sign == "twos" or not _is_int(sign_bit) or not (ok and 0 < sign_bit < 8 * size)
        ):
            self.problem(loc, f"{key}.sign_bit", f"{sign_bit!r} must be a bit inside the {size}-byte item")
            ok = False
        default = raw.get("default", 0)
        if not _is_int(default):
            self.problem(loc, f"{key}.default", f"{default!r} is not a whole number")
            ok = False
        values, rng, max_from = raw.get("values"), raw.get("range"), raw.get("max_from")
        if values is not None and not (isinstance(values, list) and values and all(map(_is_int, values))):
            self.problem(loc, f"{key}.values", f"{values!r} must be a list of whole numbers")
            ok = False
        if rng is not None and not (
            isinstance(rng, list) and len(rng) == 2 and all(map(_is_int, rng)) and rng[0] <= rng[1]
        ):
            self.problem(loc, f"{key}.range", f"{rng!r} must be [lo, hi] whole numbers with lo <= hi")
            ok = False
        if max_from is not None and not isinstance(max_from, str):
            self.problem(loc, f"{key}.max_from", f"{max_from!r} must be a register name")
            ok = False
        if not ok:
            return None
        if sign == "twos":
            bit, magnitude = 8 * size - 1, False
        elif sign_bit is not None:
            bit, magnitude = sign_bit, True
        else:
            bit, magnitude = None, False
        area = "eeprom" if address < eeprom_end else "ram"
        return Register(
            address,
            size,
            access=access,
            area=area,
            sign_bit=bit,
            sign_magnitude=magnitude,
            default=default,
            values=tuple(values) if values is not None else None,
            range=(rng[0], rng[1]) if rng is not None else None,
            max_from=max_from,
        )

    def _unknown(self, raw: Mapping, allowed: Iterable[str], loc: Locations, key: str) -> None:
        for k in raw:
            if k not in allowed:
                self.problem(loc, f"{key}.{k}", f"unknown key; expected one of {', '.join(allowed)}")


def load_model_files(paths: Iterable[str | Path]) -> tuple[dict[str, Any], dict[str, dict]]:
    """Read and check the model files: ({name: ServoModel}, {family name: family}); raises one
    ``ModelDataError`` with every problem of every file."""
    parser = ModelParser()
    for path in paths:
        data, loc = load_yaml(path)
        parser.add_document(data, loc)
    seen: dict[int, str] = {}
    for name, m in parser.models.items():  # a ping must name one model per protocol
        if m.model_number is None:
            continue
        other = seen.get((m.protocol, m.model_number))
        if other:
            parser.problems.append(
                f"{m.defined_at}: models.{name}.model_number: {m.model_number} is {other}'s too"
            )
        seen[(m.protocol, m.model_number)] = name
    parser.raise_problems()
    return parser.models, parser.families


# ------------------------------------------------------------------------------------------ helpers
def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _positive(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v > 0


def _mapping(parser: ModelParser, loc: Locations, value: Any, key: str) -> dict:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        parser.problem(loc, key, "must be a mapping")
        return {}
    return dict(value)


def _span(a, b) -> int:
    return max(a.address + a.size, b.address + b.size) - min(a.address, b.address)


def _eeprom_end_of(regs: Mapping) -> int:
    ram = [r.address for r in regs.values() if r.area == "ram"]
    return min(ram) if ram else 0


def _frozen(d: Mapping) -> dict:
    return {k: MappingProxyType(dict(v)) if isinstance(v, Mapping) else v for k, v in d.items()}


def _model_fields(m) -> dict[str, Any]:
    """A built model as the mutable fields a ``like:`` entry starts from."""
    return {
        "protocol": m.protocol,
        "byte_order": m.byte_order,
        "error_bits": dict(m.error_bits),
        "hardware_error_bits": dict(m.hardware_error_bits),
        "baud_rates": dict(m.baud_rates),
        "registers": dict(m.registers),
        "emulator": {k: dict(v) if isinstance(v, Mapping) else v for k, v in m.emulator.items()},
        "sources": dict(m.sources),
        "model_number": m.model_number,
        "ticks_per_rev": m.ticks_per_rev,
        "tick_range": list(m.tick_range),
        "load_register": m.load_register,
        "load_unit": m.load_unit,
        "sync_read": m.sync_read,
        "fast_sync_read": m.fast_sync_read,
        "eeprom_end": _eeprom_end_of(m.registers),
    }
