"""The ring-transfer grammar as a prior on the sequence of unsupervised groups."""

import itertools

import numpy as np
import pytest

from ringseg.core.model import ACTIONS
from ringseg.identify.grammar import (
    CONTEXTS,
    FLOOR,
    SUCCESSORS,
    allowed_transitions,
    bernoulli_costs,
    context_transitions,
    decode_contexts,
    grammar_decode,
    hard_em,
    log_likelihood,
    log_transitions,
    namings,
)
from ringseg.identify.viterbi import viterbi

HAND_OVER = ["move_ring", "grasp", "extract", "move_center", "grasp", "release", "move_peg", "release"]
NO_HAND_OVER = ["move_ring", "grasp", "extract", "move_peg", "release"]


def _ids(names):
    return np.array([ACTIONS.index(a) for a in names])


def _two_recordings():
    first = ["release", "release"] + HAND_OVER * 4
    second = ["release"] + NO_HAND_OVER * 3
    return _ids(first + second), np.array([0] * len(first) + [1] * len(second))


def test_allowed_transitions_grammar_repeats_and_one_skipped_short_action():
    strict, found = allowed_transitions(found=False), allowed_transitions()
    i = {a: ACTIONS.index(a) for a in ACTIONS}
    assert strict[i["move_ring"], i["grasp"]] and not strict[i["move_ring"], i["extract"]]
    assert not strict[i["move_peg"], i["move_peg"]] and found[i["move_peg"], i["move_peg"]]  # a move cut in two
    assert found[i["move_ring"], i["extract"]]  # the grasp merged with a neighbour
    assert found[i["move_peg"], i["move_ring"]]  # the release merged
    assert not found[i["extract"], i["release"]]  # a move is never skipped
    assert not found[i["move_peg"], i["grasp"]]
    assert strict.sum() == 13


def test_viterbi_follows_the_transitions_where_the_emission_is_ambiguous():
    # two states; the middle row cannot tell them apart, and state 0 may not follow state 0
    cost = np.array([[0.0, 5.0], [1.0, 1.0], [0.0, 5.0]])
    log_trans = np.log(np.array([[1e-6, 1 - 1e-6], [0.5, 0.5]]))
    assert viterbi(cost, log_trans, np.zeros(3, dtype=int)).tolist() == [0, 1, 0]
    # several sequences at once decode as each alone (none of the transitions crosses them)
    both = viterbi(np.vstack([cost, cost[:2]]), log_trans, np.array([0, 0, 0, 1, 1]))
    assert both.tolist() == [0, 1, 0, 0, 1]


def test_viterbi_decodes_many_models_at_once_as_each_alone():
    rng = np.random.default_rng(2)
    sequences = np.repeat([0, 1, 2], [7, 1, 12])
    cost = rng.random((4, 20, 5)) * 3
    log_trans = np.log(rng.dirichlet(np.ones(5), size=(4, 5)))
    paths = viterbi(cost, log_trans, sequences)
    assert paths.shape == (4, 20)
    same = sequences[1:] == sequences[:-1]
    for m in range(4):
        assert paths[m].tolist() == viterbi(cost[m], log_trans[m], sequences).tolist()
        # the decoded path costs no more than any other, e.g. each row's cheapest emission
        total = [cost[m][np.arange(20), p].sum() - log_trans[m][p[:-1][same], p[1:][same]].sum()
                 for p in (paths[m], np.argmin(cost[m], axis=1))]
        assert total[0] <= total[1] + 1e-9


def _textbook_viterbi(cost, log_trans, sequences):
    """One model, one sequence at a time: every predecessor's sum, its maximum, the first argmax."""
    out = []
    for q in dict.fromkeys(sequences.tolist()):
        c = cost[sequences == q]
        acc = [-c[0]]
        for t in range(1, len(c)):
            acc.append(np.max(acc[-1][:, None] + log_trans, axis=0) - c[t])
        path = [int(np.argmax(acc[-1]))]
        for t in range(len(c) - 1, 0, -1):
            path.append(int(np.argmax(acc[t - 1] + log_trans[:, path[-1]])))
        out.extend(path[::-1])
    return np.array(out)


