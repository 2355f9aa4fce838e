"""The CSV form of a trace (``ringseg-trace/1``), written and read back exactly.

Layout: a first line ``# ringseg-trace/1``, then a header row, then one row per sample, comma
separated, numbers with 17 significant digits (exact float64 round trip)::

    # ringseg-trace/1
    time,PSM1_yaw,...,PSM1_wrist_yaw,PSM1_jaw,PSM1_x,PSM1_y,PSM1_z,PSM1_qx,PSM1_qy,PSM1_qz,PSM1_qw,PSM1_local_x,...

``time`` in seconds (strictly increasing); per arm, in this order and only for what the arm has:
the 6 joints (``JOINT_NAMES``: rad, insertion m), ``jaw`` (rad), ``x y z qx qy qz qw`` (tool pose in
the base frame, m and quaternion x y z w), ``local_x ... local_qw`` (relative to the RCM). A group
is all or nothing. Labels go to the usual ``.labels.json`` sidecar.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ringseg.core.atomic import write_with
from ringseg.core.errors import InputFileError, TopicError
from ringseg.core.model import ARM_NAMES, JOINT_NAMES, ArmTrace, Provenance, Trace
from ringseg.io.labels import labels_path_for, write_labels
from ringseg.io.validate import check_trace

MAGIC = "# ringseg-trace/1"
GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("joints", JOINT_NAMES), ("jaw", ("jaw",)), ("position", ("x", "y", "z")),
    ("orientation", ("qx", "qy", "qz", "qw")), ("local_position", ("local_x", "local_y", "local_z")),
    ("local_orientation", ("local_qx", "local_qy", "local_qz", "local_qw")))


def csv_columns(trace: Trace) -> tuple[list[str], np.ndarray]:
    """Column names and the (n, k) table of a trace."""
    names, cols = ["time"], [np.asarray(trace.time, float)[:, None]]
    for arm, a in trace.arms.items():
        for field, sub in GROUPS:
            v = getattr(a, field)
            if v is not None:
                names += [f"{arm}_{s}" for s in sub]
                cols.append(np.asarray(v, float).reshape(len(trace.time), -1))
    return names, np.hstack(cols)


def write_csv(trace: Trace, path: str | Path) -> Path:
    """Write ``trace`` in the CSV form (atomically), and its labels sidecar when it has segments."""
    check_trace(trace, str(path))
    names, table = csv_columns(trace)

    def write(tmp: Path) -> None:  # row by row into the file: no copy of the text in memory
        with tmp.open("w", encoding="utf-8") as f:
            f.write(MAGIC + "\n" + ",".join(names) + "\n")
            np.savetxt(f, table, fmt="%.17g", delimiter=",")

    write_with(path, write)
    if trace.segments is not None:
        write_labels(labels_path_for(path), trace.segments)
    return Path(path)


def _split(path: Path, header: list[str]) -> dict[str, dict[str, list[int]]]:
    """arm -> field -> column indices, checking every group is complete and every column known."""
    known = {f"{arm}_{s}": (arm, field) for arm in ARM_NAMES for field, sub in GROUPS for s in sub}
    arms: dict[str, dict[str, list[int]]] = {}
    for j, name in enumerate(header[1:], 1):
        if name not in known:
            raise InputFileError(f"{path}: column {name!r}", "unknown column; expected time, then "
                                                             "PSMn_<joint>, PSMn_jaw, PSMn_x ... PSMn_local_qw")
        arm, field = known[name]
        arms.setdefault(arm, {}).setdefault(field, []).append(j)
    for arm, fields in arms.items():
        for field, sub in GROUPS:
            if field in fields:
                want = [f"{arm}_{s}" for s in sub]
                got = [header[j] for j in fields[field]]
                if got != want:
                    raise InputFileError(f"{path}: columns {', '.join(got)}", f"expected all of {', '.join(want)} "
                                                                              "in this order")
    return arms


#: Rows parsed at once by :func:`read_csv` (a chunk's text is a few MB).
CHUNK_ROWS = 8192


def _count_rows(path: Path) -> int:
    """The number of lines of ``path`` (a last line without a newline counted), read in blocks."""
    n, last = 0, b"\n"
    with path.open("rb") as f:
        while block := f.read(1 << 20):
            n += block.count(b"\n")
            last = block[-1:]
    return n + (last != b"\n")


def _parse_rows(path: Path, lines, n_max: int, width: int, columns: list[tuple[np.ndarray, list[int]]]) -> int:
    """Parse the data ``lines`` chunk by chunk into ``columns`` (destination array, its column
    indices), at most ``n_max`` rows; returns the rows parsed."""
    import itertools

    i = 0
    while chunk := list(itertools.islice(lines, CHUNK_ROWS)):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # a chunk of blank lines holds no rows: skipped
                table = np.loadtxt(chunk, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise InputFileError(path, f"expected {width} numbers per row ({exc})") from None
        if table.size == 0:
            continue
        if table.shape[1] != width:
            raise InputFileError(path, f"expected at least 2 rows of {width} numbers, got rows of {table.shape[1]}")
        k = min(len(table), n_max - i)
        for dest, cols in columns:
            dest[i:i + k] = table[:k, cols[0]] if dest.ndim == 1 else table[:k, cols]
        i += k
    return i


def read_csv(path: str | Path, drop_nonfinite: bool = False) -> Trace:
    """Read a trace written by :func:`write_csv` (labels are attached by ``read_recording``).

    The file is read in chunks of :data:`CHUNK_ROWS` rows into arrays allocated once at their final
    size, so reading takes little more memory than the arrays returned."""
    path = Path(path)
    try:
        n_alloc = max(_count_rows(path) - 2, 0)
        with path.open(encoding="utf-8") as f:
            magic, head = f.readline(), f.readline()
            if magic.strip() != MAGIC or not head:
                raise InputFileError(path, f"expected a first line {MAGIC!r} (the ringseg CSV trace form, docs/io.md)")
            header = [h.strip() for h in head.split(",")]
            if header[0] != "time":
                raise InputFileError(f"{path}: column {header[0]!r}", "expected the first column to be 'time'")
            arms_cols = _split(path, header)
            time_ = np.empty(n_alloc)
            fields = {arm: {f: np.empty(n_alloc) if f == "jaw" else np.empty((n_alloc, len(cols)))
                            for f, cols in fs.items()} for arm, fs in arms_cols.items()}
            columns = [(time_, [0])] + [(fields[arm][f], cols) for arm, fs in arms_cols.items()
                                        for f, cols in fs.items()]
            n = _parse_rows(path, f, n_alloc, len(header), columns)
    except FileNotFoundError:
        raise InputFileError(path, "file not found") from None
    except UnicodeDecodeError:
        raise InputFileError(path, "not a text file (expected the ringseg CSV trace form)") from None
    if n < 2:
        raise InputFileError(path, f"expected at least 2 rows of {len(header)} numbers, got {n}")
    t = time_[:n]
    fields = {arm: {f: v[:n] for f, v in fs.items()} for arm, fs in fields.items()}
    if not np.isfinite(t).all() or not (np.diff(t) > 0).all():
        k = int(np.argmax(~(np.diff(t) > 0))) + 1 if np.isfinite(t).all() else int(np.argmax(~np.isfinite(t)))
        raise TopicError(f"{path}: time", f"expected finite, strictly increasing seconds (row {k + 1} breaks it)")
    bad = np.zeros(n, dtype=bool)
    for fs in fields.values():
        for v in fs.values():
            bad |= ~np.isfinite(v.reshape(n, -1)).all(axis=1)
    warnings = []
    if bad.any():
        if not drop_nonfinite:
            raise TopicError(path, f"{int(bad.sum())} rows with NaN or infinite values, first at t = "
                                   f"{t[np.argmax(bad)]:.3f} s; refused (drop them with --drop-nonfinite)")
        warnings.append(f"{path.name}: {int(bad.sum())} rows with NaN or infinite values dropped")
        t = t[~bad]
        fields = {arm: {f: v[~bad] for f, v in fs.items()} for arm, fs in fields.items()}
    arms = {}
    missing = []
    for arm, kw in fields.items():
        arms[arm] = ArmTrace(arm, joint_names_recorded=JOINT_NAMES if "joints" in kw else (), **kw)
        a = arms[arm]
        missing += [f"{arm}: {w}" for w, ok in (("joints", a.joints is not None), ("jaw", a.has_jaw),
                                                 ("cartesian pose", a.pose_arrays() is not None)) if not ok]
    if not arms:
        raise InputFileError(path, "no arm columns (expected PSMn_... columns after time)")
    missing = [f"{s}: arm absent" for s in ("PSM1", "PSM2") if s not in arms] + missing
    used = {f"{a}/{f}": header[cs[0]] if len(cs) == 1 else f"{header[cs[0]]}..{header[cs[-1]]}"
            for a, fs in arms_cols.items() for f, cs in fs.items()}
    src = Provenance(path=str(path), format="csv", used_topics=used, warnings=tuple(warnings), missing=tuple(missing))
    return Trace(time=t, arms=arms, source=src)
