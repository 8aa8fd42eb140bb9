"""``sim.infra.paths.check_output``: the one check of every output path, before any work starts."""

from __future__ import annotations

import os

import pytest

from sim.infra.errors import OutputError
from sim.infra.paths import check_output, check_output_folder, open_output


def test_a_new_file_in_an_existing_folder_is_fine(tmp_path):
    assert check_output(tmp_path / "new.csv") == tmp_path / "new.csv"
    assert not (tmp_path / "new.csv").exists()  # checking writes nothing


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda tmp: tmp, "is a directory"),
        (lambda tmp: tmp / "nodir" / "x.csv", "folder .*nodir does not exist"),
        (lambda tmp: "/proc/x.csv", "cannot write the log under /proc"),
        (lambda tmp: "/proc/self/status", "cannot write the log under /proc"),
        (lambda tmp: "/sys/x.csv", "under /sys"),
        (lambda tmp: "/dev/full", "under /dev"),
        (lambda tmp: "", "path is empty"),
    ],
)
def test_unusable_paths_are_one_line_errors(tmp_path, make, message):
    with pytest.raises(OutputError, match=message) as err:
        check_output(make(tmp_path), what="log", force=True)
    assert "\n" not in str(err.value)


def test_a_device_or_pipe_elsewhere_is_not_a_regular_file(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="is not a regular file"):
        check_output(fifo, force=True)


def test_a_symlink_into_proc_is_refused(tmp_path):
    link = tmp_path / "link.csv"
    link.symlink_to("/proc/self/status")
    with pytest.raises(OutputError, match="under /proc"):
        check_output(link, force=True)


def test_an_input_is_refused_through_another_spelling(tmp_path):
    hand = tmp_path / "h.yaml"
    hand.write_text("x: 1\n")
    (tmp_path / "sub").mkdir()
    with pytest.raises(OutputError, match="an input of this run"):
        check_output(tmp_path / "sub" / ".." / "h.yaml", force=True, inputs=[hand])


def test_the_folder_for_default_names(tmp_path):
    assert check_output_folder(tmp_path / "runs") == tmp_path / "runs"
    assert not (tmp_path / "runs").exists()
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match="is not a folder"):
        check_output_folder(tmp_path / "file")


def test_open_output_is_exclusive_without_force(tmp_path):
    path = tmp_path / "x.csv"
    with open_output(path) as f:
        f.write("a\n")
    with pytest.raises(FileExistsError):
        open_output(path)
    with open_output(path, force=True) as f:
        f.write("b\n")
    assert path.read_text() == "b\n"
