"""The ring-transfer grammar as a prior on the sequence of unsupervised groups."""

import numpy as np

from ringseg.core.model import ACTIONS
from ringseg.identify.grammar import allowed_transitions, grammar_decode, name_states, viterbi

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


def test_name_states_reads_the_action_names_from_the_sequence_alone():
    truth, sequences = _two_recordings()
    ids = np.array([3, 5, 1, 0, 2, 4])  # arbitrary group ids of the six actions
    naming = name_states(ids[truth], sequences, allowed_transitions(found=False))
    assert (naming[ids] == np.arange(6)).all()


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
    states, cost = grammar_decode(X, groups, sequences)
    assert states.tolist() == truth.tolist()  # move_center is followed by a grasp, move_peg by a release
    assert cost.shape == truth.shape and (cost >= 0).all()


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
    on = UnsupervisedClassifier(grammar="viterbi").fit(d, feats.booleans, sequences)
    assert on.labels_.tolist() == truth.tolist()  # the grammar names the groups: ids are action indices
    off = UnsupervisedClassifier(grammar="off").fit(d, feats.booleans, sequences)
    assert len(set(off.labels_.tolist())) == 6 and off.labels_.tolist() != truth.tolist()
    assert all(on.labels_[m] == g for g, m in on.medoids_.items())
    # without the timelines there is no sequence to decode
    assert UnsupervisedClassifier(grammar="viterbi").fit(d).labels_.tolist() == off.labels_.tolist()