def test_viterbi_is_the_textbook_recursion_bit_for_bit_with_floored_transitions():
    rng = np.random.default_rng(5)
    allowed = context_transitions()
    sequences = np.repeat([0, 1, 2, 3], [9, 1, 14, 6])  # sequences of unequal lengths
    cost = np.round(rng.random((40, len(sequences), 9)) * 12) / 4  # coarse costs: ties between states
    counts = rng.integers(0, 4, size=(40, 9, 9)).astype(float)
    log_trans = log_transitions(counts, allowed)  # each disallowed transition at FLOOR
    assert np.isclose(log_trans.min(), np.log(FLOOR))
    paths = viterbi(cost, log_trans, sequences)
    for m in range(len(cost)):
        assert paths[m].tolist() == _textbook_viterbi(cost[m], log_trans[m], sequences).tolist()


@pytest.mark.parametrize("models", [1, 30])  # the table of logarithms is the larger / the smaller
def test_bernoulli_costs_are_the_frequencies_formula_bit_for_bit(models):
    rng = np.random.default_rng(6)
    X = rng.random((25, 28)) < 0.4
    states = rng.integers(0, 9, size=(models, 25))
    onehot = np.eye(9)[states].swapaxes(-1, -2)  # (M, 9, N)
    theta = (onehot @ X.astype(float) + 1.0) / (onehot.sum(axis=-1)[..., None] + 2.0)
    on, off = np.log(theta), np.log1p(-theta)
    want = -(X.astype(float) @ (on - off).swapaxes(-1, -2) + off.sum(axis=-1)[..., None, :])
    got = bernoulli_costs(X, states, 9)
    assert got.shape == (models, 25, 9) and got.tobytes() == want.tobytes()
    assert bernoulli_costs(X, states[0], 9).tobytes() == want[0].tobytes()


def test_the_action_grammar_is_the_projection_of_the_contexts():
    assert set(CONTEXTS.values()) == set(ACTIONS)
    assert set(SUCCESSORS["move_center"]) == {"grasp", "release"}
    assert set(SUCCESSORS["release"]) == {"release", "move_ring", "move_peg"}
    allowed = context_transitions()
    names = list(CONTEXTS)
    hand_over = ["opening", "to_ring", "grasp_ring", "extract", "to_centre", "grasp_centre", "release_centre",
                 "to_peg", "release_peg", "to_ring"]
    assert all(allowed[names.index(a), names.index(b)] for a, b in itertools.pairwise(hand_over))
    i = names.index
    assert allowed[i("to_peg"), i("to_ring")]  # the release at the peg merged with a neighbour
    assert not allowed[i("release_peg"), i("to_peg")] and allowed[i("release_centre"), i("to_peg")]
    assert not allowed[i("grasp_ring"), i("release_centre")]  # the grasp at a peg is no hand-over


def test_hard_em_reaches_a_fixed_point_and_the_truth_is_more_likely_than_a_shuffle():
    truth, sequences = _two_recordings()
    rng = np.random.default_rng(3)
    X = (rng.random((6, 28)) < 0.5)[truth]
    allowed = allowed_transitions()
    shuffled = rng.permutation(truth)
    ll = log_likelihood(X, np.stack([truth, shuffled]), sequences, allowed)
    assert ll[0] > ll[1]
    out = hard_em(X, np.stack([truth, shuffled]), sequences, allowed)
    assert out[0].tolist() == truth.tolist()  # the truth decodes to itself
    again = hard_em(X, out, sequences, allowed, max_iter=1)
    assert (again == out).all()


def test_namings_put_the_action_names_read_from_the_sequence_alone_first():
    truth, sequences = _two_recordings()
    ids = np.array([3, 5, 1, 0, 2, 4])  # arbitrary group ids of the six actions
    names = namings(ids[truth], sequences, allowed_transitions(found=False))
    assert names.shape == (720, 6) and len({tuple(n) for n in names}) == 720
    assert (names[0][ids] == np.arange(6)).all()


def test_grammar_decode_separates_two_actions_that_look_alike_by_their_place_in_the_sequence():
    truth, sequences = _two_recordings()
    rng = np.random.default_rng(0)
    patterns = rng.random((6, 28)) < 0.5
    patterns[ACTIONS.index("move_center")] = patterns[ACTIONS.index("move_peg")]  # same Booleans
    X = patterns[truth]
    ids = np.array([3, 5, 1, 0, 2, 4])
    groups = ids[truth].copy()
    mixed = np.flatnonzero(truth == ACTIONS.index("move_center"))[::2]
    groups[mixed] = ids[ACTIONS.index("move_peg")]  # the grouping put half the move_center segments with move_peg
    states, cost = grammar_decode(X, groups, sequences, starts=1)  # from the grammar's own naming
    assert states.tolist() == truth.tolist()  # move_center is followed by a grasp, move_peg by a release
    assert cost.shape == truth.shape and (cost >= 0).all()


