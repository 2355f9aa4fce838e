"""Prototype mode's sequence prior: the reference execution's action sequence, decoded by Viterbi.

Prototype mode reads the labels of one reference execution (its seeds). The order of those labels
is knowledge of the same kind: which action follows which. :func:`reference_log_transitions` turns
it into a Markov chain over the found segments of a timeline:

- a found segment stays in its predecessor's action with the probability the reference execution
  itself gives: of its ``found`` segments, ``found - true`` continue an action (the segmentation
  over-cuts) and ``true`` start one, each count + 1 (Laplace), ``stay = (s + 1) / (s + c + 2)``;
- otherwise it moves to another action in proportion to the reference's true transition counts
  between different actions + 1 (every transition possible).

:func:`sequence_decode` takes as emission cost of each segment under each action the
nearest-seed rule's own score, the seed's z-scored distance (:func:`ringseg.identify.classify._zscored`),
at one nat per standard deviation: the negative log-likelihood of an exponential density whose scale
is the spread of the distances, the one scale the distances give without more labels. Under a uniform
prior the decoding is exactly the nearest seed; the prior alone changes a label. Each timeline is
decoded by :func:`ringseg.identify.viterbi.viterbi`; a seed keeps its own action.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ringseg.identify.viterbi import pair_counts, viterbi

#: Prototype mode's prior on the sequence of actions: the reference execution's, or none.
SEQUENCE_PRIORS: tuple[str, ...] = ("viterbi", "off")
#: The emission cost (nats) of an action a segment is not compared with: a z-score of N segments is
#: at most sqrt(N), so no path takes it while another exists.
EXCLUDED: float = 1e6


def reference_log_transitions(reference: Sequence[Sequence[int]], k: int, found: int) -> np.ndarray:
    """(k, k) log transition probabilities between the actions of consecutive found segments.

    ``reference``: the reference execution's true action sequence on each of its timelines (action
    indices 0..k-1, in time order); ``found``: its number of found segments (all timelines)."""
    seqs = [np.asarray(s, dtype=int) for s in reference if len(s)]
    states = np.concatenate(seqs) if seqs else np.zeros(0, dtype=int)
    timeline = np.repeat(np.arange(len(seqs)), [len(s) for s in seqs]) if seqs else np.zeros(0, dtype=int)
    counts = pair_counts(states, timeline, k) + 1.0
    np.fill_diagonal(counts, 0.0)
    true = len(states)
    stays = max(found - true, 0)
    stay = (stays + 1.0) / (stays + min(true, found) + 2.0)
    if k == 1:
        return np.zeros((1, 1))
    trans = (1.0 - stay) * counts / counts.sum(axis=1, keepdims=True) + stay * np.eye(k)
    return np.log(trans)


def sequence_decode(zscores: np.ndarray, log_trans: np.ndarray, timelines: Sequence[int],
                    pinned: Mapping[int, int] | None = None) -> np.ndarray:
    """(N,) the action index of each segment: Viterbi on every timeline at once.

    ``zscores``: (N, k) each segment's z-scored distance to each action's seed (the emission cost,
    nats; inf: a seed it is not compared with); ``log_trans``: (k, k) from
    :func:`reference_log_transitions`; ``timelines``: (N,) which timeline each segment is on (one
    timeline's segments consecutive, in time order); ``pinned``: segment -> the action it keeps
    (the seeds)."""
    cost = np.array(zscores, dtype=float)
    cost[~np.isfinite(cost)] = EXCLUDED
    for i, a in (pinned or {}).items():
        cost[i] = EXCLUDED
        cost[i, a] = 0.0
    return viterbi(cost, log_trans, np.asarray(timelines))
