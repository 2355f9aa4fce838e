"""Any kinematics table -> :class:`~ringseg.core.model.Trace`, by a column map (``--columns MAP``).

A column map is a small JSON (``.json``) or TOML (``.toml``) object naming, by header name or by
0-based index, the columns of each role (docs/io.md)::

    {"delimiter": ",",                  # optional: tab if the header has one, else comma, else spaces
     "time": "t",                       # optional: a column in seconds ("time_unit": "s" | "ms" | "us" | "ns")
     "rate_hz": 100,                    # without a time column: sample k at k / rate_hz s (or --rate)
     "frame": "rcm",                    # positions relative to the RCM ("rcm") or the arm's base ("base", default)
     "position_unit": "m",              # or "mm"
     "arms": {"PSM2": {"position": ["x", "y", "z"],
                       "rotation_vector": ["rx", "ry", "rz"],   # or "quaternion": [x, y, z, w],
                                                                # or "rotation_matrix": 9 columns, row-major
                       "jaw": "jaw",                            # rad
                       "joints": ["q1", "q2", "q3", "q4", "q5", "q6"]}}}

A table with a header row names its columns; without one (the first row all numbers) columns go by
index. :data:`COMPASS_MAP` is built in: a tab-separated table whose header is the COMPASS/DESK layout
(``PSM1_position_x .. PSM1_orientation_w PSM1_gripper_angle PSM2_...``, metres and unit quaternions,
30 Hz, no time column) is read without a map. Gesture files of ``start_frame end_frame label ...``
lines beside a table (``<stem>.gestures.txt``, or ``gestures/<stem>.txt`` in its folder or the
folder above) are its labels (:func:`read_gestures`), renamed by a label map when one is given.
Every error names the file, and the row (1-based line number) and column at fault.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ringseg.core.errors import InputFileError, LabelsError
from ringseg.core.model import ARM_NAMES, JOINT_NAMES, ArmTrace, Provenance, Segment, Trace
from ringseg.core.rotations import continuous_quaternions
from ringseg.io.jsonfile import read_json, read_json_or_toml

#: Rotation roles and their column counts.
ROTATIONS = {"quaternion": 4, "rotation_vector": 3, "rotation_matrix": 9}
ROLES = {"position": 3, "jaw": 1, "joints": 6, **ROTATIONS}
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
POSITION_UNITS = {"m": 1.0, "mm": 1e-3}

#: The COMPASS/DESK layout: per arm position (m), orientation (x, y, z, w), gripper angle; 30 Hz.
COMPASS_MAP: dict[str, Any] = {
    "delimiter": "\t", "rate_hz": 30.0, "frame": "base",
    "arms": {arm: {"position": [f"{arm}_position_{c}" for c in "xyz"],
                   "quaternion": [f"{arm}_orientation_{c}" for c in "xyzw"],
                   "jaw": f"{arm}_gripper_angle"} for arm in ("PSM1", "PSM2")},
}


def read_column_map(path: str | Path) -> dict[str, Any]:
    """A column map from a ``.json`` or ``.toml`` file; :class:`InputFileError` naming the file."""
    p = Path(path)
    obj = read_json_or_toml(p, InputFileError, "column map")
    if not isinstance(obj, dict) or not isinstance(obj.get("arms"), dict) or not obj["arms"]:
        raise InputFileError(f"{p}: field 'arms'", "expected an object of arms, each an object of roles")
    return obj


def is_compass_header(line: str) -> bool:
    """Whether a table's first line is the COMPASS/DESK header (:data:`COMPASS_MAP`)."""
    names = line.rstrip("\r\n").split("\t")
    want = [c for arm in COMPASS_MAP["arms"].values() for role in ("position", "quaternion", "jaw")
            for c in ([arm[role]] if isinstance(arm[role], str) else arm[role])]
    return names == want


def first_line(path: str | Path) -> str:
    """The first line of a text file ('' when it cannot be read as text)."""
    try:
        with open(path, encoding="utf-8") as f:
            return f.readline()
    except (OSError, UnicodeDecodeError):
        return ""


