"""The output policy every command follows: what it may write, and how a folder is written whole.

- An output never replaces one of the command's inputs, whatever path spells it (``run.bag``,
  ``./run.bag``, a link to it), nor anything that is not a regular file (a device, a pipe, a
  folder where a file is asked for).
- An existing output is replaced only with ``overwrite``.
- Its parent must be a writable folder (created when missing).
- A folder of outputs is built under a temporary name beside it and renamed into place when
  complete (:func:`staged_folder`): an error or an interrupt leaves nothing behind, and of two
  runs started together into one new folder, the second is refused.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from ringseg.core.atomic import write_errors
from ringseg.core.errors import OutputError


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _check_parent(path: Path, option: str) -> None:
    parent = path.parent
    for p in (parent, *parent.parents):
        if p.exists():
            if not p.is_dir():
                raise OutputError(option, f"{path}: {p} is a file, not a folder")
            if not os.access(p, os.W_OK | os.X_OK):
                raise OutputError(option, f"{path}: the folder {p} is not writable")
            return


def _check_inputs(path: Path, inputs: Iterable[str | Path], option: str) -> None:
    for given in inputs:
        src = Path(given)
        if _same_file(path, src):
            raise OutputError(option, f"{path} is the input {src}: refusing to overwrite it")
        if src.is_dir() and path.exists() and path.resolve().is_relative_to(src.resolve()):
            raise OutputError(option, f"{path} lies inside the input {src}: refusing to write there")


def check_output_file(target: str | Path, *, inputs: Iterable[str | Path] = (), overwrite: bool = False,
                      option: str = "--out") -> Path:
    """``target`` as a Path, after checking that it may be written (see the module's rules).

    Raises:
        OutputError: it is an input, not a regular file, exists without ``overwrite``, or its
            parent is a file or not writable.
    """
    path = Path(target)
    _check_inputs(path, inputs, option)
    if path.exists() or path.is_symlink():
        mode = os.stat(path).st_mode if path.exists() else 0
        if stat.S_ISDIR(mode):
            raise OutputError(option, f"{path} is a folder; expected a file name")
        if not stat.S_ISREG(mode):
            raise OutputError(option, f"{path} exists and is not a regular file (a device, pipe or broken link); "
                              "refusing to replace it")
        if not overwrite:
            raise OutputError(option, f"{path} exists; choose another name or pass --overwrite")
    _check_parent(path, option)
    return path


def check_output_folder(target: str | Path, *, inputs: Iterable[str | Path] = (), overwrite: bool = False,
                        option: str = "--out") -> Path:
    """``target`` as a Path, after checking that a folder of outputs may be made there: new, empty,
    or (with ``overwrite``) one that :func:`staged_folder` may replace."""
    path = Path(target)
    _check_inputs(path, inputs, option)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise OutputError(option, f"{path} exists and is not a folder")
        if any(path.iterdir()) and not overwrite:
            raise OutputError(option, f"{path} exists and is not empty; choose a new folder or pass --overwrite")
    _check_parent(path, option)
    return path


@contextlib.contextmanager
def staged_folder(target: str | Path, *, overwrite: bool = False, last: Iterable[str] = (),
                  option: str = "--out") -> Iterator[Path]:
    """Yield a new temporary folder beside ``target``; when the block succeeds, its content becomes
    ``target``'s.

    ``target`` absent or empty: the folder is renamed onto it (atomic: a concurrent run that
    claimed ``target`` first makes this rename fail, and this run is refused). ``target`` not
    empty (only with ``overwrite``): each entry is moved in, replacing the entry of that name and
    leaving every other file of ``target`` alone; the names in ``last`` (an index such as
    ``manifest.json``) move last. On any exception (Ctrl-C and SIGTERM included) the temporary
    folder is removed and ``target`` is left as it was.
    """
    path = check_output_folder(target, overwrite=overwrite, option=option)
    with write_errors(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        with write_errors(path):
            yield tmp
        if path.is_dir() and any(path.iterdir()):
            if not overwrite:
                raise OutputError(option, f"{path} was filled by another run meanwhile; nothing written")
            with write_errors(path):
                _move_entries(tmp, path, tuple(last))
        else:
            try:
                os.rename(tmp, path)  # onto an absent or empty folder; fails if another run filled it
            except OSError as exc:
                raise OutputError(option, f"{path} was claimed by another run meanwhile ({exc.strerror}); "
                                  "nothing written") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@contextlib.contextmanager
def staged_files(folder: str | Path, *, last: Iterable[str] = ()) -> Iterator[Path]:
    """Yield a new temporary folder inside ``folder`` for files that belong together (a recording
    and its sidecars); when the block succeeds, each entry moves into ``folder``, replacing the
    entry of that name (the names in ``last`` move last). Their names are checked beforehand with
    :func:`check_output_file`. On any exception nothing of them is left in ``folder``."""
    path = Path(folder)
    with write_errors(path):
        path.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".ringseg.", suffix=".tmp", dir=path))
    try:
        with write_errors(path):
            yield tmp
            _move_entries(tmp, path, tuple(last))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _move_entries(src: Path, dst: Path, last: tuple[str, ...]) -> None:
    names = sorted(p.name for p in src.iterdir())
    for name in [n for n in names if n not in last] + [n for n in last if n in names]:
        old = dst / name
        if old.is_dir() and not old.is_symlink():
            shutil.rmtree(old)
        os.replace(src / name, old)
