"""The output policy: inputs, devices and existing files are never replaced; folders appear whole."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from ringseg.core.atomic import write_text
from ringseg.core.errors import OutputError
from ringseg.core.interrupts import Terminated, exit_status, terminate_as_interrupt
from ringseg.core.output import check_output_file, check_output_folder, staged_folder


def test_an_input_is_refused_however_it_is_spelled(tmp_path, monkeypatch):
    src = tmp_path / "run.bag"
    src.write_bytes(b"data")
    (tmp_path / "link.bag").symlink_to(src)
    monkeypatch.chdir(tmp_path)
    for spelling in ("run.bag", "./run.bag", str(src), "link.bag", "sub/../run.bag"):
        (tmp_path / "sub").mkdir(exist_ok=True)
        with pytest.raises(OutputError, match="is the input"):
            check_output_file(spelling, inputs=[src], overwrite=True)
    assert src.read_bytes() == b"data"


def test_an_existing_file_needs_overwrite(tmp_path):
    out = tmp_path / "r.json"
    out.write_text("{}")
    with pytest.raises(OutputError, match="--overwrite"):
        check_output_file(out)
    assert check_output_file(out, overwrite=True) == out


@pytest.mark.parametrize("kind", ["fifo", "device", "folder", "broken link"])
def test_what_is_not_a_regular_file_is_never_replaced(tmp_path, kind):
    out = tmp_path / "out.json"
    if kind == "fifo":
        os.mkfifo(out)
    elif kind == "device":
        if os.geteuid() != 0:
            pytest.skip("making a device node needs root")
        os.mknod(out, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a copy of /dev/null
    elif kind == "folder":
        out.mkdir()
    else:
        out.symlink_to(tmp_path / "nowhere")
    with pytest.raises(OutputError):
        check_output_file(out, overwrite=True)
    if kind in ("fifo", "device"):
        with pytest.raises(OutputError, match="not a regular file"):
            write_text(out, "x")  # the atomic writer refuses too
        assert not out.is_file()


def test_a_parent_that_is_a_file_is_named(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        check_output_file(tmp_path / "f" / "out.json")


def test_a_folder_must_be_new_or_empty_unless_overwrite(tmp_path):
    d = tmp_path / "d"
    assert check_output_folder(d) == d
    d.mkdir()
    check_output_folder(d)
    (d / "x").write_text("x")
    with pytest.raises(OutputError, match="not empty"):
        check_output_folder(d)
    check_output_folder(d, overwrite=True)
    with pytest.raises(OutputError, match="not a folder"):
        check_output_folder(d / "x")


def test_a_staged_folder_appears_whole_or_not_at_all(tmp_path):
    d = tmp_path / "out"
    with staged_folder(d) as tmp:
        (tmp / "a.txt").write_text("a")
        assert not d.exists()
    assert (d / "a.txt").read_text() == "a"
    for exc in (ValueError("bad"), KeyboardInterrupt(), Terminated(signal.SIGTERM)):
        with pytest.raises(type(exc)):
            with staged_folder(tmp_path / "new") as tmp:
                (tmp / "b.txt").write_text("b")
                raise exc
        assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_overwrite_replaces_our_names_only_and_only_when_complete(tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    (d / "users.txt").write_text("theirs")
    (d / "ours.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with staged_folder(d, overwrite=True) as tmp:
            (tmp / "ours.txt").write_text("new")
            raise RuntimeError
    assert (d / "ours.txt").read_text() == "old"
    with staged_folder(d, overwrite=True) as tmp:
        (tmp / "ours.txt").write_text("new")
        (tmp / "sub").mkdir()
    assert sorted(p.name for p in d.iterdir()) == ["ours.txt", "sub", "users.txt"]
    assert (d / "ours.txt").read_text() == "new" and (d / "users.txt").read_text() == "theirs"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_of_two_runs_into_one_new_folder_the_second_is_refused(tmp_path):
    d = tmp_path / "out"
    first, second = staged_folder(d), staged_folder(d)
    a, b = first.__enter__(), second.__enter__()  # both pass the "new or empty" check
    (a / "first").write_text("1")
    (b / "second").write_text("2")
    first.__exit__(None, None, None)
    with pytest.raises(OutputError, match="another run"):
        second.__exit__(None, None, None)
    assert [p.name for p in d.iterdir()] == ["first"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_sigterm_unwinds_like_ctrl_c():
    old, hook = signal.getsignal(signal.SIGTERM), sys.unraisablehook
    try:
        terminate_as_interrupt()
        with pytest.raises(KeyboardInterrupt) as info:
            os.kill(os.getpid(), signal.SIGTERM)
            signal.sigtimedwait([], 0.5) if hasattr(signal, "sigtimedwait") else None
        assert exit_status(info.value) == 128 + signal.SIGTERM
        assert exit_status(KeyboardInterrupt()) == 128 + signal.SIGINT
    finally:
        signal.signal(signal.SIGTERM, old)
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
        sys.unraisablehook = hook


#: A SIGTERM that arrives while a ``__del__`` runs (as in the import system's lock callbacks): its
#: exception cannot leave the callback; the process must stop all the same.
IN_A_CALLBACK = """
import os, signal, sys
from ringseg.core.interrupts import exit_status, terminate_as_interrupt

class Dying:
    def __del__(self):
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(1000):
            pass

terminate_as_interrupt()
try:
    d = Dying()
    del d
    for _ in range(10 ** 8):
        pass
    print("ran on")
except KeyboardInterrupt as exc:
    sys.exit(exit_status(exc))
"""


def test_a_signal_inside_a_callback_still_stops_the_process():
    root = Path(__file__).resolve().parents[1]
    run = subprocess.run([sys.executable, "-c", IN_A_CALLBACK], cwd=root, capture_output=True, text=True, check=False,
                         env=dict(os.environ, PYTHONPATH=str(root)), timeout=60)
    assert run.returncode == 128 + signal.SIGTERM, (run.stdout, run.stderr)
    assert "ran on" not in run.stdout and "Exception ignored" not in run.stderr, run.stderr
