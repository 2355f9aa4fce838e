"""The online identifier fitted on a reference given by path: a labelled recording, a dataset
folder (its first recording) or a ``result.json`` of ``ringseg identify`` (the recordings holding
its seeds, each seed segment labelled with its action), read by
:func:`ringseg.io.reference.read_reference` as ``identify --reference`` reads it."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ringseg.identify.params import IdentifyParams
from ringseg.io.inputs import Inputs
from ringseg.io.reference import Reference, read_reference
from ringseg.online.identifier import OnlineIdentifier


def fit_reference(path: str | Path, params: IdentifyParams,
                  sources: Callable[[Inputs], list] | None = None) -> tuple[OnlineIdentifier, Reference]:
    """``(identifier fitted on the reference at path, the reference)``; ``sources``: the fluent
    sources of the reference's traces from their :class:`Inputs` (None: kinematics only)."""
    ref = read_reference(path)
    inputs = Inputs("recordings", list(ref.traces), list(ref.names), [])
    srcs = sources(inputs) if sources is not None else None
    return OnlineIdentifier(params).fit(ref.traces, srcs), ref
