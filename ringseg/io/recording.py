"""``read_recording``: a ROS 1 / ROS 2 / MCAP bag (or a CSV trace) -> :class:`~ringseg.core.model.Trace`.

One pass over the bag reads only the arm topics chosen (see :mod:`ringseg.io.topics`) and indexes the
camera topics. The time base is the header stamps of the first arm's joint topic (its pose topic when
it has none), in seconds since that topic's first stamp; every other topic is paired to it by nearest
header stamp. Samples with no message within ``gap_threshold_s`` on some topic are dropped and said.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ringseg.core.errors import ParameterError, TopicError
from ringseg.core.model import ARM_NAMES, JOINT_NAMES, JOINT_NAMES_LEGACY, ArmTrace, Provenance, Trace
from ringseg.core.rotations import continuous_quaternions
from ringseg.io.bags import detect_format, open_source
from ringseg.io.cameras import CameraIndexer
from ringseg.io.decode import TopicDecoder
from ringseg.io.pairing import clean_order, find_gaps, median_rate_hz, nearest, seconds
from ringseg.io.sidecar import attach_labels
from ringseg.io.topics import CAMERA_TYPES, assign_roles, guess_dvrk_version
from ringseg.io.validate import check_plausible


def read_recording(path: str | Path, *, source: str = "measured", topic_map: Mapping[str, str] | None = None,
                   drop_nonfinite: bool = False, gap_threshold_s: float = 0.1,
                   labels: str | Path | bool | None = None, columns: str | Path | Mapping[str, Any] | None = None,
                   rate_hz: float | None = None, label_map: Mapping[str, str] | None = None) -> Trace:
    """Read a recording into a :class:`Trace`.

    Args:
        path: a ROS 1 ``.bag``, a ROS 2 bag folder (``.db3`` or ``.mcap`` inside), an ``.mcap`` file or
            a ``.csv`` trace (:mod:`ringseg.io.csvtrace`).
        source: ``"measured"`` or ``"setpoint"`` topics.
        topic_map: role -> topic overrides, e.g. ``{"PSM1/joints": "/robot1/js"}``.
        drop_nonfinite: drop samples with NaN/inf values (otherwise they are refused).
        gap_threshold_s: intervals between stamps longer than this (s) are reported as gaps; it is
            also the largest stamp difference accepted when pairing topics.
        labels: None reads the ``<recording>.labels.json`` sidecar when present; a path reads that
            file; False reads none.
        columns, rate_hz, label_map: a kinematics table's column map (or its file), its sample rate
            (Hz) when it has no time column, and the renaming of its gesture labels
            (:mod:`ringseg.io.table`); a table is any text table that is not ringseg's CSV trace
            (``.csv``, ``.tsv``, ``.txt``), or any file given with ``columns``. A JIGSAWS trial
            (a ``.txt`` of 76 numbers a line) is read with its transcription (:mod:`ringseg.io.jigsaws`).
    """
    if not (isinstance(gap_threshold_s, (int, float)) and gap_threshold_s > 0):
        raise ParameterError("gap_threshold_s", f"expected a positive number of seconds, got {gap_threshold_s!r}")
    table = _table_kind(Path(path), columns)
    if table == "jigsaws":
        from ringseg.io.jigsaws import read_jigsaws_trial, transcription_for

        return read_jigsaws_trial(path, transcription_for(path))
    if table == "table":
        from ringseg.io.table import read_table

        trace = read_table(path, columns, rate_hz=rate_hz, label_map=label_map, drop_nonfinite=drop_nonfinite)
        check_plausible(trace, str(path))
        return attach_labels(trace, path, labels) if trace.segments is None else trace
    fmt = detect_format(path)
    if fmt == "csv":
        from ringseg.io.csvtrace import read_csv

        trace = read_csv(path, drop_nonfinite=drop_nonfinite)
    else:
        trace = _read_bag(Path(path), fmt, source, topic_map, drop_nonfinite, gap_threshold_s)
    check_plausible(trace, str(path))
    return attach_labels(trace, path, labels)


def _table_kind(path: Path, columns: object) -> str | None:
    """``"jigsaws"`` (a JIGSAWS trial), ``"table"`` (a kinematics table) or None (a bag or ringseg's CSV)."""
    from ringseg.io.csvtrace import MAGIC
    from ringseg.io.jigsaws import COLUMNS
    from ringseg.io.table import first_line

    if columns is not None:
        return "table"
    if not path.is_file() or path.suffix.lower() not in (".csv", ".tsv", ".txt"):
        return None
    line = first_line(path)
    if path.suffix.lower() == ".txt" and len(line.split()) == COLUMNS:
        return "jigsaws"
    return None if line.strip() == MAGIC else "table"


def _read_bag(path: Path, fmt: str, source: str, topic_map: Mapping[str, str] | None, drop_nonfinite: bool,
              gap_threshold_s: float) -> Trace:
    with open_source(path) as bag:
        counts = bag.topics
        roles = assign_roles(str(path), {t: ty for t, (ty, _) in counts.items()}, source, topic_map)
        used = {t for r in roles.values() for t in r.values()}
        decoders: dict[str, TopicDecoder] = {}
        indexers: dict[str, CameraIndexer] = {}
        kin: dict[int, Callable] = {}
        cam: dict[int, Callable] = {}
        for conn in bag.connections:
            mt = conn.msgtype

            def des(raw: bytes, _mt: str = mt) -> Any:
                return bag.deserialize(raw, _mt)

            if conn.topic in used:
                d = decoders.setdefault(conn.topic, TopicDecoder(conn.topic, mt, bag.typestore, des, bag.ros1))
                kin[conn.id] = d.add
            elif mt in CAMERA_TYPES:
                ix = indexers.setdefault(conn.topic, CameraIndexer(conn.topic, mt, des, bag.ros1))
                cam[conn.id] = ix.add
        blocks = {cid: decoders[c.topic].add_block for c in bag.connections if (cid := c.id) in kin}
        for cid, logtime, raw in bag.messages(set(kin) | set(cam), block_ids=set(kin)):
            add = kin.get(cid)
            if add is None:
                cam[cid](raw, logtime, bag.location)
            elif logtime is None:
                blocks[cid](raw)
            else:
                add(raw)
        for d in decoders.values():
            d.finish()
    return _assemble(path, fmt, counts, roles, decoders, indexers, drop_nonfinite, gap_threshold_s)


def _joint_columns(d: TopicDecoder) -> tuple[np.ndarray, int | None]:
    """Columns of the 6 joints (JOINT_NAMES order) and of a jaw entry, from the recorded names."""
    names = d.names
    if not names:
        if d.width in (6, 7):
            return np.arange(6), (6 if d.width == 7 else None)
        raise TopicError(d.topic, f"JointState without names has {d.width} positions; expected 6 (or 7 with jaw)")
    for spelling in (JOINT_NAMES, JOINT_NAMES_LEGACY):
        if set(spelling) <= set(names):
            jaw = names.index("jaw") if "jaw" in names else None
            return np.array([names.index(n) for n in spelling]), jaw
    raise TopicError(d.topic, f"unknown joint names {list(names)}; expected {list(JOINT_NAMES)} "
                              f"(dVRK >= 2.3) or {list(JOINT_NAMES_LEGACY)} (dVRK <= 2.2)")


def _jaw_column(d: TopicDecoder) -> int:
    if "jaw" in d.names:
        return d.names.index("jaw")
    if d.width == 1:
        return 0
    raise TopicError(d.topic, f"jaw topic with names {list(d.names)}; expected one position named 'jaw'")


def _assemble(path: Path, fmt: str, counts: dict, roles: dict[str, dict[str, str]],
              decoders: dict[str, TopicDecoder], indexers: dict[str, CameraIndexer], drop_nonfinite: bool,
              gap_threshold_s: float) -> Trace:
    warnings: list[str] = []
    stamps: dict[str, np.ndarray] = {}
    values: dict[str, np.ndarray] = {}
    for topic, d in decoders.items():
        order, w = clean_order(topic, d.stamps)
        warnings.extend(w)
        stamps[topic] = d.stamps if len(order) == len(d.stamps) and not w else d.stamps[order]
        values[topic] = d.values if stamps[topic] is d.stamps else d.values[order]
    arm_names = [a for a in ARM_NAMES if a in roles] + sorted(a for a in roles if a not in ARM_NAMES)
    first = roles[arm_names[0]]
    base_topic = next(first[r] for r in ("joints", "cp", "local_cp") if r in first)
    base = stamps[base_topic]
    if len(base) < 2:
        raise TopicError(base_topic, f"only {len(base)} message(s); a trace needs at least 2 samples")
    origin = int(base[0])
    tol = int(round(gap_threshold_s * 1e9))
    keep = np.ones(len(base), bool)
    index: dict[str, np.ndarray] = {}
    max_off = 0
    for topic in stamps:
        if topic == base_topic:
            index[topic] = None  # identity
            continue
        idx, off = nearest(base, stamps[topic])
        far = off > tol
        if far.any():
            warnings.append(f"{topic}: {int(far.sum())} samples of {base_topic} have no message within "
                            f"{gap_threshold_s} s, dropped")
        keep &= ~far
        index[topic] = idx
        max_off = max(max_off, int(off[~far].max()) if (~far).any() else 0)
    for topic, vals in values.items():
        bad = ~np.isfinite(vals).all(axis=1)
        if bad.any():
            t_first = (stamps[topic][np.argmax(bad)] - origin) / 1e9
            if not drop_nonfinite:
                raise TopicError(topic, f"{int(bad.sum())} messages with NaN or infinite values, first at "
                                        f"t = {t_first:.3f} s; refused (drop them with --drop-nonfinite)")
            warnings.append(f"{topic}: {int(bad.sum())} messages with NaN or infinite values dropped "
                            f"(first at t = {t_first:.3f} s)")
            keep &= ~(bad if index[topic] is None else bad[index[topic]])
    if keep.sum() < 2:
        raise TopicError(base_topic, f"fewer than 2 samples left after pairing topics within {gap_threshold_s} s")
    rows = np.flatnonzero(keep)

    def column(topic: str, cols: list[int] | np.ndarray | None = None) -> np.ndarray:
        """The topic's values on the kept rows of the time base (paired by nearest stamp)."""
        idx = index[topic]
        sel = rows if idx is None else idx[rows]
        return values[topic][sel] if cols is None else values[topic][sel[:, None], np.asarray(cols)[None, :]]

    arms: dict[str, ArmTrace] = {}
    missing: list[str] = []
    names_seen: list[tuple[str, ...]] = []
    used_topics: dict[str, str] = {}
    for arm in arm_names:
        r = roles[arm]
        for role, topic in r.items():
            used_topics[f"{arm}/{role}"] = topic
        joints = jaw = pos = ori = lpos = lori = None
        recorded: tuple[str, ...] = ()
        if "joints" in r:
            d = decoders[r["joints"]]
            cols, jaw_col = _joint_columns(d)
            joints = column(r["joints"], cols)
            recorded = tuple(d.names[c] for c in cols) if d.names else ()
            names_seen.append(d.names)
            if "jaw" not in r and jaw_col is not None:
                jaw = column(r["joints"], [jaw_col])[:, 0]
        if "jaw" in r:
            jaw = column(r["jaw"], [_jaw_column(decoders[r["jaw"]])])[:, 0]
        if "cp" in r:
            pos, ori = column(r["cp"], [0, 1, 2]), continuous_quaternions(column(r["cp"], [3, 4, 5, 6]))
        if "local_cp" in r:
            lpos = column(r["local_cp"], [0, 1, 2])
            lori = continuous_quaternions(column(r["local_cp"], [3, 4, 5, 6]))
        for topic in r.values():  # free each topic's decoded values once its arm is built (peak memory)
            values.pop(topic, None)
            decoders[topic].values = None
        arms[arm] = ArmTrace(arm, joints=joints, jaw=jaw, position=pos, orientation=ori, local_position=lpos,
                             local_orientation=lori, joint_names_recorded=recorded)
        missing.extend(f"{arm}: {what}" for what, ok in (("joints", joints is not None), ("jaw", jaw is not None),
                       ("cartesian pose", pos is not None or lpos is not None)) if not ok)
    for slot in ("PSM1", "PSM2"):
        if slot not in arms:
            missing.insert(0, f"{slot}: arm absent")
    gaps = [g for topic in stamps for g in find_gaps(topic, stamps[topic], tol, origin)]
    rates = {topic: round(median_rate_hz(s), 3) for topic, s in stamps.items()}
    cameras = []
    for topic, ix in indexers.items():
        stream = ix.stream(path, origin, warnings)
        if stream is not None:
            cameras.append(stream)
            rates[topic] = round(median_rate_hz(np.round(stream.times * 1e9).astype(np.int64)), 3)
    source = Provenance(path=str(path), format=fmt, topics=counts, used_topics=used_topics,
                        dvrk_version=guess_dvrk_version(roles, names_seen), rates_hz=rates,
                        pairing_tolerance_s=gap_threshold_s, pairing_max_offset_s=max_off / 1e9,
                        gaps=tuple(gaps), warnings=tuple(warnings), missing=tuple(missing))
    time = seconds(base[rows], origin)
    return Trace(time=time, arms=arms, cameras=tuple(sorted(cameras, key=lambda s: s.topic)), source=source)
