"""JIGSAWS (Gao et al., 2014) task folders -> one :class:`~ringseg.core.model.Trace` per trial.

Layout: ``<task>/kinematics/AllGestures/<trial>.txt`` (76 numbers a line, 30 Hz) and
``<task>/transcriptions/<trial>.txt`` (``start end Gk``, 1-based inclusive frame numbers).
Columns 39-57 (1-based) are the left patient-side arm, taken as PSM1; 58-76 the right one, PSM2.
Each block: position (m), rotation matrix (row-major), linear and angular velocity, gripper angle.
Frame k (1-based) is at ``(k - 1) / 30`` s; a gesture over frames s..e becomes the segment
``[(s - 1) / 30, (e - 1) / 30]`` with its gesture id as the action (or the name a label map gives
it, :func:`ringseg.io.table.read_label_map`) and ``arm = "both"``.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ringseg.core.errors import InputFileError, LabelsError
from ringseg.core.model import ArmTrace, Provenance, Segment, Trace
from ringseg.core.rotations import continuous_quaternions, quat_from_matrix
from ringseg.io.validate import check_plausible

RATE_HZ = 30.0
COLUMNS = 76
#: arm -> first 0-based column of its 19-column block.
ARM_BLOCKS = {"PSM1": 38, "PSM2": 57}
SEGMENT_ARM = "both"


def _load_kinematics(path: Path) -> np.ndarray:
    text = path.read_text(encoding="utf-8", errors="replace")
    data = _parse_table(text)
    if data is None:
        data = _parse_lines(path, text)
    if len(data) < 2:
        raise InputFileError(path, f"expected at least 2 kinematic samples, got {len(data)}")
    bad = ~np.isfinite(data).all(axis=1)
    if bad.any():
        raise InputFileError(path, f"{int(bad.sum())} lines with NaN or infinite values, first line {np.argmax(bad) + 1}")
    return data


def _parse_table(text: str) -> np.ndarray | None:
    """The (n, 76) numbers of a well-formed kinematics text by NumPy's reader (the same correctly
    rounded doubles as ``float``), or None when any line is not 76 numbers."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an empty text: "input contained no data"
            data = np.loadtxt(text.splitlines(), dtype=float, comments=None, ndmin=2)
    except ValueError:
        return None
    return data if data.shape[1] == COLUMNS and len(data) >= 2 else None


def _parse_lines(path: Path, text: str) -> np.ndarray:
    """The numbers of a kinematics text line by line, the first malformed line named."""
    rows = []
    for k, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != COLUMNS:
            raise InputFileError(f"{path}: line {k}", f"expected {COLUMNS} numbers, got {len(parts)}")
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            raise InputFileError(f"{path}: line {k}", "expected numbers only") from None
    return np.array(rows).reshape(len(rows), COLUMNS)


def _load_transcription(path: Path, n: int, label_map: Mapping[str, str] | None = None) -> tuple[Segment, ...]:
    segs = []
    for k, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        where = f"{path}: line {k}"
        if len(parts) != 3 or not parts[0].isdigit() or not parts[1].isdigit():
            raise LabelsError(where, f"expected 'start end gesture' with frame numbers, got {line.strip()!r}")
        s, e = int(parts[0]), int(parts[1])
        if not 1 <= s <= e <= n:
            raise LabelsError(where, f"frames {s}..{e} outside the trial's 1..{n} kinematic frames")
        segs.append(Segment((s - 1) / RATE_HZ, (e - 1) / RATE_HZ, SEGMENT_ARM, (label_map or {}).get(parts[2], parts[2])))
    return tuple(sorted(segs, key=lambda g: g.start))


def read_jigsaws_trial(kinematics: str | Path, transcription: str | Path | None = None,
                       label_map: Mapping[str, str] | None = None) -> Trace:
    """One trial: PSM1/PSM2 poses and gripper angles at 30 Hz, segments from the transcription if given
    (each gesture renamed by ``label_map`` when it names it, else kept: evaluated as its own class)."""
    kin = Path(kinematics)
    data = _load_kinematics(kin)
    n = len(data)
    arms = {}
    for arm, c in ARM_BLOCKS.items():
        R = data[:, c + 3:c + 12].reshape(n, 3, 3)
        bad = np.linalg.det(R) <= 0.5
        if bad.any():
            raise InputFileError(f"{kin}: line {int(np.argmax(bad)) + 1}", f"{arm} rotation (columns {c + 4}-{c + 12}) "
                                 f"is not a rotation matrix in {int(bad.sum())} lines (determinant <= 0.5)")
        arms[arm] = ArmTrace(arm, position=data[:, c:c + 3].copy(),
                             orientation=continuous_quaternions(quat_from_matrix(R)), jaw=data[:, c + 18].copy())
    segments = _load_transcription(Path(transcription), n, label_map) if transcription is not None else None
    used = {f"{arm}/{what}": f"columns {c + 1 + a}-{c + 1 + b}" for arm, c in ARM_BLOCKS.items()
            for what, a, b in (("position", 0, 2), ("rotation", 3, 11), ("jaw", 18, 18))}
    source = Provenance(path=str(kin), format="jigsaws", used_topics=used, rates_hz={"kinematics": RATE_HZ},
                        missing=("PSM1: joints", "PSM2: joints"),
                        warnings=() if segments is not None else (f"{kin.name}: no transcription",))
    trace = Trace(time=np.arange(n) / RATE_HZ, arms=arms, segments=segments, source=source)
    check_plausible(trace, str(source.path))
    return trace


def transcription_for(kinematics: str | Path) -> Path | None:
    """The transcription of a trial's kinematics file (``<task>/transcriptions/<trial>.txt``), or None."""
    k = Path(kinematics)
    t = k.parent.parent.parent / "transcriptions" / k.name
    return t if t.is_file() else None


def first_trial(task_folder: str | Path) -> Path:
    """The kinematics file of a JIGSAWS task folder's first trial (by name)."""
    files = sorted((Path(task_folder) / "kinematics" / "AllGestures").glob("*.txt"))
    if not files:
        raise InputFileError(task_folder, "no kinematics/AllGestures/*.txt: not a JIGSAWS task folder")
    return files[0]


def read_jigsaws(task_folder: str | Path, label_map: Mapping[str, str] | None = None) -> list[Trace]:
    """Every trial of a JIGSAWS task folder, sorted by trial name (see the module docstring), its
    gestures renamed by ``label_map``."""
    folder = Path(task_folder)
    kin_dir = folder / "kinematics" / "AllGestures"
    if not folder.is_dir():
        raise InputFileError(folder, "not found (expected a JIGSAWS task folder such as Knot_Tying)")
    files = sorted(kin_dir.glob("*.txt")) if kin_dir.is_dir() else []
    if not files:
        raise InputFileError(folder, "no kinematics/AllGestures/*.txt: not a JIGSAWS task folder")
    transcribed = sorted((folder / "transcriptions").glob("*.txt"))
    lacking = [t for t in transcribed if not (kin_dir / t.name).is_file()]
    if lacking:
        raise InputFileError(kin_dir / lacking[0].name, f"missing, though its transcription {lacking[0]} exists "
                             f"({len(lacking)} trial(s) without kinematics); a trial is never skipped silently")
    out = []
    for f in files:
        tr = folder / "transcriptions" / f.name
        out.append(read_jigsaws_trial(f, tr if tr.exists() else None, label_map))
    return out
