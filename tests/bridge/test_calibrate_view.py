"""The calibration's live view: each servo's present position and min/max so far, updated in place on
a terminal and as plain blocks (throttled, only on change) elsewhere; and the session showing it."""

from __future__ import annotations

import io

from bridge.buses.mock import ManualClock
from bridge.calibrate_session import CalibrationSession
from bridge.calibrate_view import LiveView, live_text
from bridge.drive import bus_for
from bridge.handfile import load_hand


def _servo():
    return load_hand("tendon5").servo(2)


def test_live_text_gives_now_min_max_and_follows_the_seam():
    s = _servo()
    assert live_text(s, []) == f"{s.describe()}: no reading yet"
    assert (
        live_text(s, [2000, 2300, 1900, 2100]) == f"{s.describe()}: now 2100, min 1900, max 2300 (400 ticks)"
    )
    across = live_text(s, [100, 10, 4050, 3900])  # down through 0 -> 4095
    assert "now 3900, min -196, max 100 (296 ticks) (crossed the seam)" in across


def test_on_a_terminal_the_lines_are_redrawn_in_place():
    out = io.StringIO()
    view = LiveView(out, tty=True)
    view.draw(["  a", "  b"])
    assert out.getvalue() == "\x1b[2K  a\n\x1b[2K  b\n"
    view.draw(["  a", "  b"])  # unchanged: nothing written
    assert out.getvalue().count("\n") == 2
    view.draw(["  a2", "  b2"])
    assert out.getvalue().endswith("\x1b[2F\x1b[2K  a2\n\x1b[2K  b2\n")  # back up two lines, rewrite


def test_elsewhere_plain_blocks_at_most_every_few_seconds_and_the_final_state():
    out, clock = io.StringIO(), ManualClock(100.0)
    view = LiveView(out, tty=False, plain_every_s=2.0, clock=clock)
    view.draw(["  x 1"])
    view.draw(["  x 2"])  # too soon: skipped
    clock.advance(2.5)
    view.draw(["  x 3"])
    view.draw(["  x 4"], final=True)  # the end of the step: always shown
    assert out.getvalue() == "  x 1\n  x 3\n  x 4\n"
    assert "\x1b" not in out.getvalue()


def test_the_session_shows_each_servo_live_while_it_is_moved():
    hand = load_hand("tendon5").with_mock_buses()
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    bus = buses[next(iter(buses))]
    out = io.StringIO()
    calls = iter([None, "thumb"])

    def read_line() -> str:
        step = next(calls, None)
        if step == "thumb":  # the user turns servo 1 (the thumb) while the view runs
            for ticks in (1500, 2600, 2200):
                bus.mock_servos[1].position = ticks
                session.sampler.wait_for_sweeps(session.sampler.sweeps + 2)
            view.stop()  # the final state is drawn now (the session stops it too)
        return ""

    view = LiveView(out, tty=False, plain_every_s=0.0)
    lines: list[str] = []
    session = CalibrationSession(
        hand, buses, read_line=read_line, write=lines.append, each="servo", interval_s=0.002, live=view
    )
    session.steps = session.steps[:2]  # the zero pose and servo 1
    session.run()
    shown = out.getvalue()
    assert "servo 1 (thumb_curl: " in shown and "now 2200, min 1500, max 2600" in shown
