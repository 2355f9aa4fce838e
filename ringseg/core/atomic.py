"""Atomic output: every file ringseg writes goes to a temporary file beside the target, then is renamed.

A crash or a bad input therefore never leaves a partial output file, and never overwrites a
user's file with half of a new one.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from ringseg.core.errors import OutputError


@contextlib.contextmanager
def atomic_path(target: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; rename it onto ``target`` if the block succeeds.

    The temporary file keeps ``target``'s suffix (or ``suffix``) so that libraries which choose
    a format by extension (PNG, PLY, bag) still work. On any exception the temporary file (or
    folder) is removed and ``target`` is left as it was.
    """
    target = Path(target)
    if target.exists() and not (target.is_file() or target.is_dir()):
        raise OutputError(target, "exists and is not a regular file (a device or pipe); refusing to replace it")
    with write_errors(target):
        target.parent.mkdir(parents=True, exist_ok=True)
        sfx = suffix if suffix is not None else "".join(target.suffixes[-1:])
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".tmp{sfx}", dir=target.parent)
        os.close(fd)
    tmp = Path(tmp_name)
    tmp.unlink()  # writers that refuse to overwrite (rosbags) get a fresh name
    try:
        with write_errors(target):
            yield tmp
            if not tmp.exists():
                raise FileNotFoundError(f"{tmp}: the writer produced no file")
            os.replace(tmp, target)
    except BaseException:
        _remove(tmp)
        raise


@contextlib.contextmanager
def write_errors(target: str | Path) -> Iterator[None]:
    """Turn an :class:`OSError` raised in the block (a full disk, a read-only folder, a missing
    permission) into an :class:`OutputError` naming ``target``: the one place where a failed write
    becomes a one-line error."""
    try:
        yield
    except OSError as exc:
        raise OutputError(target, f"cannot be written: {exc.strerror or exc}") from exc


def _remove(path: Path) -> None:
    with contextlib.suppress(OSError):
        _remove_tree(path)


def _remove_tree(path: Path) -> None:
    if path.is_dir():
        for child in sorted(path.rglob("*"), reverse=True):
            child.rmdir() if child.is_dir() else child.unlink()
        path.rmdir()
    elif path.exists():
        path.unlink()


def write_bytes(target: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``target`` atomically; return ``target`` as a Path."""
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)
    return Path(target)


def write_text(target: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``target`` atomically."""
    return write_bytes(target, text.encode("utf-8"))


def write_json(target: str | Path, obj: Any, indent: int | None = 2) -> Path:
    """Write ``obj`` as JSON (keys in insertion order, NaN refused) to ``target`` atomically."""
    return write_text(target, json.dumps(obj, indent=indent, allow_nan=False) + "\n")


def write_with(target: str | Path, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp_path)`` and rename the result onto ``target`` atomically."""
    with atomic_path(target) as tmp:
        writer(tmp)
    return Path(target)
