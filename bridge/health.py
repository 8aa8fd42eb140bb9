"""Servo health during a drive: temperature and input voltage, read every ``every`` cycles.

A hand file may give a ``health:`` section::

    health:
      every: 50              # cycles between two health reads (one transaction per bus), default 50
      max_temperature: 60    # °C; above it the run stops (exit 3) or warns (--on-fault warn)
      min_voltage: 6.5       # V: the input voltage window (both optional; none by default)
      max_voltage: 8.4

``max_temperature`` defaults to ``DEFAULT_MAX_TEMPERATURE_C``: the lowest rated operating limit of
the shipped servo models (the XL-320's +65 °C, https://emanual.robotis.com/docs/en/dxl/x/xl320/
#specifications; the AX-12A and XL330 are rated to +70 °C) less a 5 °C margin, so it is safe for
every one of them; a hand of hotter-rated servos may raise it. A servo's own firmware still trips at
its Temperature Limit; this stop comes first, with torque off on every servo, the way every drive
stop does. A failed health read decides nothing (it is logged empty); the stale-position rule
already stops a servo that stops answering.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .buses.base import Reading

DEFAULT_EVERY = 50
DEFAULT_MAX_TEMPERATURE_C = 60.0
MAX_EVERY = 100_000


@dataclass(frozen=True)
class HealthLimits:
    every: int = DEFAULT_EVERY
    max_temperature: float = DEFAULT_MAX_TEMPERATURE_C
    min_voltage: float | None = None
    max_voltage: float | None = None


def problems(limits: HealthLimits, temperatures: Mapping[int, Reading], volts: Mapping[int, float | None]):
    """The servos outside the limits in one health read: [(servo ID, what, value text)]. ``temperatures``:
    {id: Reading}; a reading that is not fresh is skipped, as is a voltage of None."""
    out: list[tuple[int, str]] = []
    for sid, r in temperatures.items():
        if not r.ok or r.value is None:
            continue
        c = r.value
        if c > limits.max_temperature:
            out.append((sid, f"temperature {c} °C > health.max_temperature {limits.max_temperature:g} °C"))
        v = volts.get(sid)
        if v is None:
            continue
        if limits.min_voltage is not None and v < limits.min_voltage:
            out.append((sid, f"input voltage {v:.1f} V < health.min_voltage {limits.min_voltage:g} V"))
        if limits.max_voltage is not None and v > limits.max_voltage:
            out.append((sid, f"input voltage {v:.1f} V > health.max_voltage {limits.max_voltage:g} V"))
    return out
