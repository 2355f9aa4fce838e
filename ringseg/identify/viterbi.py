"""Viterbi decoding of many state sequences for many models at once (nats; no labels, no task).

The rows of all sequences are laid out step by step (:class:`Timelines`: at step t the rows of the
sequences still going), the scores as (row, state, model): a step of the forward pass is one sum of
every (predecessor, state) pair and one maximum, for every sequence and model at once. Used by
unsupervised mode's grammar prior (:mod:`ringseg.identify.grammar`, M models: its EM starts) and by
prototype mode's sequence prior (:mod:`ringseg.identify.sequence_prior`, one model).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def pair_counts(states: np.ndarray, sequences: np.ndarray, k: int) -> np.ndarray:
    """(..., k, k) counts of consecutive state pairs within each sequence; ``states`` (N,) or (M, N)."""
    s = np.atleast_2d(states)
    same = sequences[1:] == sequences[:-1]
    idx = (np.arange(len(s))[:, None] * k * k + s[:, :-1][:, same] * k + s[:, 1:][:, same]).ravel()
    out = np.bincount(idx, minlength=len(s) * k * k).reshape(len(s), k, k).astype(float)
    return out if np.ndim(states) == 2 else out[0]


class Timelines(NamedTuple):
    """N rows on timelines, taken step by step: at step t the rows of the timelines still going, the
    longest timelines first (a timeline's "slot" is its place in that order)."""

    order: np.ndarray  #: (N,) the rows, step by step: step t's are ``order[first[t]:first[t + 1]]``
    first: np.ndarray  #: (T + 1,) where each step's rows start in ``order`` (the last entry N)
    going: np.ndarray  #: (T + 1,) how many timelines have a step t (the last entry 0)


def timelines(sequences: np.ndarray) -> Timelines:
    """The :class:`Timelines` of ``sequences`` (N,): which sequence each row is on, one sequence's rows
    consecutive."""
    n = len(sequences)
    starts = np.flatnonzero(np.r_[True, sequences[1:] != sequences[:-1]])
    lengths = np.diff(np.r_[starts, n])
    order = np.argsort(-lengths, kind="stable")
    slot_of = np.empty_like(order)
    slot_of[order] = np.arange(len(order))
    pos = np.arange(n) - np.repeat(starts, lengths)
    ordered = lengths[order]
    going = (ordered[None, :] > np.arange(ordered[0] + 1)[:, None]).sum(axis=1)
    rows = np.lexsort((slot_of[np.repeat(np.arange(len(starts)), lengths)], pos))
    return Timelines(rows, np.r_[0, np.cumsum(going)[:-1]], going)


def _forward(E: np.ndarray, lt: np.ndarray, tl: Timelines) -> np.ndarray:
    """(N, S, M) the best score of a path ending in each state at each row, the rows step by step as
    ``tl`` orders them: ``E`` (N, S, M) their emission log-likelihoods (-cost), ``lt`` (S, S, M)
    ``[i, j, model]``."""
    S, M = E.shape[1:]
    acc = np.empty_like(E)
    acc[:tl.first[1]] = E[:tl.first[1]]
    g = np.empty(tl.going[0] * S * S * M)
    for t in range(1, len(tl.going) - 1):
        a, lo, hi = tl.going[t], tl.first[t], tl.first[t + 1]
        sums = g[:a * S * S * M].reshape(a, S, S, M)
        np.add(acc[tl.first[t - 1]:tl.first[t - 1] + a, :, None, :], lt, out=sums)  # [slot, i, j, model]
        np.max(sums, axis=1, out=acc[lo:hi])
        acc[lo:hi] += E[lo:hi]
    return acc


def _backtrack(acc: np.ndarray, lt: np.ndarray, tl: Timelines) -> np.ndarray:
    """(N, M) the best state path back from each sequence's end, the first of the best predecessors;
    rows, ``acc`` and ``lt`` as :func:`_forward` gives and takes them."""
    S, M = acc.shape[1:]
    path = np.empty(acc.shape[::2], dtype=np.intp)
    cur = np.empty((tl.going[0], M), dtype=np.intp)
    into = np.ascontiguousarray(lt.transpose(2, 1, 0)).reshape(M * S, S)  # [model * S + j, i]
    rows = np.arange(M) * S
    for t in range(len(tl.going) - 2, -1, -1):
        a, b, lo = tl.going[t], tl.going[t + 1], tl.first[t]
        cur[b:a] = np.argmax(acc[lo + b:lo + a], axis=1)  # the sequences that end at t
        path[lo:lo + a] = cur[:a]
        if t:
            g = np.take(into, rows + cur[:a], axis=0)  # (a, M, S): lt[i, cur, model]
            g += acc[tl.first[t - 1]:tl.first[t - 1] + a].transpose(0, 2, 1)
            cur[:a] = np.argmax(g, axis=2)
    return path


def decode_lanes(E: np.ndarray, log_trans: np.ndarray, tl: Timelines) -> np.ndarray:
    """(M, N) :func:`viterbi` of the emission log-likelihoods ``E`` (N, S, M), the rows step by step as
    ``tl`` orders them; the result in row order."""
    S, M = E.shape[1:]
    lt = np.ascontiguousarray(np.broadcast_to(log_trans, (M, S, S)).transpose(1, 2, 0))  # [i, j, model]
    out = np.empty((M, len(E)), dtype=np.intp)
    out[:, tl.order] = _backtrack(_forward(E, lt, tl), lt, tl).T
    return out


def viterbi(cost: np.ndarray, log_trans: np.ndarray, sequences: np.ndarray) -> np.ndarray:
    """The least-cost state path of every sequence at once, for M models at once.

    ``cost``: (N, S) or (M, N, S) emission costs (nats); ``log_trans``: (S, S) or (M, S, S) log
    transition probabilities; uniform start; ``sequences``: (N,) which sequence each row is on (one
    sequence's rows consecutive). Returns (N,) or (M, N) state indices; ties: the lower state.

    The scores are laid out (row, state, model), the rows step by step (:class:`Timelines`): a step
    is one sum of every (predecessor, state) pair and one maximum, the same additions and maxima as
    ``max_i(acc[t-1, i] + log_trans[i, j]) - cost[t, j]`` in any layout.
    """
    single = cost.ndim == 2
    cost = cost[None] if single else cost
    tl = timelines(np.asarray(sequences))
    out = decode_lanes(to_lanes(cost, tl.order, sign=-1.0), log_trans, tl)
    return out[0] if single else out


def to_lanes(cost: np.ndarray, order: np.ndarray, add: np.ndarray | None = None, sign: float = 1.0) -> np.ndarray:
    """(N, S, M) ``sign * (cost + add)`` of ``cost`` (M, N, S) and ``add`` (M, S) or none, the rows in
    ``order``; a block of 64 models at a time (a transpose that stays in the cache)."""
    M, N, S = cost.shape
    out = np.empty((N, S, M))
    for lo in range(0, M, 64):
        part = np.take(cost[lo:lo + 64], order, axis=1).transpose(1, 2, 0)
        if add is not None:
            np.add(part, add[lo:lo + 64].T, out=out[:, :, lo:lo + 64])
        else:
            out[:, :, lo:lo + 64] = part
    if sign < 0:
        np.negative(out, out=out)
    return out
