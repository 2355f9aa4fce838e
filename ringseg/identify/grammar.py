"""The ring-transfer task's grammar as a prior on the sequence of unsupervised groups (no labels).

The grammar is task knowledge, written down once (:data:`SUCCESSORS`): which action may follow
which on a recording's timeline. Found segments are not the true ones, so the prior also lets an
action repeat (a move cut in two) and one short action be missing between two others (an action
shorter than the 1 s spacing merges with a neighbour): :func:`allowed_transitions`.

:func:`grammar_decode` relabels the segments by hard EM over all timelines of a dataset together:

1. each of the six groups takes the action name under which the groups' transition counts are the
   most likely with the grammar's own successors (:func:`name_states`, all 720 one-to-one namings
   scored; the repeats and skips of found segments left out, as they make rows alike);
2. an HMM whose states are the actions: transition probabilities from the current decoding's counts
   (+1 on each allowed transition, :data:`FLOOR` for each one the grammar does not allow); emissions
   the [f2, f3] Booleans as independent bits with each state's frequencies (+1/+2);
3. Viterbi decoding of every timeline; 2-3 repeated until the decoding stops changing.

A segment's distance to its group is its emission cost (-log P, nats): the retrieved lists rank by it.
"""

from __future__ import annotations

from itertools import permutations

import numpy as np

from ringseg.core.model import ACTIONS, SHORT_ACTIONS

#: Which actions may follow each action on one timeline. Per arm: a free gripper moves to a ring and
#: grasps it; a grasp is followed by an extract (the ring sits on a peg) or a move; a move to a peg or
#: to the centre ends in a release; after a release the arm moves to the next ring. The arms take turns
#: at a hand-over: while one arm holds the ring at the centre the other grasps it (move_center ->
#: grasp), the first lets go (grasp -> release) and the second moves it to a peg (release -> move_peg).
#: A recording starts with both grippers opening (release -> release).
SUCCESSORS: dict[str, tuple[str, ...]] = {
    "move_ring": ("grasp",),
    "grasp": ("extract", "move_peg", "move_center", "release"),
    "extract": ("move_peg", "move_center"),
    "move_peg": ("release",),
    "move_center": ("release", "grasp"),
    "release": ("move_ring", "move_peg", "release"),
}

#: The probability of a transition the grammar does not allow: forbidden in effect, kept above 0 so
#: that every sequence decodes (docs/identification.md, section 18, has 1e-2, 1e-3 and 1e-4 too).
FLOOR: float = 1e-6


def allowed_transitions(actions: tuple[str, ...] = ACTIONS, found: bool = True) -> np.ndarray:
    """(A, A) Booleans, ``[i, j]``: action j may follow action i: the grammar's successors, and with
    ``found`` (among found segments) also the action itself and the successors of a short successor
    (it merged with a neighbour)."""
    index = {a: i for i, a in enumerate(actions)}
    out = np.eye(len(actions), dtype=bool) if found else np.zeros((len(actions),) * 2, dtype=bool)
    for a in actions:
        for b in SUCCESSORS.get(a, ()):
            out[index[a], index[b]] = True
            if found and b in SHORT_ACTIONS:
                for c in SUCCESSORS.get(b, ()):
                    out[index[a], index[c]] = True
    return out


