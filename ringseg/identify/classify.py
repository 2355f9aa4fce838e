"""Action classification on a precomputed :class:`ringseg.identify.distance.Distances` (scikit-learn style).

Two estimators, both with ``fit(distances, ...)`` and learned attributes ending in ``_``:

- :class:`PrototypeClassifier` — the authors' reading of the paper's "k-NN": one seed segment per
  action from a reference execution (:func:`reference_seeds`: its medoid or its first occurrence
  there; **the reference execution's labels are the only ones used**);
  every segment goes to its nearest seed; each class's retrieved list is its members sorted by
  distance to the seed, at most ``k`` long (k = occurrences of the most frequent action).
- :class:`UnsupervisedClassifier` — no labels at all: k-medoids (:func:`pam`) of all segments on
  the [f2, f3] or the mixed distance; each group's prototype is its medoid. The six [f2, f3] groups
  of ring transfer are then relabelled with the task's grammar as a prior on their sequence
  (:mod:`ringseg.identify.grammar`). Groups get names only at evaluation (:func:`match_clusters`,
  the best one-to-one matching to the true actions).

Short segments are compared on [f2, f3] only, long ones on [f1, f2, f3] (the paper's best
setting); which segments are short is decided from their durations without labels
(:func:`split_short`). ``features="f1"`` gives the Despinoy-style baseline: f1 alone, no split.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from ringseg.core.errors import ParameterError
from ringseg.core.model import ACTIONS, SHORT_ACTIONS
from ringseg.identify.blocked import clara_sample, row_sums
from ringseg.identify.distance import Distances
from ringseg.identify.grammar import grammar_decode
from ringseg.identify.sequence_prior import reference_log_transitions, sequence_decode


def split_short(durations: np.ndarray, method: str | float = "otsu", still: np.ndarray | None = None) -> np.ndarray:
    """(N,) Booleans: which segments are short, decided without labels.

    ``durations`` may be any positive size measure (s, or m of travel). ``"otsu"``: the threshold on its log that maximises the between-group variance (two
    groups, as the paper's gripper/extract vs move actions); a number: a fixed threshold in s;
    ``"none"``: no segment is short. NaN durations count as long. ``still``: (N,) segments in which
    no arm moves (f3 all False); they are short too (a move moves something), except with "none".
    """
    d = np.asarray(durations, dtype=float)
    if method == "none":
        return np.zeros(len(d), dtype=bool)
    if not isinstance(method, str):
        short = np.nan_to_num(d, nan=np.inf) < float(method)
    elif method == "otsu":
        short = np.nan_to_num(d, nan=np.inf) < otsu_threshold(d)
    else:
        raise ParameterError("split", f"expected 'otsu', 'none' or a threshold in s, got {method!r}")
    return short | (np.asarray(still, dtype=bool) if still is not None else False)


def otsu_threshold(durations: np.ndarray) -> float:
    """The duration (s) splitting ``durations`` into two groups of maximal between-group variance
    of log-duration (the geometric midpoint of the best gap); inf when fewer than 2 distinct values."""
    d = np.sort(np.asarray(durations, dtype=float)[np.isfinite(durations)])
    d = d[d > 0]
    if len(np.unique(d)) < 2:
        return float("inf")
    x = np.log(d)
    best, thr = -1.0, float("inf")
    for i in range(1, len(x)):
        if x[i] == x[i - 1]:
            continue
        a, b = x[:i], x[i:]
        score = len(a) * len(b) * (a.mean() - b.mean()) ** 2
        if score > best:
            best, thr = score, float(np.exp((x[i - 1] + x[i]) / 2))
    return thr


def _kinds(features: str) -> tuple[str, str]:
    """The distances of (long, short) segments for ``features``."""
    if features == "f1":
        return "kinematic", "kinematic"
    if features == "f1f2f3":
        return "mixed", "boolean"
    raise ParameterError("features", f"expected 'f1f2f3' or 'f1', got {features!r}")


def _zscored(D: np.ndarray) -> np.ndarray:
    """(N, S) distances of N segments to S seeds, each column minus its mean over its standard
    deviation (inf entries, a seed of the other kind, left out and kept inf)."""
    if len(D) < 2:
        return D
    ok = np.isfinite(D)
    count = np.maximum(ok.sum(axis=0), 1)
    mean = np.where(ok, D, 0.0).sum(axis=0) / count
    sd = np.sqrt(np.where(ok, (D - mean) ** 2, 0.0).sum(axis=0) / count)
    return (D - mean) / np.where(sd > 0, sd, 1.0)


def _rankings(labels: np.ndarray, dist: np.ndarray, k: int | None) -> dict:
    """class -> its members' indices sorted by distance to the prototype, at most ``k``."""
    out: dict = {}
    for c in dict.fromkeys(labels.tolist()):
        idx = np.flatnonzero(labels == c)
        idx = idx[np.argsort(dist[idx], kind="stable")]
        out[c] = idx[:k] if k else idx
    return out


class PrototypeClassifier:
    """Nearest-seed classification (the authors' reading of the paper's k-NN).

    Each seed's distances to all N segments are standardised (minus their mean, over their standard
    deviation) before the nearest seed is taken, so a segment joins the seed it is most unusually
    close to: seeds compared on different distances (the [f2, f3] distance of a short seed is never
    larger than the mixed distance of a long one) and a seed close to everything stay comparable.
    ``distance_`` is the raw distance to the chosen seed.

    Args:
        k: retrieved list length per class (None: all members); the paper's k is the number of
            occurrences of the most frequent action.
        features: ``"f1f2f3"`` (ours: mixed for long, [f2, f3] for short) or ``"f1"`` (baseline).
        short_classes: classes whose seeds are compared on the short distance.
        split_by: ``"segment"``: a short segment (``short`` in :meth:`fit`) is compared with the
            short classes' seeds on [f2, f3], a long one with the long classes' seeds on the mixed
            distance; ``"seed"``: every segment is compared with every seed, on [f2, f3] for the
            seeds of short classes and on the mixed distance for the others (no segment split).
        sequence: ``"viterbi"``: the labels are decoded on each timeline with the reference
            execution's action sequence as a prior (:mod:`ringseg.identify.sequence_prior`), when
            :meth:`fit` is given the timelines and that sequence; ``"off"``: each segment's nearest seed.
    """

    def __init__(self, k: int | None = None, features: str = "f1f2f3",
                 short_classes: Sequence[str] = tuple(sorted(SHORT_ACTIONS)), split_by: str = "segment",
                 sequence: str = "off"):
        self.sequence = sequence
        self.split_by = split_by
        self.k = k
        self.features = features
        self.short_classes = short_classes

    def fit(self, distances: Distances, short: np.ndarray, seeds: Mapping[str, int],
            timelines: Sequence[int] | None = None,
            reference: tuple[Sequence[Sequence[str]], int] | None = None) -> "PrototypeClassifier":
        """Assign each of the N segments to its nearest seed (``seeds``: class -> segment index).

        The sequence prior needs ``timelines``, (N,) the timeline each segment is on (one timeline's
        segments consecutive, in time order), and ``reference``: (the reference execution's true
        class sequence on each of its timelines, its number of found segments)."""
        n = len(distances.euclidean)
        if not seeds:
            raise ParameterError("seeds", "prototype mode needs at least one seed segment")
        bad = [c for c, i in seeds.items() if not 0 <= i < n]
        if bad:
            raise ParameterError("seeds", f"seed index out of range for {', '.join(map(str, bad))}")
        long_kind, short_kind = _kinds(self.features)
        short = np.asarray(short, dtype=bool) if self.features != "f1" else np.zeros(n, dtype=bool)
        classes = list(seeds)
        seed_idx = np.array([seeds[c] for c in classes])
        is_short_class = np.array([c in set(self.short_classes) for c in classes])
        d_long, d_short = distances.of_kind(long_kind), distances.of_kind(short_kind)
        if self.features == "f1":
            D = d_long[:, seed_idx]
        elif self.split_by == "seed":
            D = np.where(is_short_class[None, :], d_short[:, seed_idx], d_long[:, seed_idx])  # (n, seeds)
        else:
            D = np.where(short[:, None], d_short[:, seed_idx], d_long[:, seed_idx])
            allowed = is_short_class[None, :] == short[:, None]
            allowed |= ~allowed.any(axis=1, keepdims=True)  # no seed of the segment's kind: all seeds
            D = np.where(allowed, D, np.inf)
        Z = _zscored(D)
        j = np.argmin(Z, axis=1)
        if self.sequence == "viterbi" and timelines is not None and reference is not None:
            index = {c: i for i, c in enumerate(classes)}
            log_trans = reference_log_transitions([[index[a] for a in s if a in index] for s in reference[0]],
                                                  len(classes), reference[1])
            j = sequence_decode(Z, log_trans, timelines, {int(i): a for a, i in enumerate(seed_idx)})
        j[seed_idx] = np.arange(len(classes))  # a seed is labelled: it keeps its own class
        labels = np.array([classes[x] for x in j], dtype=object)
        dist = D[np.arange(n), j]
        dist[seed_idx] = 0.0
        self.classes_ = classes
        self.prototypes_ = dict(seeds)
        self.labels_ = labels
        self.distance_ = dist
        self.short_ = short
        self.ranking_ = _rankings(labels, dist, self.k)
        return self


def pam(D: np.ndarray, k: int, max_swaps: int = 200) -> np.ndarray:
    """k-medoids of N items by PAM (Kaufman and Rousseeuw): the k medoid indices, (k,) ints.

    ``D``: (N, N) precomputed distances. BUILD takes the item with the smallest sum of distances,
    then, k - 1 times, the item that lowers the total distance to the nearest medoid the most;
    SWAP then replaces, while it lowers the total, the one medoid by the one non-medoid that
    lowers it the most. Deterministic (ties: the lowest index); a local optimum of the k-medoids
    objective (sum over items of the distance to their nearest medoid).
    """
    D = np.asarray(D, dtype=float)
    n = len(D)
    if not 1 <= k <= n:
        raise ParameterError("n_clusters", f"expected 1 <= k <= {n} items, got {k}")
    medoids = [int(np.argmin(D.sum(axis=1)))]
    nearest = D[:, medoids[0]].copy()
    while len(medoids) < k:
        gain = nearest[:, None] - D  # one (N, N) temporary, clipped in place
        gain = np.maximum(gain, 0.0, out=gain).sum(axis=0)
        gain[medoids] = -1.0
        c = int(np.argmax(gain))
        medoids.append(c)
        nearest = np.minimum(nearest, D[:, c])
    cost = float(nearest.sum())
    for _ in range(max_swaps):
        best = (cost, -1, -1)
        for j in range(k):
            rest = D[:, [m for i, m in enumerate(medoids) if i != j]]
            without = rest.min(axis=1) if rest.shape[1] else np.full(n, np.inf)
            total = np.minimum(without[:, None], D).sum(axis=0)
            o = int(np.argmin(total))
            if total[o] < best[0] - 1e-12 * max(1.0, abs(best[0])):
                best = (float(total[o]), j, o)
        if best[1] < 0:
            break
        cost, medoids[best[1]] = best[0], best[2]
    return np.asarray(medoids, dtype=int)


def k_medoids(D, k: int) -> np.ndarray:
    """The k medoid indices of the N items of ``D``: :func:`pam` on an (N, N) array; on a
    :class:`ringseg.identify.blocked.DistanceMatrix` (too many items for full matrices), CLARA-style:
    PAM on :func:`ringseg.identify.blocked.clara_sample` (every item when few enough)."""
    if isinstance(D, np.ndarray):
        return pam(D, k)
    s = clara_sample(len(D))
    return s[pam(D[np.ix_(s, s)], k)]


#: The distances :class:`UnsupervisedClassifier` groups segments on.
GROUP_DISTANCES: tuple[str, ...] = ("boolean", "mixed")
#: Unsupervised mode's prior on the sequence of groups (:mod:`ringseg.identify.grammar`), or none:
#: ``"search"``: hard EM from every naming of the groups, the most likely decoding kept.
GRAMMARS: tuple[str, ...] = ("search", "off")


class UnsupervisedClassifier:
    """k-medoids (:func:`pam`) of all segments on a precomputed distance, medoids as prototypes; no labels.

    With ``grammar="search"`` and six [f2, f3] groups, the groups are relabelled by
    :func:`ringseg.identify.grammar.grammar_decode` (the ring-transfer grammar as a prior on each
    timeline's sequence of groups; hard EM from every naming of the groups, the most likely decoding
    kept); a segment's distance is then its emission cost.

    Args:
        n_clusters_long, n_clusters_short: the groups are ``n_clusters_long + n_clusters_short``
            (ring transfer: 3 + 3, long and short actions).
        features: ``"f1f2f3"`` or ``"f1"`` (baseline: grouped on f1).
        distance: ``"boolean"`` (default: [f2, f3]) or ``"mixed"``, the distance ``"f1f2f3"`` groups on.
        grammar: ``"search"`` or ``"off"`` (:data:`GRAMMARS`).
    """

    def __init__(self, n_clusters_long: int = 3, n_clusters_short: int = 3, features: str = "f1f2f3",
                 distance: str = "boolean", grammar: str = "off"):
        self.n_clusters_long = n_clusters_long
        self.n_clusters_short = n_clusters_short
        self.features = features
        self.distance = distance
        self.grammar = grammar

    def fit(self, distances: Distances, booleans: np.ndarray | None = None,
            sequences: Sequence[int] | None = None) -> "UnsupervisedClassifier":
        """Group the N segments. The grammar prior needs ``booleans``, (N, B) their [f2, f3], and
        ``sequences``, (N,) the timeline each is on (one timeline's segments consecutive, in time order)."""
        n = len(distances.euclidean)
        if self.n_clusters_long < 1 or self.n_clusters_short < 0:
            raise ParameterError("n_clusters", "expected at least one long cluster and >= 0 short ones")
        if self.distance not in GROUP_DISTANCES:
            raise ParameterError("distance", f"expected one of {', '.join(GROUP_DISTANCES)}, got {self.distance!r}")
        _kinds(self.features)
        D = distances.of_kind("kinematic" if self.features == "f1" else self.distance)
        nearest = np.argmin(D[:, k_medoids(D, min(self.n_clusters_long + self.n_clusters_short, n))], axis=1)
        labels = np.full(n, -1, dtype=int)
        dist = np.zeros(n)
        medoids: dict[int, int] = {}
        for g, c in enumerate(np.unique(nearest)):  # each group's medoid: its most central member
            members = np.flatnonzero(nearest == c)
            m = members[int(np.argmin(row_sums(D, members)))]
            labels[members] = g
            dist[members] = D[members, m]
            medoids[g] = int(m)
        if self._grammar_applies(labels, booleans, sequences):
            labels, dist = grammar_decode(np.asarray(booleans, dtype=bool), labels, np.asarray(sequences))
            medoids = {g: int(np.flatnonzero(labels == g)[np.argmin(dist[labels == g])]) for g in np.unique(labels)}
        self.labels_ = labels
        self.distance_ = dist
        self.medoids_ = medoids
        self.ranking_ = _rankings(labels, dist, None)
        return self

    def _grammar_applies(self, labels: np.ndarray, booleans: np.ndarray | None,
                         sequences: Sequence[int] | None) -> bool:
        """The grammar prior names ring transfer's six actions (3 long + 3 short groups; not another
        task's vocabulary), from the [f2, f3] groups."""
        if self.grammar == "off" or booleans is None or sequences is None or self.features == "f1" \
                or self.distance != "boolean" or (self.n_clusters_long, self.n_clusters_short) != (3, 3):
            return False
        return len(np.unique(labels)) == len(ACTIONS)


def match_clusters(clusters: np.ndarray, truth: Sequence[str]) -> dict[int, str]:
    """Best one-to-one naming of cluster ids by true actions (Hungarian on the contingency table).

    Clusters left without a partner keep the name ``"group<id>"``.
    """
    cl = sorted(set(np.asarray(clusters).tolist()))
    names = sorted(set(truth))
    table = np.zeros((len(cl), len(names)))
    for c, t in zip(clusters, truth):
        table[cl.index(c), names.index(t)] += 1
    rows, cols = linear_sum_assignment(-table)
    out = {c: f"group{c}" for c in cl}
    for r, c in zip(rows, cols):
        out[cl[r]] = names[c]
    return out


def reference_seeds(labels: Sequence[str], execution: Sequence[int], reference: int = 0,
                    classes: Sequence[str] | None = None,
                    distance: Callable[[str], np.ndarray] | None = None) -> dict[str, int]:
    """The prototype seeds: one segment per class, from execution ``reference``.

    ``distance``: None gives each class's first occurrence in the reference execution (the authors'
    reading); a callable ``class -> (N, N) distances`` gives the **medoid** of the class's segments
    in the reference execution on that distance (the one with the smallest sum of distances to the
    others; ties: the earliest), which the first occurrence is when the class occurs once there.
    A class absent from the reference execution takes its first occurrence in the dataset.
    ``labels``: the true class of each segment (only the reference execution's are used, and a
    fallback's); ``execution``: the execution index of each segment.
    """
    labels = list(labels)
    execution = list(execution)
    classes = list(classes) if classes is not None else list(dict.fromkeys(labels))
    seeds: dict[str, int] = {}
    for c in classes:
        in_ref = [i for i, (lab, e) in enumerate(zip(labels, execution)) if lab == c and e == reference]
        if distance is not None and len(in_ref) > 1:
            seeds[c] = in_ref[int(np.argmin(row_sums(distance(c), in_ref)))]
            continue
        anywhere = [i for i, lab in enumerate(labels) if lab == c]
        if in_ref or anywhere:
            seeds[c] = (in_ref or anywhere)[0]
    return seeds
