"""The ring-transfer task's grammar as a prior on the sequence of unsupervised groups (no labels).

The grammar is task knowledge, written down once (:data:`CONTEXT_SUCCESSORS`): the actions in the
contexts they occur in (:data:`CONTEXTS`: a grasp of a ring on a peg and a grasp at the centre at a
hand-over are two contexts of one action), and which context may follow which on a recording's
timeline. :data:`SUCCESSORS`, the grammar between actions, is its projection. Found segments are not
the true ones, so the prior also lets a context repeat (a move cut in two) and one short context be
missing between two others (an action shorter than the 1 s spacing merges with a neighbour):
:func:`allowed_transitions`.

:func:`grammar_decode` relabels the segments by hard EM of an HMM whose states are the contexts, over
all timelines of a dataset together, from many starts:

1. every one-to-one naming of the six groups by the six actions is a start (all 720); a start's
   contexts are the Viterbi decoding that keeps each segment in a context of its group's action;
2. hard EM from each start: transition probabilities from the current decoding's counts (+1 on each
   allowed transition, :data:`FLOOR` for each one the grammar does not allow); emissions the [f2, f3]
   Booleans as independent bits with each context's frequencies (+1/+2); Viterbi decoding of every
   timeline; repeated until the decoding stops changing;
3. the start whose decoding is the most likely (the joint log-likelihood of the Booleans and the
   decoded contexts under its fitted model) is kept; each segment takes its context's action.

A segment's distance to its group is its emission cost (-log P, nats): the retrieved lists rank by it.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import permutations

import numpy as np

from ringseg.core.model import ACTIONS, SHORT_ACTIONS
from ringseg.identify.viterbi import (
    decode_lanes,
    pair_counts,
    timelines,
    to_lanes,
)

#: The contexts of the actions: context -> action. Per arm: a free gripper moves to a ring
#: (``to_ring``) and grasps it on its peg (``grasp_ring``), extracts it, and carries it to a peg
#: (``to_peg``) or to the centre (``to_centre``). At a hand-over the other arm grasps the ring at the
#: centre (``grasp_centre``), the first lets go (``release_centre``) and the second carries it to a peg.
#: A recording starts with both grippers opening (``opening``).
CONTEXTS: dict[str, str] = {
    "opening": "release",
    "to_ring": "move_ring",
    "grasp_ring": "grasp",
    "extract": "extract",
    "to_centre": "move_center",
    "grasp_centre": "grasp",
    "release_centre": "release",
    "to_peg": "move_peg",
    "release_peg": "release",
}

#: Which contexts may follow each context on one timeline.
CONTEXT_SUCCESSORS: dict[str, tuple[str, ...]] = {
    "opening": ("opening", "to_ring"),
    "to_ring": ("grasp_ring",),
    "grasp_ring": ("extract", "to_centre", "to_peg"),
    "extract": ("to_centre", "to_peg"),
    "to_centre": ("grasp_centre", "release_centre"),
    "grasp_centre": ("release_centre",),
    "release_centre": ("to_peg",),
    "to_peg": ("release_peg",),
    "release_peg": ("to_ring",),
}


def _projection() -> dict[str, tuple[str, ...]]:
    """The grammar between actions: b may follow a when a context of b may follow a context of a."""
    out: dict[str, list[str]] = {a: [] for a in dict.fromkeys(CONTEXTS.values())}
    for c, succ in CONTEXT_SUCCESSORS.items():
        for d in succ:
            if CONTEXTS[d] not in out[CONTEXTS[c]]:
                out[CONTEXTS[c]].append(CONTEXTS[d])
    return {a: tuple(b) for a, b in out.items()}


#: Which actions may follow each action on one timeline (the projection of :data:`CONTEXT_SUCCESSORS`).
SUCCESSORS: dict[str, tuple[str, ...]] = _projection()

#: The probability of a transition the grammar does not allow: forbidden in effect, kept above 0 so
#: that every sequence decodes (docs/identification.md, section 18, has 1e-2, 1e-3 and 1e-4 too).
FLOOR: float = 1e-6


def allowed_transitions(states: tuple[str, ...] = ACTIONS, found: bool = True,
                        successors: dict[str, tuple[str, ...]] = SUCCESSORS,
                        short: frozenset[str] | set[str] = SHORT_ACTIONS) -> np.ndarray:
    """(S, S) Booleans, ``[i, j]``: state j may follow state i: the grammar's ``successors``, and with
    ``found`` (among found segments) also the state itself and the successors of a ``short`` successor
    (it merged with a neighbour). ``states``: actions (default) or contexts."""
    index = {a: i for i, a in enumerate(states)}
    out = np.eye(len(states), dtype=bool) if found else np.zeros((len(states),) * 2, dtype=bool)
    for a in states:
        for b in successors.get(a, ()):
            out[index[a], index[b]] = True
            if found and b in short:
                for c in successors.get(b, ()):
                    out[index[a], index[c]] = True
    return out


#: The most values of one (starts, N, contexts) float array in :func:`decode_contexts` (2^23, 64 MiB):
#: the EM starts of a long recording go through in blocks of that size; a standard dataset's 720
#: starts fit in one block.
START_BLOCK_VALUES = 2 ** 23


def context_transitions() -> np.ndarray:
    """(C, C) the allowed transitions between the :data:`CONTEXTS` among found segments."""
    short = {c for c, a in CONTEXTS.items() if a in SHORT_ACTIONS}
    return allowed_transitions(tuple(CONTEXTS), True, CONTEXT_SUCCESSORS, short)


def log_transitions(counts: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """(..., S, S) log transition probabilities: the allowed ones in proportion to their counts + 1,
    each disallowed one :data:`FLOOR`."""
    c = np.where(allowed, counts + 1.0, 0.0)
    free = 1.0 - FLOOR * (~allowed).sum(axis=1, keepdims=True)
    return np.log(np.where(allowed, free * c / c.sum(axis=-1, keepdims=True), FLOOR))


def namings(states: np.ndarray, sequences: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """(k!, k) every one-to-one naming of k state ids by k actions (row: state id -> action index),
    the most likely first under the grammar (uniform over the ``allowed`` transitions) given the
    states' transition counts (ties: in lexicographic order)."""
    k = allowed.shape[0]
    logp = log_transitions(np.zeros((k, k)), allowed)
    counts = pair_counts(states, sequences, k)
    perms = np.array(list(permutations(range(k))))
    scores = np.einsum("ij,pij->p", counts, logp[perms[:, :, None], perms[:, None, :]])
    return perms[np.argsort(-scores, kind="stable")]


