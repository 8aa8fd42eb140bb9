"""The health block: a servo's present input voltage and present temperature read as ONE byte range.

Read on a slower schedule than the present block (``Bus.read_health``, every ``health.every``
cycles of a drive), through the same sync-read machinery: one transaction per bus. The two registers
are neighbours in every control table the project defines (addresses from the tables cited in
``config/servo_models``):

    X series (P2)      present input voltage @144 (2, 0.1 V), present temperature @146 (1, °C)  3 bytes
    XL-320 (P2)        present voltage @45 (1, 0.1 V), present temperature @46 (1, °C)          2 bytes
    AX-12A/18A (P1)    present voltage @42 (1, 0.1 V), present temperature @43 (1, °C)          2 bytes
    STS / SCS (Feetech) present voltage @62 (1, 0.1 V), present temperature @63 (1, °C)         2 bytes

Its length differs from the present block's (6 or 10 bytes), so a late reply of one is never decoded
as the other (``serialport.collect_replies`` skips a status of the wrong length; see
``bridge/buses/present.py``). Voltages are in 0.1 V on every model above.
"""

from __future__ import annotations

from dataclasses import dataclass

from bridge.servo_models import PerModel, Register, ServoModel, decode_value

VOLTAGE_REGISTERS = ("present_input_voltage", "present_voltage")
VOLT_PER_UNIT = 0.1


@dataclass(frozen=True)
class HealthBlock:
    """Where a model's present voltage and temperature lie inside one read."""

    register: Register  # the block as one read-only item (what goes on the wire)
    voltage: Register
    temperature: Register
    byte_order: str

    @property
    def length(self) -> int:
        return self.register.size

    def split(self, raw: int) -> tuple[float, int]:
        """The block's raw value -> (input voltage in V, temperature in °C)."""
        data = raw.to_bytes(self.register.size, self.byte_order)  # type: ignore[arg-type]
        return VOLT_PER_UNIT * self._field(data, self.voltage), self._field(data, self.temperature)

    def _field(self, data: bytes, reg: Register) -> int:
        start = reg.address - self.register.address
        return decode_value(reg, int.from_bytes(data[start : start + reg.size], self.byte_order))  # type: ignore[arg-type]


def health_block(model: ServoModel) -> HealthBlock | None:
    """The health block of ``model``, or None when it has no voltage and temperature registers side
    by side (its health is then not read). Computed once per model record."""
    return _BLOCKS(model)


def _block_of(model: ServoModel) -> HealthBlock | None:
    name = next((n for n in VOLTAGE_REGISTERS if model.has(n)), None)
    if name is None or not model.has("present_temperature"):
        return None
    voltage, temperature = model.reg(name), model.reg("present_temperature")
    start = min(voltage.address, temperature.address)
    end = max(voltage.address + voltage.size, temperature.address + temperature.size)
    if end - start > voltage.size + temperature.size:  # not neighbours: not one read
        return None
    return HealthBlock(Register(start, end - start, access="r"), voltage, temperature, model.byte_order)


_BLOCKS: PerModel[HealthBlock | None] = PerModel(_block_of)
