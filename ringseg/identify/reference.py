"""Identification of recordings with seeds from a labelled reference, and the choice of mode.

A reference's traces (:class:`ringseg.io.reference.Reference`) go before the recordings: they are
segmented and classified with them, on one distance matrix (as ``evaluate`` does on a dataset whose
first execution is the reference), and the first reference trace is the reference execution, the
only one whose labels pick the seeds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

from ringseg.core.model import Trace
from ringseg.identify.params import IdentifyParams
from ringseg.identify.pipeline import Identification, identify
from ringseg.identify.segmentation import FluentSource

#: What identify says when it runs unsupervised because nothing is labelled.
NO_LABELS_NOTE = ("no labels and no --reference: identifying without labels (mode unsupervised); "
                  "give --reference PATH (a labelled recording, a dataset folder or a result.json) for prototype seeds")


def choose_mode(params: IdentifyParams, mode_given: bool, labelled: bool,
                has_reference: bool) -> tuple[IdentifyParams, str | None]:
    """``params`` with the mode that can run, and a one-line note when it differs from the one given: prototype mode
    not asked for explicitly (``mode_given`` False), no reference and no input ``labelled`` -> unsupervised."""
    if mode_given or has_reference or params.mode != "prototype" or labelled:
        return params, None
    return replace(params, mode="unsupervised"), NO_LABELS_NOTE


def reference_params(params: IdentifyParams, seeds_only: bool = False) -> IdentifyParams:
    """``params`` for recordings classified after a labelled reference: prototype mode, the first
    execution (the reference's) giving the seeds; without the sequence prior when only the seeds are
    labelled (``seeds_only``: their order is not the reference's action sequence, nor are their
    boundaries the actions', so every jaw event cuts: ``jaw_events="all"``)."""
    return replace(params, mode="prototype", reference=0, sequence="off" if seeds_only else params.sequence,
                   jaw_events="all" if seeds_only else params.jaw_events)


def identify_with_reference(reference: Sequence[Trace], reference_sources: Sequence[FluentSource | None],
                            reference_names: Sequence[str], traces: Sequence[Trace],
                            sources: Sequence[FluentSource | None], names: Sequence[str],
                            params: IdentifyParams, on_trace: Callable[[int], None] | None = None,
                            seeds_only: bool = False) -> Identification:
    """Identify ``traces`` (one fluent source each) in prototype mode with seeds from ``reference``
    (labelled traces, the first the reference execution), all classified together. The result's
    traces are the reference's first, then ``traces``; ``seeds_only`` as :func:`reference_params`."""
    return identify(list(reference) + list(traces), list(reference_sources) + list(sources),
                    reference_params(params, seeds_only),
                    list(reference_names) + list(names), on_trace=on_trace)
