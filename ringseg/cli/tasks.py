"""``identify``/``evaluate`` on recordings and datasets: each recording one task (:mod:`ringseg.batch`).

The tasks segment (read, fluent source, Algorithm 1, features); the reference's recordings
(``--reference PATH``) are tasks too, before the inputs. Classification runs here, on what the
tasks gave back, in input order: the same segments, so the same result, as one after the other.
"""

from __future__ import annotations

import argparse
import functools
import time
from dataclasses import dataclass, replace
from typing import Any

from ringseg.core.errors import ParameterError

#: Why ``evaluate`` refuses inputs without any true label.
NO_TRUTH = ("evaluation needs true labels (a .labels.json beside each recording, or the dataset's "
            "transcriptions); none were found")


@dataclass
class Identified:
    """What :func:`identify_recordings` gives: the identification (None when every recording
    failed), the reference's recording names, the notes to print, the fluent sources' summaries
    (for ``frames_note``) and the batch of the input recordings (their failures)."""

    identification: Any
    reference_names: list[str]
    notes: list[str]
    sources: list
    batch: Any


def identify_recordings(args: argparse.Namespace, paths: list[str], params: Any, *, labels: bool,
                        need_truth: bool = False) -> Identified:
    """Identify the recordings of PATHs (kind dataset or recordings) as tasks with the command line's
    ``--frames``, ``--scene``, table options, ``--reference``, ``--workers``/``--scheduler``/``--ship``.
    ``labels``: a bad labels sidecar fails its recording; ``need_truth``: :class:`ParameterError` when
    no recording that succeeded has true labels. A reference recording that fails stops the command."""
    from ringseg.batch import (
        Batch,
        Failure,
        Recording,
        raise_failures,
        recordings,
        segment_recordings,
        shipped,
    )
    from ringseg.cli.identify import mode_and_notes, reference_option
    from ringseg.cli.options import read_options
    from ringseg.identify.confirmed_events import dropped_note
    from ringseg.identify.pipeline import identify_segments
    from ringseg.identify.reference import reference_params
    from ringseg.io.reference import read_reference
    from twin.fluent_source import fluent_source

    if args.ship and args.scheduler is None:
        raise ParameterError("--ship", "sends recordings to the workers of a --scheduler; give one")
    scene = None if args.scene is None else str(args.scene)
    recs = recordings(paths, read_options(args), scene=scene, ship=args.ship)
    _, ref_path = reference_option(args.reference)
    ref = read_reference(ref_path) if ref_path is not None else None
    refs = [] if ref is None else [Recording(n, n, scene=scene, trace=t) for t, n in zip(ref.traces, ref.names)]
    refs = [shipped(r) for r in refs] if args.ship else refs
    t0 = time.perf_counter()
    params = _confirmed(params, ref, recs)
    confirming = time.perf_counter() - t0
    done = segment_recordings(refs + recs, params, functools.partial(fluent_source, frames=args.frames),
                                    labels=labels, workers=args.workers, scheduler=args.scheduler)
    at = 0 if ref is not None else params.reference  # the reference execution's recording
    if at < len(done.results) and done.results[at] is not None:  # reading its jaw events: its time
        done.results[at].traces[0].seconds += confirming
    k = len(refs)
    raise_failures(Batch(done.results[:k], [f for f in done.failures if f.index < k]), "references")
    inputs = Batch(done.results[k:], [Failure(f.name, f.error, f.index - k) for f in done.failures
                                            if f.index >= k], done.peak_mb, done.workers)
    ok = [(s, r.name) for s, r in zip(inputs.results, recs) if s is not None]
    sources = [s.source for s, _ in ok]
    tracks = [t for s, _ in ok for t in s.traces]
    if not tracks:
        return Identified(None, [], [], sources, inputs)
    labelled = any(t.truth is not None for t in tracks)
    if need_truth and not labelled:
        raise ParameterError(ok[0][1], NO_TRUTH)
    params, notes = mode_and_notes(args, params, labelled, ((s.source, name) for s, name in ok),
                                   None if ref is None else ref.names)
    if ref is None:
        ident = identify_segments(tracks, params)
    else:
        ref_tracks = [t for s in done.results[:k] for t in s.traces]
        ident = identify_segments(ref_tracks + tracks, reference_params(params, ref.seeds_only))
    notes += [n for n in [dropped_note(ident.params)] if n]
    return Identified(ident, [] if ref is None else ref.names, notes, sources, inputs)


def _confirmed(params: Any, ref: Any, recs: list) -> Any:
    """``params`` with the jaw events' kinds the reference execution confirms
    (:func:`ringseg.identify.confirmed_events.confirm_events`): the first trace of ``ref`` (the
    ``--reference``, read) or else the input recording at ``params.reference``, read here before the
    tasks run (one that cannot be read confirms nothing: its task reports the error)."""
    from ringseg.batch import read_trace
    from ringseg.core.errors import RingsegError
    from ringseg.identify.confirmed_events import confirm_events, confirms
    from ringseg.identify.reference import reference_params

    if ref is not None:
        confirmed = confirm_events(reference_params(params, ref.seeds_only), ref.traces[0] if ref.traces else None)
        return replace(params, segmentation=confirmed.segmentation)
    if not confirms(params) or params.reference >= len(recs):
        return params
    try:
        trace = read_trace(recs[params.reference])
    except RingsegError:
        trace = None
    return confirm_events(params, trace)
