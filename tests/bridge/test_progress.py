"""Progress lines: shown only on a terminal, overwrite themselves, estimate the time left."""

import io

from bridge.progress import Progress


class FakeTty(io.StringIO):
    def isatty(self):
        return True


def test_silent_when_not_a_terminal():
    out = io.StringIO()
    p = Progress("run", out)
    p.update(5, 10, "close")
    p.done()
    assert out.getvalue() == ""


def test_a_terminal_gets_one_self_overwriting_line():
    out = FakeTty()
    p = Progress("dry-run", out, interval_s=0)
    p.update(3, 10, "close", seconds_per_cycle=0.5)
    p.update(10, 10, "carry", seconds_per_cycle=0.5)
    p.done()
    text = out.getvalue()
    assert text.startswith("\rdry-run: cycle 3/10  phase close ") and "3.5 s left" in text
    assert text.endswith("0.0 s left\n") and text.count("\n") == 1


def test_a_terminal_that_went_away_turns_progress_off_without_an_error():
    import io

    from bridge.progress import Progress

    class Gone(io.StringIO):
        def write(self, text):
            raise OSError(5, "Input/output error")

    p = Progress("drive", stream=Gone(), enabled=True, interval_s=0.0)
    p.update(1, 10, "close")
    assert p.enabled is False
    p.update(2, 10, "close")
    p.done()
