"""Merging similar adjacent segments and the ruptures peer, on synthetic traces with known segments."""

import numpy as np
import pytest

from ringseg.identify.merge import merge_similar
from ringseg.identify.peer import noise_sigma, ruptures_changepoints
from ringseg.identify.segmentation import SegmentationParams
from ringseg.core.errors import ParameterError

RATE = 30.0


def steps(levels: list[float], seconds: float = 4.0, noise: float = 0.01, seed: int = 0):
    """A 2-feature trace of constant levels, ``seconds`` each, with white noise."""
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE)
    x = np.repeat(np.asarray(levels, float), n)
    values = np.c_[x, -x] + rng.normal(0, noise, (len(x), 2))
    return np.arange(len(x)) / RATE, values


def test_cuts_inside_a_level_merge_and_cuts_between_levels_stay():
    t, v = steps([0.0, 1.0, 0.0, 1.0])
    true_cuts = [4.0, 8.0, 12.0]
    extra = [1.5, 2.5, 6.0, 10.0, 14.0]
    kept = merge_similar(t, v, np.sort(true_cuts + extra))
    assert kept.tolist() == true_cuts


def test_a_cut_held_by_its_fluents_is_never_merged():
    t, v = steps([0.0, 1.0])
    cps = np.array([2.0, 4.0, 6.0])
    assert merge_similar(t, v, cps, keep=np.array([True, False, False])).tolist() == [2.0, 4.0]


def test_the_noise_estimate_is_the_white_noise_sigma():
    rng = np.random.default_rng(1)
    x = rng.normal(0, 0.5, (20000, 2)) + np.linspace(0, 1, 20000)[:, None]
    assert np.allclose(noise_sigma(x), 0.5, rtol=0.03)


def test_ruptures_finds_the_known_number_of_segments():
    pytest.importorskip("ruptures")
    t, v = steps([0.0, 1.0, 0.0, 1.0, 0.5], noise=0.02)
    cps = ruptures_changepoints(t, v, v, np.array([True, True]), 1.0)
    assert len(cps) == 4 and np.allclose(cps, [4.0, 8.0, 12.0, 16.0], atol=0.1)


def test_unknown_segmenter_and_merge_are_refused():
    with pytest.raises(ParameterError):
        SegmentationParams(segmenter="hmm").check()
    with pytest.raises(ParameterError):
        SegmentationParams(merge="always").check()
