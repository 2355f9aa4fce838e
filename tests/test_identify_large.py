"""Classification without (N, N) matrices (ringseg.identify.blocked) against the full matrices."""

from __future__ import annotations

import numpy as np
import pytest

from ringseg.identify import blocked
from ringseg.identify.blocked import (
    DistanceMatrix,
    OnDemandDistances,
    clara_sample,
    dataset_distances,
    row_sums,
)
from ringseg.identify.classify import (
    PrototypeClassifier,
    UnsupervisedClassifier,
    reference_seeds,
)
from ringseg.identify.distance import compute_distances
from ringseg.identify.features import SegmentFeatures


def _features(n: int, seed: int = 0, groups: int = 0) -> SegmentFeatures:
    """n segments; with ``groups``, in that many well separated groups (``i % groups``) of f1 and Booleans."""
    rng = np.random.default_rng(seed)
    f1 = rng.normal(size=(n, 12)).round(1)  # rounded: repeated values, tied distances
    b = rng.random((n, 28)) < 0.3
    if groups:
        g = np.arange(n) % groups
        f1 = 0.05 * f1 + 10.0 * np.eye(12)[g]
        patterns = rng.random((groups, 28)) < 0.5
        b = patterns[g] ^ (rng.random((n, 28)) < 0.02)
    return SegmentFeatures(f1=f1, f2=b[:, :12], f3=b[:, 12:], duration=rng.uniform(0.5, 5.0, n),
                           acting=np.ones((n, 2), bool))


@pytest.fixture
def small_blocks(monkeypatch):
    monkeypatch.setattr(blocked, "BLOCK_ENTRIES", 97)  # many row blocks, one of them partial


def test_normalisers_by_row_blocks_are_the_full_matrices_maxima(small_blocks):
    feats = _features(150)
    full = compute_distances(feats)
    assert blocked.normalisers(feats.f1, feats.booleans) == (full.e_max, full.h_max)
    lazy = dataset_distances(feats, full_max=0)
    assert isinstance(lazy, OnDemandDistances) and (lazy.e_max, lazy.h_max) == (full.e_max, full.h_max)
    assert isinstance(dataset_distances(feats), type(full)) and not isinstance(dataset_distances(feats), OnDemandDistances)
    one = _features(1)
    assert blocked.normalisers(one.f1, one.booleans) == (1.0, 1.0)  # no pair: the normaliser 1


@pytest.mark.parametrize("kind", ["mixed", "boolean", "kinematic"])
def test_distance_matrix_blocks_are_the_full_matrix_bits(kind):
    feats = _features(60, seed=1)
    full, lazy = compute_distances(feats).of_kind(kind), dataset_distances(feats, full_max=0).of_kind(kind)
    idx, rows = np.array([5, 0, 59, 5]), np.arange(10, 40, 3)
    assert isinstance(lazy, DistanceMatrix) and len(lazy) == 60
    assert np.array_equal(lazy[:, idx], full[:, idx])
    assert np.array_equal(lazy[np.ix_(rows, idx)], full[np.ix_(rows, idx)])
    assert np.array_equal(lazy[rows, 7], full[rows, 7]) and lazy[rows, 7].shape == (len(rows),)
    assert np.array_equal(lazy[3, :], full[3, :])
    assert np.array_equal(row_sums(lazy, rows), row_sums(full, rows))
    with pytest.raises(TypeError):
        lazy[rows, rows]  # paired index arrays: not a block


@pytest.mark.parametrize("features,split_by", [("f1f2f3", "segment"), ("f1f2f3", "seed"), ("f1", "segment")])
def test_prototype_classifier_on_columns_equals_the_full_matrices(features, split_by):
    feats = _features(90, seed=2)
    short = feats.duration < 2.0
    seeds = {"move_ring": 0, "grasp": 3, "move_peg": 10, "release": 11}
    fits = [PrototypeClassifier(k=20, features=features, short_classes=["grasp", "release"], split_by=split_by)
            .fit(d, short, seeds) for d in (compute_distances(feats), dataset_distances(feats, full_max=0))]
    assert fits[0].labels_.tolist() == fits[1].labels_.tolist()
    assert np.array_equal(fits[0].distance_, fits[1].distance_)
    assert {c: r.tolist() for c, r in fits[0].ranking_.items()} == {c: r.tolist() for c, r in fits[1].ranking_.items()}