def test_grammar_decode_keeps_the_most_likely_of_its_starts():
    truth, sequences = _two_recordings()
    rng = np.random.default_rng(4)
    X = ((rng.random((6, 28)) < 0.5)[truth]) ^ (rng.random((len(truth), 28)) < 0.15)  # noisy bits
    groups = rng.permutation(6)[truth]
    flip = rng.random(len(truth)) < 0.3
    groups[flip] = rng.integers(0, 6, flip.sum())  # a poor grouping
    lls = [decode_contexts(X, groups, sequences, starts=k)[1] for k in (1, 2, 10, None)]
    assert lls == sorted(lls)  # more starts: never a less likely decoding
    contexts, ll = decode_contexts(X, groups, sequences)
    assert np.isclose(ll, log_likelihood(X, contexts[None], sequences, context_transitions())[0])
    actions, cost = grammar_decode(X, groups, sequences)
    action_of = np.array([ACTIONS.index(CONTEXTS[c]) for c in CONTEXTS])
    assert actions.tolist() == action_of[contexts].tolist() and (cost > 0).all()


def test_the_search_keeps_the_largest_log_likelihood_of_the_hard_em_decodings_bit_for_bit():
    truth, sequences = _two_recordings()
    rng = np.random.default_rng(8)
    X = ((rng.random((6, 28)) < 0.5)[truth]) ^ (rng.random((len(truth), 28)) < 0.2)
    groups = rng.permutation(6)[truth]
    groups[rng.random(len(truth)) < 0.3] = 0
    allowed = context_transitions()
    action_of = np.array([ACTIONS.index(a) for a in CONTEXTS.values()])
    names = namings(groups, sequences, allowed_transitions(found=False))
    keep = np.where(action_of[None, None, :] == names[:, groups][:, :, None], 0.0, -np.log(FLOOR))
    flat = log_transitions(np.zeros(allowed.shape), allowed)
    decoded = hard_em(X, viterbi(keep, flat, sequences), sequences, allowed)
    ll = log_likelihood(X, decoded, sequences, allowed)
    states, got = decode_contexts(X, groups, sequences)
    assert got == ll.max() and states.tolist() == decoded[np.argmax(ll)].tolist()


def test_the_starts_in_blocks_give_the_decoding_of_one_block(monkeypatch):
    from ringseg.identify import grammar

    truth, sequences = _two_recordings()
    rng = np.random.default_rng(7)
    X = ((rng.random((6, 28)) < 0.5)[truth]) ^ (rng.random((len(truth), 28)) < 0.2)
    groups = rng.permutation(6)[truth]
    groups[rng.random(len(truth)) < 0.3] = 0
    whole = decode_contexts(X, groups, sequences)
    monkeypatch.setattr(grammar, "START_BLOCK_VALUES", 7 * len(truth) * len(CONTEXTS))  # 7 starts a block
    blocks = decode_contexts(X, groups, sequences)
    assert blocks[0].tolist() == whole[0].tolist() and blocks[1] == whole[1]


def test_unsupervised_classifier_applies_the_grammar_to_six_boolean_groups_only():
    from ringseg.identify.classify import UnsupervisedClassifier
    from ringseg.identify.distance import compute_distances
    from ringseg.identify.features import SegmentFeatures

    truth, sequences = _two_recordings()
    rng = np.random.default_rng(1)
    patterns = rng.random((6, 28)) < 0.5
    X = patterns[truth]
    n = len(truth)
    feats = SegmentFeatures(f1=rng.normal(size=(n, 96)), f2=X[:, :12], f3=X[:, 12:], duration=np.ones(n),
                            acting=np.ones((n, 2), bool))
    d = compute_distances(feats)
    on = UnsupervisedClassifier(grammar="search").fit(d, feats.booleans, sequences)
    assert on.labels_.tolist() == truth.tolist()  # the grammar names the groups: ids are action indices
    off = UnsupervisedClassifier(grammar="off").fit(d, feats.booleans, sequences)
    assert len(set(off.labels_.tolist())) == 6 and off.labels_.tolist() != truth.tolist()
    assert all(on.labels_[m] == g for g, m in on.medoids_.items())
    # without the timelines there is no sequence to decode
    assert UnsupervisedClassifier(grammar="search").fit(d).labels_.tolist() == off.labels_.tolist()
