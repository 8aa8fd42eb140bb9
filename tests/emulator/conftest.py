"""Fixtures for the emulator tests: start emulators and open SDK ports on them, cleaned up after."""

from __future__ import annotations

import pytest

from bridge.emulator import EmulatedServoSpec, Emulator


class FakeClock:
    """A monotonic clock the test advances by hand, so motion is exact and timing-free."""

    def __init__(self, start: float = 1000.0):
        self.t = start

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def emulator():
    """``emulator(specs_or_(n, model), protocol, **kw)`` -> a started Emulator, stopped at teardown."""
    started: list[Emulator] = []

    def make(servos, protocol: str, **kw) -> Emulator:
        if isinstance(servos, tuple):
            n, model = servos
            servos = [EmulatedServoSpec(i, model) for i in range(1, n + 1)]
        emu = Emulator(servos, protocol, **kw)
        emu.start()
        started.append(emu)
        return emu

    yield make
    for emu in started:
        emu.stop()


def _port_opener(port_handler_class, set_baud: bool):
    """Yield ``open_(path[, baud])`` -> an open SDK PortHandler; every one opened is closed afterwards."""
    ports = []

    def open_(path: str, baud: int = 1_000_000):
        ph = port_handler_class(path)
        assert ph.openPort()
        if set_baud and baud != 1_000_000:
            assert ph.setBaudRate(baud)
        ports.append(ph)
        return ph

    yield open_
    for ph in ports:
        try:
            ph.closePort()
        except Exception:
            pass


@pytest.fixture
def dxl_port():
    """``dxl_port(path, baud=1_000_000)`` -> an open dynamixel_sdk PortHandler, closed at teardown."""
    from dynamixel_sdk import PortHandler

    yield from _port_opener(PortHandler, set_baud=True)


@pytest.fixture
def scs_port():
    """``scs_port(path)`` -> an open scservo_sdk PortHandler, closed at teardown."""
    from scservo_sdk import PortHandler

    yield from _port_opener(PortHandler, set_baud=False)
