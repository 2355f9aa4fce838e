"""Prototype mode's sequence prior: the reference's transitions, Viterbi decoding, the option's wiring."""

from __future__ import annotations

import numpy as np
import pytest

from ringseg.core.errors import ParameterError
from ringseg.identify.classify import PrototypeClassifier
from ringseg.identify.distance import Distances
from ringseg.identify.params import IdentifyParams
from ringseg.identify.sequence_prior import reference_log_transitions, sequence_decode


def test_reference_transitions_stay_from_found_over_true_and_laplace_counts():
    # 6 true segments (A B C A B C) found as 9: 3 stays, 6 changes -> stay (3 + 1) / (9 + 2)
    p = np.exp(reference_log_transitions([[0, 1, 2, 0, 1, 2]], 3, found=9))
    stay = 4.0 / 11.0
    assert np.allclose(np.diag(p), stay)
    assert np.allclose(p.sum(axis=1), 1.0)
    # A -> B seen twice, A -> C never: (2 + 1) and (0 + 1) of the change's 1 - stay
    assert p[0, 1] == pytest.approx((1 - stay) * 3 / 4)
    assert p[0, 2] == pytest.approx((1 - stay) * 1 / 4)
    assert p[2, 0] == pytest.approx((1 - stay) * 2 / 3)
    # two timelines count apart: no transition across their junction
    q = np.exp(reference_log_transitions([[0, 1], [2, 0]], 3, found=4))
    assert q[1, 2] == pytest.approx(q[1, 0])
    # an under-segmented reference (found < true) still lets a segment stay
    assert np.exp(reference_log_transitions([[0, 1, 2]], 3, found=2))[0, 0] == pytest.approx(1 / 4)


def test_sequence_decode_follows_the_reference_where_the_emission_is_ambiguous():
    log_trans = reference_log_transitions([[0, 1, 2, 0, 1, 2]], 3, found=6)
    z = np.array([[-1.0, 1.0, 1.0],   # A
                  [1.0, -0.1, -0.2],  # B or C, C slightly nearer
                  [1.0, 1.0, -1.0],   # C
                  [-1.0, 1.0, 1.0],
                  [1.0, -0.1, -0.2],
                  [1.0, 1.0, -1.0]])
    timelines = np.array([0, 0, 0, 1, 1, 1])
    assert sequence_decode(z, log_trans, timelines).tolist() == [0, 1, 2, 0, 1, 2]
    # a uniform prior gives each row's nearest seed
    uniform = np.log(np.full((3, 3), 1 / 3))
    assert sequence_decode(z, uniform, timelines).tolist() == np.argmin(z, axis=1).tolist()
    # a pinned segment (a seed) keeps its action; an excluded (inf) one is never taken
    assert sequence_decode(z, uniform, timelines, {1: 0}).tolist()[1] == 0
    z_inf = z.copy()
    z_inf[2, 2] = np.inf
    assert sequence_decode(z_inf, log_trans, timelines).tolist()[2] != 2


def _line(points: np.ndarray) -> Distances:
    de = np.abs(points[:, None] - points[None])
    return Distances(de, np.zeros_like(de), float(de.max()), 1.0)


def test_prototype_classifier_decodes_with_the_reference_sequence():
    # one timeline: A B C seeds (0, 10, 20), then A, a segment between B and C nearer C, and C
    points = np.array([0.0, 10.0, 20.0, 0.0, 15.6, 20.0])
    dist = _line(points)
    seeds = {"A": 0, "B": 1, "C": 2}
    short = np.zeros(6, dtype=bool)
    timelines = np.zeros(6, dtype=int)
    reference = ([["A", "B", "C"]], 3)
    off = PrototypeClassifier(features="f1").fit(dist, short, seeds, timelines, reference)
    assert off.labels_.tolist() == ["A", "B", "C", "A", "C", "C"]
    on = PrototypeClassifier(features="f1", sequence="viterbi").fit(dist, short, seeds, timelines, reference)
    assert on.labels_.tolist() == ["A", "B", "C", "A", "B", "C"]
    assert on.distance_[4] == pytest.approx(dist.of_kind("kinematic")[4, 1])


def test_sequence_option_wired_through_identify_params():
    assert IdentifyParams().sequence == "off"
    for frames in ("kinematic", "none"):  # no camera: the reference's sequence is the prior
        assert IdentifyParams.for_inputs(kind="jigsaws", frames=frames).sequence == "viterbi"
    for frames in ("twin", "truth", "recorded"):
        assert IdentifyParams.for_inputs(frames=frames).sequence == "off"
    assert IdentifyParams.for_inputs(kind="authors", frames="none").sequence == "off"
    assert IdentifyParams.for_inputs(kind="jigsaws", frames="kinematic", sequence="off").sequence == "off"
    with pytest.raises(ParameterError, match="sequence"):
        IdentifyParams.for_inputs(sequence="sometimes")
