"""Every command follows the output policy (ringseg/core/output.py) for every output, before any work:
an existing output needs --overwrite, an input (and its sidecars) is never an output however it is
spelled, what is not a regular file (or folder) is never replaced, and an error leaves nothing behind.
A bad labels sidecar blocks only what needs labels. Failed writes are one line too."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from ringseg.cli import main

ROOT = Path(__file__).resolve().parents[1]

#: command -> argv for inputs ``rec`` (a recording) and the output ``out``; its kind of output
COMMANDS: dict[str, tuple[str, object]] = {
    "identify": ("file", lambda rec, out: ["identify", rec, "--out", out]),
    "evaluate --json": ("file", lambda rec, out: ["evaluate", rec, "--json", out]),
    "evaluate --plot": ("file", lambda rec, out: ["evaluate", rec, "--json", "e.json", "--plot", out]),
    "view": ("file", lambda rec, out: ["view", rec, "--out", out]),
    "simulate": ("file", lambda rec, out: ["simulate", "--out", out]),
    "calibrate": ("file", lambda rec, out: ["calibrate", rec, "--auto", "--out", out]),
    "watch": ("file", lambda rec, out: ["watch", rec, "--reference", rec, "--rate", "0", "--out", out]),
    "clip": ("file", lambda rec, out: ["clip", rec, "--result", "r.json", "--segment", "0", "--out", out]),
    "replay": ("folder", lambda rec, out: ["replay", rec, "--out", out]),
    "perceive": ("folder", lambda rec, out: ["perceive", rec, "--out", out]),
    "skills": ("folder", lambda rec, out: ["skills", rec, "--out", out]),
    "demo": ("folder", lambda rec, out: ["demo", "--out", out]),
    "dataset": ("folder", lambda rec, out: ["dataset", "test-a", "--out", out]),
    "clip --gallery": ("folder", lambda rec, out: ["clip", rec, "--result", "r.json", "--gallery", out]),
}
#: the commands whose outputs may not be an input's sidecar either (calibrate's default output is the
#: recording's scene sidecar: it may write that one)
WITH_INPUTS = [c for c in COMMANDS if c not in ("simulate", "demo", "dataset", "calibrate")]
INPUT_SPELLINGS = ["run.bag", "./run.bag", "{abs}/run.bag", "sub/../run.bag", "link.bag"]


def _name(command: str, stem: str = "out") -> str:
    """An output name the command accepts (view writes .html, simulate .bag or .mcap)."""
    kind = COMMANDS[command][0]
    if kind == "folder":
        return stem
    return stem + {"view": ".html", "simulate": ".bag", "evaluate --plot": ".png", "clip": ".mp4"}.get(command, ".json")


def _run(command: str, out: str, *extra: str, rec: str = "run.bag") -> int:
    try:
        return main([*COMMANDS[command][1](rec, out), *extra])
    except SystemExit as exc:  # refused while parsing
        return int(exc.code)


def _one_line_error(capsys, *words: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    for w in words:
        assert w in err[0], err
    return err[0]


@pytest.fixture
def here(tmp_path, monkeypatch):
    """A working folder with a recording ``run.bag`` and its two sidecars (contents never read)."""
    monkeypatch.chdir(tmp_path)
    for name in ("run.bag", "run.labels.json", "run.scene.json"):
        (tmp_path / name).write_text("input: " + name)
    return tmp_path


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"") for p in sorted(folder.rglob("*"))}


@pytest.mark.parametrize("command", COMMANDS)
def test_an_existing_output_needs_overwrite(command, here, capsys):
    out = here / _name(command)
    if COMMANDS[command][0] == "folder":
        out.mkdir()
        (out / "theirs.txt").write_text("theirs")
    else:
        out.write_text("theirs")
    before = _listing(here)
    assert _run(command, str(out)) == 2
    _one_line_error(capsys, "--overwrite")
    assert _listing(here) == before


def _refused_as_input(command: str, spelling: str, here: Path, capsys) -> None:
    (here / "sub").mkdir()
    (here / "link.bag").symlink_to(here / "run.bag")
    before = _listing(here)
    assert _run(command, spelling.format(abs=here), "--overwrite") == 2
    # view writes .html only and clip videos, so their suffix rules refuse the name first
    suffix_rule = {"view": "expected an .html file name", "clip": "expected a video file name"}
    _one_line_error(capsys, suffix_rule.get(command, "refusing to overwrite it"))
    assert _listing(here) == before


@pytest.mark.parametrize("spelling", [*INPUT_SPELLINGS, "run.labels.json", "run.scene.json"])
@pytest.mark.parametrize("command", WITH_INPUTS)
def test_an_input_or_its_sidecar_is_never_an_output(command, spelling, here, capsys):
    _refused_as_input(command, spelling, here, capsys)


@pytest.mark.parametrize("spelling", [*INPUT_SPELLINGS, "run.labels.json"])
def test_an_input_or_its_labels_is_never_an_output_of_calibrate(spelling, here, capsys):
    _refused_as_input("calibrate", spelling, here, capsys)


@pytest.mark.parametrize("what", ["null device", "full device", "folder", "parent is a file"])
@pytest.mark.parametrize("command", COMMANDS)
def test_what_is_not_a_regular_output_is_refused(command, what, here, capsys):
    folder_kind = COMMANDS[command][0] == "folder"
    out = here / _name(command)
    if what.endswith("device"):
        if os.geteuid() != 0:
            pytest.skip("making a device node needs root")
        os.mknod(out, stat.S_IFCHR | 0o666, os.makedev(1, 3 if what == "null device" else 7))
    elif what == "folder":
        if folder_kind:
            pytest.skip("a folder is this command's output")
        out.mkdir()
    else:
        (here / "f").write_text("a file")
        out = here / "f" / _name(command)
    before = _listing(here)
    assert _run(command, str(out), "--overwrite") == 2
    _one_line_error(capsys)
    assert _listing(here) == before
    if what.endswith("device"):
        assert stat.S_ISCHR(os.stat(out).st_mode)


@pytest.mark.parametrize("command", COMMANDS)
def test_an_error_leaves_no_folder_behind(command, here, capsys):
    (here / "run.bag").write_bytes(b"not a recording at all")
    extra = {"simulate": ["--scenario", "nowhere"], "demo": ["--seed", "-1"], "dataset": ["--operator", "nobody"],
             "evaluate --plot": []}.get(command, [])
    before = _listing(here)
    assert _run(command, str(here / "new" / "sub" / _name(command)), *extra) == 2
    _one_line_error(capsys)
    assert _listing(here) == before


# -- labels are read only by what needs them ----------------------------------------------------------

@pytest.fixture(scope="module")
def bad_sidecar(tmp_path_factory) -> Path:
    """A 10 s two-arm recording whose labels sidecar has a bad field."""
    from ringseg.io import write_recording
    from twin.example import example_trace

    d = tmp_path_factory.mktemp("sidecar")
    trace, _ = example_trace()
    path = write_recording(trace, d / "run.bag")
    (d / "run.labels.json").write_text(json.dumps({"segments": [{"start": 2.0, "end": 1.0, "action": "grasp"}]}))
    return path


def test_unsupervised_identify_and_view_are_not_blocked_by_a_bad_sidecar(bad_sidecar, tmp_path, capsys):
    result = tmp_path / "result.json"
    assert main(["identify", str(bad_sidecar), "--mode", "unsupervised", "--frames", "none",
                 "--out", str(result)]) == 0
    assert json.loads(result.read_text())["segments"]
    assert main(["view", str(bad_sidecar), "--out", str(tmp_path / "replay.html")]) == 0
    assert (tmp_path / "replay.html").stat().st_size > 0


@pytest.mark.parametrize("argv", [["identify", "--mode", "prototype", "--frames", "none", "--out", "r.json"],
                                  ["evaluate", "--frames", "none", "--json", "e.json"]])
def test_what_needs_labels_names_the_sidecars_own_error(argv, bad_sidecar, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([argv[0], str(bad_sidecar), *argv[1:]]) == 2
    line = _one_line_error(capsys, "run.labels.json")
    assert "none were found" not in line
    assert list(tmp_path.iterdir()) == []


def test_two_identical_views_are_the_same_bytes(bad_sidecar, tmp_path):
    pages = [tmp_path / "a.html", tmp_path / "b.html"]
    for page in pages:
        assert main(["view", str(bad_sidecar), "--out", str(page)]) == 0
    assert pages[0].read_bytes() == pages[1].read_bytes()


# -- failed writes ------------------------------------------------------------------------------------

def test_info_into_a_full_device_is_one_line(tmp_path):
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "ringseg", "info", "--example", "--json"], cwd=ROOT,
                              stdout=full, stderr=subprocess.PIPE, text=True, timeout=120,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == ["error: stdout: No space left on device"]


def _mount(tmp_path: Path, *options: str) -> Path:
    """A small tmpfs at tmp_path/mnt (skips when mounting is not permitted)."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", ",".join(("size=64k", *options)), "tmpfs", str(mnt)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"mounting a tmpfs is not permitted here: {proc.stderr.strip()}")
    return mnt


def _fill(path: Path) -> None:
    """Write ``path`` until the disk is full."""
    with path.open("wb", buffering=0) as f:
        try:
            while True:
                f.write(b"x" * 1024)
        except OSError:
            pass


@pytest.mark.parametrize("fs", ["full", "read-only"])
def test_a_failed_write_is_one_line_and_leaves_nothing(fs, tmp_path, capsys):
    from ringseg.io import write_recording
    from twin.example import example_trace

    mnt = _mount(tmp_path, *(["ro"] if fs == "read-only" else []))
    try:
        rec = write_recording(example_trace(seconds=4.0)[0], tmp_path / "run.bag")
        if fs == "full":
            _fill(mnt / "filler")
        status = main(["identify", str(rec), "--mode", "unsupervised", "--frames", "none",
                       "--out", str(mnt / "result.json")])
        err = capsys.readouterr().err.strip().splitlines()
        assert status == 2 and len(err) == 1 and err[0].startswith("error: "), err
        assert sorted(p.name for p in mnt.iterdir()) == (["filler"] if fs == "full" else [])
    finally:
        subprocess.run(["umount", str(mnt)], check=False)