def _split(line: str, delimiter: str | None) -> list[str]:
    return [c.strip() for c in (line.split(delimiter) if delimiter else line.split())]


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def read_table(path: str | Path, column_map: Mapping[str, Any] | str | Path | None = None,
               rate_hz: float | None = None, label_map: Mapping[str, str] | None = None,
               drop_nonfinite: bool = False) -> Trace:
    """Read the kinematics table at ``path`` by ``column_map`` (a map, or its file; None: the built-in
    COMPASS map when the header is that layout). ``rate_hz`` overrides the map's rate (samples without a
    time column); ``label_map`` renames the labels of a gesture file beside the table."""
    p = Path(path)
    where_map = "--columns"
    if column_map is None:
        if not is_compass_header(first_line(p)):
            raise InputFileError(p, "a table that is not ringseg's CSV trace: give its --columns MAP "
                                    "(docs/io.md, 'Any kinematics table')")
        cmap: Mapping[str, Any] = COMPASS_MAP
        where_map = "the COMPASS/DESK layout"
    elif isinstance(column_map, (str, Path)):
        where_map = str(column_map)
        cmap = read_column_map(column_map)
    else:
        cmap = column_map
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise InputFileError(p, "file not found") from None
    except UnicodeDecodeError:
        raise InputFileError(p, "not a text table") from None
    rows = [(k, ln) for k, ln in enumerate(lines, 1) if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise InputFileError(p, "empty table")
    delim = cmap.get("delimiter")
    if delim is None:
        head = rows[0][1]
        delim = "\t" if "\t" in head else ("," if "," in head else None)
    first = _split(rows[0][1], delim)
    header = None if all(_is_number(c) for c in first) else first
    body = rows[1:] if header is not None else rows
    if len(body) < 2:
        raise InputFileError(p, f"expected at least 2 rows of numbers, got {len(body)}")
    width = len(first)

    def col(spec: Any, what: str) -> int:
        if isinstance(spec, bool) or not isinstance(spec, (int, str)):
            raise InputFileError(f"{where_map}: {what}", f"expected a column name or 0-based index, got {spec!r}")
        if isinstance(spec, int):
            if not 0 <= spec < width:
                raise InputFileError(f"{where_map}: {what}", f"column index {spec} outside the table's 0..{width - 1}")
            return spec
        if header is None or spec not in header:
            raise InputFileError(f"{p}: column {spec!r}", f"not in the table's header ({what} in {where_map})")
        return header.index(spec)

    def name(j: int) -> str:
        return header[j] if header is not None else str(j)

    plan: dict[str, dict[str, list[int]]] = {}
    for arm, roles in cmap["arms"].items():
        if not isinstance(roles, dict):
            raise InputFileError(f"{where_map}: arms.{arm}", "expected an object of roles")
        for role, spec in roles.items():
            if role not in ROLES:
                raise InputFileError(f"{where_map}: arms.{arm}.{role}", f"unknown role; expected {', '.join(ROLES)}")
            specs = spec if isinstance(spec, list) else [spec]
            if len(specs) != ROLES[role]:
                raise InputFileError(f"{where_map}: arms.{arm}.{role}", f"expected {ROLES[role]} column(s), got {len(specs)}")
            plan.setdefault(str(arm), {})[role] = [col(s, f"arms.{arm}.{role}") for s in specs]
        if sum(r in plan.get(str(arm), {}) for r in ROTATIONS) > 1:
            raise InputFileError(f"{where_map}: arms.{arm}", f"give one rotation of {', '.join(ROTATIONS)}")
    time_col = col(cmap["time"], "time") if cmap.get("time") is not None else None
    used = sorted({j for roles in plan.values() for cs in roles.values() for j in cs} | ({time_col} - {None}))
    data = np.empty((len(body), width))
    data[:] = np.nan
    for i, (k, ln) in enumerate(body):
        cells = _split(ln, delim)
        if len(cells) != width:
            raise InputFileError(f"{p}: row {k}", f"expected {width} columns, got {len(cells)}")
        for j in used:
            try:
                data[i, j] = float(cells[j])
            except ValueError:
                raise InputFileError(f"{p}: row {k}, column {name(j)!r}", f"{cells[j]!r} is not a number") from None
    warnings: list[str] = []
    bad = ~np.isfinite(data[:, used]).all(axis=1)
    if bad.any():
        k, j = body[int(np.argmax(bad))][0], used[int(np.argmax(~np.isfinite(data[np.argmax(bad), used])))]
        if not drop_nonfinite:
            raise InputFileError(f"{p}: row {k}, column {name(j)!r}", f"NaN or infinite value ({int(bad.sum())} rows); "
                                 "refused (drop them with --drop-nonfinite)")
        warnings.append(f"{p.name}: {int(bad.sum())} rows with NaN or infinite values dropped")
    keep = ~bad
    rate = rate_hz if rate_hz is not None else cmap.get("rate_hz")
    if time_col is not None:
        unit = cmap.get("time_unit", "s")
        if unit not in TIME_UNITS:
            raise InputFileError(f"{where_map}: time_unit", f"expected one of {', '.join(TIME_UNITS)}, got {unit!r}")
        t = data[:, time_col] * TIME_UNITS[unit]
        step = np.diff(t[keep])
        if not (step > 0).all():
            k = np.asarray([b[0] for b in body])[keep][int(np.argmax(~(step > 0))) + 1]
            raise InputFileError(f"{p}: row {k}, column {name(time_col)!r}", "time does not increase")
        t = t - t[keep][0]
    else:
        if rate is None or not (isinstance(rate, (int, float)) and rate > 0):
            raise InputFileError(p, f"no time column in {where_map}: give the sample rate (--rate HZ or rate_hz)")
        t = np.arange(len(body)) / float(rate)
    unit = cmap.get("position_unit", "m")
    if unit not in POSITION_UNITS:
        raise InputFileError(f"{where_map}: position_unit", f"expected one of {', '.join(POSITION_UNITS)}, got {unit!r}")
    frame = cmap.get("frame", "base")
    if frame not in ("base", "rcm"):
        raise InputFileError(f"{where_map}: frame", f"expected 'base' or 'rcm', got {frame!r}")
    arms: dict[str, ArmTrace] = {}
    missing: list[str] = []
    used_names: dict[str, str] = {}
    for arm, roles in plan.items():
        kw: dict[str, Any] = {}
        v = {r: data[keep][:, cs] for r, cs in roles.items()}
        if "joints" in v:
            kw["joints"] = v["joints"]
        if "jaw" in v:
            kw["jaw"] = v["jaw"][:, 0]
        pos = v["position"] * POSITION_UNITS[unit] if "position" in v else None
        quat = _quaternions(v, roles, p, body, keep, name)
        pk, ok = ("local_position", "local_orientation") if frame == "rcm" else ("position", "orientation")
        if pos is not None:
            kw[pk] = pos
            if quat is None:
                raise InputFileError(f"{where_map}: arms.{arm}", "a position needs its rotation "
                                     f"({', '.join(ROTATIONS)})")
            kw[ok] = quat
        arms[arm] = ArmTrace(arm, joint_names_recorded=JOINT_NAMES if "joints" in kw else (), **kw)
        missing += [f"{arm}: {w}" for w, has in (("joints", "joints" in kw), ("jaw", "jaw" in kw),
                                                 ("cartesian pose", pos is not None)) if not has]
        for r, cs in roles.items():
            used_names[f"{arm}/{r}"] = name(cs[0]) if len(cs) == 1 else f"{name(cs[0])}..{name(cs[-1])}"
    missing = [f"{s}: arm absent" for s in ("PSM1", "PSM2") if s not in arms] + missing
    order = [a for a in ARM_NAMES if a in arms] + [a for a in arms if a not in ARM_NAMES]
    src = Provenance(path=str(p), format="table", used_topics=used_names,
                     rates_hz={"table": float(rate) if time_col is None else round(1.0 / float(np.median(np.diff(t[keep]))), 3)},
                     warnings=tuple(warnings), missing=tuple(missing))
    trace = Trace(time=t[keep].copy(), arms={a: arms[a] for a in order}, source=src)
    gestures = gestures_beside(p)
    if gestures is not None:
        trace = dataclasses.replace(trace, segments=read_gestures(gestures, trace.time, label_map))
    return trace


def _quaternions(v: Mapping[str, np.ndarray], roles: Mapping[str, list[int]], p: Path, body: list,
                 keep: np.ndarray, name) -> np.ndarray | None:
    """(n, 4) sign-continuous quaternions (x, y, z, w) from the arm's rotation columns, or None."""
    for role in ROTATIONS:
        if role not in v:
            continue
        x = v[role]
        if role == "quaternion":
            norm = np.linalg.norm(x, axis=1)
            bad = np.abs(norm - 1.0) > 0.05
            if bad.any():
                i = int(np.argmax(bad))
                k = np.asarray([b[0] for b in body])[keep][i]
                raise InputFileError(f"{p}: row {k}, columns {name(roles[role][0])}..{name(roles[role][-1])}",
                                     f"not a unit quaternion (norm {norm[i]:.3f})")
            q = x / norm[:, None]
        elif role == "rotation_vector":
            q = Rotation.from_rotvec(x).as_quat()
        else:
            R = x.reshape(-1, 3, 3)
            bad = np.abs(np.linalg.det(R) - 1.0) > 0.05
            if bad.any():
                k = np.asarray([b[0] for b in body])[keep][int(np.argmax(bad))]
                raise InputFileError(f"{p}: row {k}, columns {name(roles[role][0])}..{name(roles[role][-1])}",
                                     "not a rotation matrix (determinant not 1)")
            q = Rotation.from_matrix(R).as_quat()
        return continuous_quaternions(q)
    return None


def gestures_beside(table: str | Path) -> Path | None:
    """The gesture file of a table: ``<stem>.gestures.txt`` beside it, or ``gestures/<stem>.txt`` in
    its folder or the folder above; None when there is none."""
    p = Path(table)
    for c in (p.with_name(p.stem + ".gestures.txt"), p.parent / "gestures" / (p.stem + ".txt"),
              p.parent.parent / "gestures" / (p.stem + ".txt")):
        if c.is_file():
            return c
    return None


def read_gestures(path: str | Path, time: np.ndarray, label_map: Mapping[str, str] | None = None) -> tuple[Segment, ...]:
    """Segments from ``start_frame end_frame label ...`` lines (0-based frames of the table's rows,
    ``time`` (n,) s; words after the label are ignored), each label renamed by ``label_map`` when it
    names it (else kept: evaluated as its own class); :class:`LabelsError` naming the line."""
    p = Path(path)
    n = len(time)
    segs = []
    for k, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if len(parts) < 3 or not parts[0].isdigit() or not parts[1].isdigit():
            raise LabelsError(f"{p}: line {k}", f"expected 'start_frame end_frame label', got {line.strip()!r}")
        s, e = int(parts[0]), int(parts[1])
        if not 0 <= s <= e < n:
            raise LabelsError(f"{p}: line {k}", f"frames {s}..{e} outside the table's 0..{n - 1} rows")
        label = parts[2]
        segs.append(Segment(float(time[s]), float(time[e]), "both", (label_map or {}).get(label, label)))
    return tuple(sorted(segs, key=lambda g: g.start))


def read_label_map(path: str | Path) -> dict[str, str]:
    """A label map (JSON object: their label -> ours); :class:`InputFileError` naming the file."""
    obj = read_json(path, InputFileError, "label map")
    if not isinstance(obj, dict) or not all(isinstance(v, str) for v in obj.values()):
        raise InputFileError(path, "expected a JSON object of their label -> our action name")
    return {str(k): v for k, v in obj.items()}