def log_transitions(counts: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """(S, S) log transition probabilities: the allowed ones in proportion to their counts + 1, each
    disallowed one :data:`FLOOR`."""
    c = np.where(allowed, counts + 1.0, 0.0)
    free = 1.0 - FLOOR * (~allowed).sum(axis=1, keepdims=True)
    return np.log(np.where(allowed, free * c / c.sum(axis=1, keepdims=True), FLOOR))


def pair_counts(states: np.ndarray, sequences: np.ndarray, k: int) -> np.ndarray:
    """(k, k) counts of consecutive state pairs within each sequence."""
    same = sequences[1:] == sequences[:-1]
    out = np.zeros((k, k))
    np.add.at(out, (states[:-1][same], states[1:][same]), 1.0)
    return out


def name_states(states: np.ndarray, sequences: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """(k,) the action index of each of k state ids: the one-to-one naming under which the states'
    transition counts are the most likely with the grammar (uniform over the allowed transitions)."""
    k = allowed.shape[0]
    logp = log_transitions(np.zeros((k, k)), allowed)
    counts = pair_counts(states, sequences, k)
    perms = np.array(list(permutations(range(k))))  # (k!, k): state id -> action
    scores = np.einsum("ij,pij->p", counts, logp[perms[:, :, None], perms[:, None, :]])
    return perms[int(np.argmax(scores))]


def viterbi(cost: np.ndarray, log_trans: np.ndarray, sequences: np.ndarray) -> np.ndarray:
    """(N,) the least-cost state path of every sequence at once: ``cost`` (N, S) emission costs
    (nats), ``log_trans`` (S, S) log transition probabilities, uniform start; ``sequences`` (N,)
    which sequence each row is on (one sequence's rows consecutive)."""
    n, S = cost.shape
    starts = np.flatnonzero(np.r_[True, sequences[1:] != sequences[:-1]])
    lengths = np.diff(np.r_[starts, n])
    pos = np.arange(n) - np.repeat(starts, lengths)
    row = np.repeat(np.arange(len(starts)), lengths)
    C = np.zeros((len(starts), lengths.max(), S))
    C[row, pos] = cost
    acc = -C[:, 0]
    back = np.zeros(C.shape, dtype=int)
    for t in range(1, C.shape[1]):
        cand = acc[:, :, None] + log_trans[None]  # (sequence, from, to)
        back[:, t] = np.argmax(cand, axis=1)
        step = np.take_along_axis(cand, back[:, t][:, None, :], axis=1)[:, 0] - C[:, t]
        acc = np.where((t < lengths)[:, None], step, acc)
    path = np.zeros(C.shape[:2], dtype=int)
    seqs = np.arange(len(starts))
    path[seqs, lengths - 1] = np.argmax(acc, axis=1)
    for t in range(C.shape[1] - 1, 0, -1):
        path[:, t - 1] = np.where(t < lengths, back[seqs, t, path[:, t]], path[:, t - 1])
    return path[row, pos]


def bernoulli_costs(X: np.ndarray, states: np.ndarray, k: int) -> np.ndarray:
    """(N, k) -log P(x | state) of each segment's Booleans under each state's independent bits (their
    frequencies among the state's segments, +1/+2)."""
    Xf = X.astype(float)
    onehot = np.eye(k)[states]
    theta = (onehot.T @ Xf + 1.0) / (onehot.sum(axis=0)[:, None] + 2.0)
    return -(Xf @ np.log(theta).T + (1.0 - Xf) @ np.log(1.0 - theta).T)


def grammar_decode(X: np.ndarray, groups: np.ndarray, sequences: np.ndarray,
                   actions: tuple[str, ...] = ACTIONS, max_iter: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Relabel N segments with the grammar prior: ((N,) action index, (N,) its emission cost, nats).

    ``X``: (N, B) the segments' Booleans ([f2, f3]); ``groups``: (N,) the unsupervised groups, ids
    0..k-1 for the k = ``len(actions)`` actions; ``sequences``: (N,) which timeline each segment is on
    (one timeline's segments consecutive, in time order).
    """
    groups = np.asarray(groups, dtype=int)
    sequences = np.asarray(sequences)
    k = len(actions)
    allowed = allowed_transitions(actions)
    states = name_states(groups, sequences, allowed_transitions(actions, found=False))[groups]
    for _ in range(max_iter):
        new = viterbi(bernoulli_costs(X, states, k), log_transitions(pair_counts(states, sequences, k), allowed),
                      sequences)
        if np.array_equal(new, states):
            break
        states = new
    return states, bernoulli_costs(X, states, k)[np.arange(len(states)), states]