def test_reference_seeds_medoids_on_columns_equal_the_full_matrices():
    feats = _features(80, seed=3)
    labels = [("a", "b", "c")[i % 3] for i in range(80)]
    execution = [i // 40 for i in range(80)]
    full, lazy = compute_distances(feats), dataset_distances(feats, full_max=0)
    seeds = [reference_seeds(labels, execution, 0, None, lambda c, d=d: d.mixed()) for d in (full, lazy)]
    assert seeds[0] == seeds[1] and set(seeds[0]) == {"a", "b", "c"}


def test_unsupervised_on_columns_with_every_item_sampled_equals_the_full_matrices():
    feats = _features(120, seed=4)
    fits = [UnsupervisedClassifier(distance=distance).fit(d)
            for distance in ("boolean", "mixed")
            for d in (compute_distances(feats), dataset_distances(feats, full_max=0))]
    for full, lazy in (fits[:2], fits[2:]):
        assert full.labels_.tolist() == lazy.labels_.tolist() and np.array_equal(full.distance_, lazy.distance_)
        assert full.medoids_ == lazy.medoids_


def test_clara_sample_is_evenly_spaced_and_whole_when_small():
    assert clara_sample(5, 10).tolist() == [0, 1, 2, 3, 4]
    assert clara_sample(1001, 11).tolist() == list(range(0, 1001, 100))
    s = clara_sample(1000, 7)
    assert s[0] == 0 and s[-1] == 999 and len(s) == 7 and np.ptp(np.diff(s)) <= 1
    assert len(clara_sample(10**6)) == blocked.FULL_MAX


def test_clara_finds_the_true_groups_of_a_clustered_set_deterministically(monkeypatch):
    monkeypatch.setattr(blocked, "FULL_MAX", 40)  # 600 segments, PAM on 40 of them
    feats = _features(600, seed=5, groups=6)
    d = dataset_distances(feats)
    assert isinstance(d, OnDemandDistances)
    for distance in ("boolean", "mixed"):
        a, b = (UnsupervisedClassifier(distance=distance).fit(d) for _ in range(2))
        assert a.labels_.tolist() == b.labels_.tolist() and a.medoids_ == b.medoids_
        truth = np.arange(600) % 6
        pairs = set(zip(a.labels_.tolist(), truth.tolist()))
        assert len(pairs) == 6 and len({g for g, _ in pairs}) == 6  # one group per true group
        assert all(a.labels_[m] == g for g, m in a.medoids_.items())
        assert (a.distance_ >= 0).all() and a.distance_.shape == (600,)


def test_a_long_track_keeps_its_cut_features_not_its_signal_arrays(monkeypatch):
    from ringseg.identify import pipeline
    from ringseg.identify.params import IdentifyParams
    from ringseg.io.result import result_json
    from twin.example import example_trace

    trace, _ = example_trace(seconds=120, rate_hz=100.0, frames_hz=0)
    params = IdentifyParams.for_inputs(kind="recordings", frames="none", mode="unsupervised")
    held = pipeline.identify([trace], [None], params)
    monkeypatch.setattr(pipeline, "HELD_SAMPLES", 1000)  # the 12,000-sample tracks count as long
    long = pipeline.identify([trace], [None], params)
    assert len(held.traces) == len(long.traces) == 2  # one track per arm
    for h, lg in zip(held.traces, long.traces):
        assert h.cuts is None and h.segmentation.d2 is not None
        assert lg.segmentation.filtered is None and lg.segmentation.d2 is None and lg.cuts is not None
        assert len(lg.cuts) == len(lg.segmentation.changepoints) and any(lg.cuts)
    assert result_json(held, "none") == result_json(long, "none")
