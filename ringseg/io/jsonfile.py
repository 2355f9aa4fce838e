"""Reading a JSON input file with one clear error naming the file (the reading half of ``ringseg.core.atomic``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ringseg.core.errors import InputFileError, RingsegError


def _text(path: Path, error: type[RingsegError], what: str) -> str:
    """The text of ``path``; ``error(path, ...)`` when it is missing or unreadable."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(path, f"no such {what}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(path, f"cannot read the {what} ({exc})") from None


def read_json(path: str | Path, error: type[RingsegError] = InputFileError, what: str = "file") -> Any:
    """The decoded contents of ``path``; ``error(path, ...)`` when it is missing, unreadable or not JSON.

    ``what`` names the file's role in the message, e.g. ``"scene file"``.
    """
    path = Path(path)
    text = _text(path, error, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(path, f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None


def read_json_or_toml(path: str | Path, error: type[RingsegError] = InputFileError, what: str = "file") -> Any:
    """The decoded contents of a ``.toml`` file (TOML) or any other (JSON, :func:`read_json`);
    ``error(path, ...)`` when it is missing, unreadable or malformed."""
    import tomllib

    path = Path(path)
    if path.suffix.lower() != ".toml":
        return read_json(path, error, what)
    text = _text(path, error, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(path, f"not valid TOML: {exc}") from None
