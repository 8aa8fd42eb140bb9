"""Give a new servo its ID, baud and Return Delay Time: ``graspbridge setup-servo``.

The servo must be alone on the bus (servos arrive from the factory with the same ID, 1): it is found
by pinging at each baud to try, and the setup refuses, sending nothing, when more than one servo
answers. Then, with torque off: the Return Delay Time, the ID, and last the baud (the servo answers
at its new speed as soon as that is written). Feetech EEPROM is unlocked first and locked again at
the end (``servo_setup.EEPROM_LOCKS``). Finally the servo is pinged at its new ID and baud and the
values read back. Every register is one of the model data's (``config/servo_models``), whose Baud
Rate table turns a baud into the register's value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sim.infra.errors import ConfigError

from .errors import BusError
from .ports import Found, scan_bauds
from .servo_models import model_by_number
from .servo_setup import EEPROM_LOCKS


@dataclass
class ServoIdResult:
    found: Found
    id: int
    baud: int
    return_delay: int | None
    written: list[str]


def setup_servo(
    protocol: str,
    port: str,
    new_id: int,
    *,
    search_bauds: Sequence[int],
    baud: int | None = None,
    return_delay: int | None = None,
    ids: Sequence[int] | None = None,
) -> ServoIdResult | None:
    """Re-address the one servo on ``port`` (found at one of ``search_bauds``): ID ``new_id``, baud
    ``baud`` (default: where it was found), Return Delay Time ``return_delay`` (register units; None:
    unchanged). Returns None when no servo answered. ConfigError (nothing sent) when more than one
    answered or the model is unknown; BusError when a write or the check afterwards fails."""
    from .buses.registry import create_bus

    found = scan_bauds(protocol, port, search_bauds, ids)
    if not found:
        return None
    if len(found) > 1:
        who = ", ".join(f"ID {f.id} at {f.baud} baud" for f in found)
        raise ConfigError(
            f"{len(found)} servos answer ({who}): connect only the servo to set up; nothing was written",
            where="setup-servo",
        )
    (servo,) = found
    model = model_by_number(protocol, servo.model_number)
    if model is None:
        raise ConfigError(
            f"servo {servo.id} answers as model number {servo.model_number}, which the model data does not "
            "know: nothing was written",
            where="setup-servo",
        )
    final_baud = servo.baud if baud is None else baud
    code = model.baud_code(final_baud)
    if code is None:
        rates = ", ".join(str(b) for b in sorted(model.baud_rates.values()))
        raise ConfigError(
            f"a {model.name} cannot run at {final_baud} baud; it takes: {rates}", where="--baud"
        )
    id_range = create_bus(protocol, port, servo.baud, {}).id_range
    if new_id not in id_range:
        raise ConfigError(
            f"{protocol} servo IDs are {id_range.start}..{id_range.stop - 1}, not {new_id}", where="--id"
        )
    if return_delay is not None and not model.has("return_delay_time"):
        raise ConfigError(f"a {model.name} has no Return Delay Time register", where="--return-delay")
    plan: list[tuple[str, int]] = []
    if return_delay is not None:
        plan.append(("return_delay_time", return_delay))
    if new_id != servo.id:
        plan.append(("id", new_id))
    if final_baud != servo.baud:
        plan.append(("baud_rate", code))
    lock = EEPROM_LOCKS.get(protocol)
    lock = lock if lock is not None and model.has(lock.register) else None
    written: list[str] = []
    sid, at = servo.id, servo.baud
    bus = create_bus(protocol, port, at, {sid: model})
    bus.open()
    try:
        bus.set_torque([sid], False)  # ID, baud and delay are EEPROM: written with torque off
        if lock is not None and plan:
            bus.write_register(sid, lock.register, lock.unlocked)
        for name, value in plan:
            old = bus.read_register(name, [sid])[sid]
            if old.ok and old.value == value:
                continue
            bus.write_register(sid, name, value)
            written.append(f"{name} {old.value if old.ok else '?'} -> {value}")
            if name == "id":  # from now on the servo answers at its new ID
                bus.close()
                sid = value
                bus = create_bus(protocol, port, at, {sid: model})
                bus.open()
        if lock is not None and plan:
            if final_baud != at:  # the baud was written last: talk at the new one
                bus.close()
                bus = create_bus(protocol, port, final_baud, {sid: model})
                bus.open()
                at = final_baud
            bus.write_register(sid, lock.register, lock.locked)
    finally:
        bus.close()
    check = create_bus(protocol, port, final_baud, {new_id: model})
    with check:
        number = check.ping(new_id)
        if number != servo.model_number:
            raise BusError(
                f"after the setup no {model.name} answers at ID {new_id}, {final_baud} baud "
                f"(ping: {number}); it was ID {servo.id} at {servo.baud} baud",
                servo_id=new_id,
            )
        if return_delay is not None:
            r = check.read_register("return_delay_time", [new_id])[new_id]
            if not r.ok or r.value != return_delay:
                raise BusError(
                    f"servo {new_id}: Return Delay Time reads {r.value} after writing {return_delay}",
                    servo_id=new_id,
                )
    return ServoIdResult(servo, new_id, final_baud, return_delay, written)


__all__ = ["ServoIdResult", "setup_servo"]