@lru_cache(maxsize=4)
def _bit_tables(n: int) -> tuple[np.ndarray, np.ndarray]:
    """((n + 1)^2,) log(theta) - log(1 - theta) and log(1 - theta) at index c * (n + 1) + m, where
    theta = (c + 1) / (m + 2): a bit's frequency with c of m segments on (c <= m <= n)."""
    c, m = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    theta = (c + 1.0) / (m + 2.0)
    with np.errstate(divide="ignore", invalid="ignore"):  # c > m: never looked up
        on, off = np.log(theta), np.log1p(-theta)
    return (on - off).ravel(), off.ravel()


def _bit_counts(X: np.ndarray, states: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """((M, k) segments in each state, (M, k, B) how many of them have each bit on), exact: the bits
    of a row packed as fields wide enough for N (sums of integers below 2^52 in float64)."""
    M, N = states.shape
    B = X.shape[1]
    wide = max(1, N.bit_length())
    fields = 52 // wide
    cell = (np.arange(M)[:, None] * k + states).ravel()
    size = np.bincount(cell, minlength=M * k).reshape(M, k)
    on = np.empty((M * k, B))
    for lo in range(0, B, fields):
        shift = wide * np.arange(min(fields, B - lo))
        packed = (X[:, lo:lo + fields].astype(np.int64) << shift).sum(axis=1).astype(float)
        total = np.bincount(cell, weights=np.tile(packed, M), minlength=M * k).astype(np.int64)
        on[:, lo:lo + len(shift)] = (total[:, None] >> shift) & ((1 << wide) - 1)
    return size, on.reshape(M, k, B)


def _bernoulli_fit(X: np.ndarray, states: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """((M, k, B) log(theta) - log(1 - theta), (M, k) the sum of log(1 - theta)) of each state's bits'
    frequencies theta (+1/+2) under M decodings ``states`` (M, N). Each (count, size) pair's
    logarithms are looked up in a table of every pair when that table is the smaller."""
    N = states.shape[1]
    size, on_bits = _bit_counts(X, states, k)
    if (N + 1) ** 2 <= on_bits.size:
        odds_tab, off_tab = _bit_tables(N)
        at = on_bits.astype(np.intp) * (N + 1) + size[..., None]
        odds, off = odds_tab[at], off_tab[at]
    else:
        theta = (on_bits + 1.0) / (size[..., None] + 2.0)
        off = np.log1p(-theta)
        odds = np.log(theta) - off
    return odds, off.sum(axis=-1)


def bernoulli_costs(X: np.ndarray, states: np.ndarray, k: int) -> np.ndarray:
    """(..., N, k) -log P(x | state) of each segment's Booleans under each state's independent bits
    (their frequencies among the state's segments, +1/+2); ``states`` (N,) or (M, N)."""
    odds, off = _bernoulli_fit(X, np.atleast_2d(states), k)
    out = X.astype(float) @ odds.swapaxes(-1, -2)
    out += off[:, None, :]
    np.negative(out, out=out)
    return out if np.ndim(states) == 2 else out[0]


def _bernoulli_scores(X: np.ndarray, states: np.ndarray, k: int, order: np.ndarray) -> np.ndarray:
    """(N, k, M) -:func:`bernoulli_costs` of M decodings ``states`` (M, N), the rows in ``order``, laid
    out for :func:`_decode`."""
    odds, off = _bernoulli_fit(X, states, k)
    return to_lanes(X.astype(float) @ odds.swapaxes(-1, -2), order, off)


def log_likelihood(X: np.ndarray, states: np.ndarray, sequences: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """(M,) the joint log-likelihood (nats) of the Booleans ``X`` (N, B) and M decodings ``states``
    (M, N) under each decoding's own fitted model (emissions and transitions)."""
    cost = np.take_along_axis(bernoulli_costs(X, states, allowed.shape[0]), states[:, :, None], axis=2)[:, :, 0]
    return _transitions_ll(states, sequences, allowed) - cost.sum(axis=1)


def _transitions_ll(states: np.ndarray, sequences: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """(M,) the log-probability (nats) of the transitions of M decodings ``states`` (M, N), each under
    its own fitted transitions."""
    k = allowed.shape[0]
    rows = np.arange(len(states))[:, None]
    same = sequences[1:] == sequences[:-1]
    lt = log_transitions(pair_counts(states, sequences, k), allowed)
    return lt[rows, states[:, :-1][:, same], states[:, 1:][:, same]].sum(axis=1)


def hard_em(X: np.ndarray, states: np.ndarray, sequences: np.ndarray, allowed: np.ndarray,
            max_iter: int = 50) -> np.ndarray:
    """(M, N) the hard-EM decodings from M starts ``states`` (M, N): refit, decode, until each start's
    decoding stops changing (at most ``max_iter`` rounds)."""
    return _hard_em(X, states, np.asarray(sequences), allowed, max_iter)[0]


def _hard_em(X: np.ndarray, states: np.ndarray, sequences: np.ndarray, allowed: np.ndarray,
             max_iter: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """:func:`hard_em` and (M,) each decoding's :func:`log_likelihood`, the emission costs of a start
    that stops changing taken from its last round."""
    k = allowed.shape[0]
    states = states.copy()
    cost = np.empty(states.shape)  # each decoding's -log P of its segments' Booleans
    going = np.arange(len(states))
    tl = timelines(sequences)
    at = np.empty_like(tl.order)
    at[tl.order] = np.arange(len(at))  # where each row is in the step-by-step order
    for _ in range(max_iter):
        s = states[going]
        scores = _bernoulli_scores(X, s, k, tl.order)
        new = decode_lanes(scores, log_transitions(pair_counts(s, sequences, k), allowed), tl)
        states[going] = new
        done = np.flatnonzero((new == s).all(axis=1))
        cost[going[done]] = np.negative(scores[at[None, :], s[done], done[:, None]])
        going = np.delete(going, done)
        if not len(going):
            break
    if len(going):
        cost[going] = np.take_along_axis(bernoulli_costs(X, states[going], k), states[going][:, :, None], axis=2)[:, :, 0]
    # log_likelihood's terms value for value, summed as it sums them: the costs a C-ordered (M, N)
    # array, the transitions over all M decodings at once
    return states, _transitions_ll(states, sequences, allowed) - cost.sum(axis=1)


def decode_contexts(X: np.ndarray, groups: np.ndarray, sequences: np.ndarray,
                    starts: int | None = None) -> tuple[np.ndarray, float]:
    """((N,) the context index of each segment, its log-likelihood, nats): the most likely of the
    hard-EM decodings from the first ``starts`` namings of the groups (None: all 720). Arguments as
    :func:`grammar_decode`."""
    groups = np.asarray(groups, dtype=int)
    sequences = np.asarray(sequences)
    allowed = context_transitions()
    action_of = np.array([ACTIONS.index(a) for a in CONTEXTS.values()])
    names = namings(groups, sequences, allowed_transitions(found=False))[:starts]  # group -> action
    flat = log_transitions(np.zeros(allowed.shape), allowed)
    best_states, best_ll = groups, -np.inf
    step = max(1, START_BLOCK_VALUES // max(1, len(groups) * len(CONTEXTS)))
    tl = timelines(sequences)
    for lo in range(0, len(names), step):  # starts are independent: a block at a time bounds memory
        keep = action_of[None, :, None] == names[lo:lo + step, groups[tl.order]].T[:, None, :]  # (N, C, starts), rows step by step
        start = decode_lanes(np.negative(np.where(keep, 0.0, -np.log(FLOOR))), flat, tl)  # keep each group's action
        decoded, ll = _hard_em(X, start, sequences, allowed)
        i = int(np.argmax(ll))
        if ll[i] > best_ll:  # ties: the earlier start, as one argmax over all starts
            best_states, best_ll = decoded[i], float(ll[i])
    return best_states, best_ll


def grammar_decode(X: np.ndarray, groups: np.ndarray, sequences: np.ndarray,
                   starts: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Relabel N segments with the grammar prior: ((N,) action index, (N,) its emission cost, nats).

    ``X``: (N, B) the segments' Booleans ([f2, f3]); ``groups``: (N,) the unsupervised groups, ids
    0..5 for the six :data:`ringseg.core.model.ACTIONS`; ``sequences``: (N,) which timeline each segment
    is on (one timeline's segments consecutive, in time order); ``starts``: how many namings start the
    EM, the most likely under the grammar first (None: all 720).
    """
    contexts, _ = decode_contexts(X, groups, sequences, starts)
    action_of = np.array([ACTIONS.index(a) for a in CONTEXTS.values()])
    cost = bernoulli_costs(X, contexts, len(CONTEXTS))[np.arange(len(contexts)), contexts]
    return action_of[contexts], cost
