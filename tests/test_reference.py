"""Seeds from a reference (``--reference PATH``): one labelled execution, new executions classified
with its seeds, exactly as evaluate classifies the dataset whose first execution it is; and the
unsupervised fallback when nothing is labelled."""

from __future__ import annotations

import json
import shutil

import pytest
from conftest import twin_dataset

from ringseg.cli import main


#: The camera's fluents (the twin's true poses): the paper's segmentation, no sequence prior (a
#: result.json reference holds its seeds' labels only, not its action sequence).
FRAMES = ("--frames", "truth")


@pytest.fixture(scope="module")
def test_c(tmp_path_factory):
    return twin_dataset(tmp_path_factory, "test-c", seed=0)


def _bags(folder):
    recs = json.loads((folder / "manifest.json").read_text())["recordings"]
    return [str(folder / r["path"]) for r in recs]


@pytest.fixture(scope="module")
def by_first(test_c, tmp_path_factory):
    """identify's result.json of the dataset's other executions with its first as ``--reference``."""
    first, *others = _bags(test_c)
    out = tmp_path_factory.mktemp("by-first") / "result.json"
    assert main(["identify", *others, "--reference", first, "--out", str(out), *FRAMES]) == 0
    return out


def _segments(res):
    return [(s["recording"], s["start"], s["end"], s["action"], s["distance"]) for s in res["segments"]]


def test_reference_recording_reproduces_the_dataset_classification(test_c, by_first, tmp_path):
    first, ref = _bags(test_c)[0], by_first
    whole = tmp_path / "whole.json"
    assert main(["identify", str(test_c), "--out", str(whole), *FRAMES]) == 0
    a, b = json.loads(whole.read_text()), json.loads(ref.read_text())
    assert _segments(a) == _segments(b) and len(b["segments"]) > 40   # labels and distances agree
    assert a["seeds"] == b["seeds"] and b["reference"] == [first]
    assert {s["recording"] for s in b["segments"] if s.get("reference")} == {first}


def test_evaluate_with_a_reference_gives_the_figures_of_evaluate(test_c, tmp_path):
    first, *others = _bags(test_c)
    e1, e2 = tmp_path / "e1.json", tmp_path / "e2.json"
    assert main(["evaluate", str(test_c), "--json", str(e1)]) == 0
    assert main(["evaluate", *others, "--reference", first, "--json", str(e2)]) == 0
    a, b = (json.loads(p.read_text()) for p in (e1, e2))
    for key in ("classification", "matching_score", "edit_score", "f1_at", "boundary", "segments"):
        assert a[key] == b[key], key


def test_reference_from_a_dataset_folder_and_from_a_result(test_c, by_first, tmp_path):
    first, *others = _bags(test_c)
    by_rec, by_ds, by_res = by_first, tmp_path / "ds.json", tmp_path / "res.json"
    assert main(["identify", *others, "--reference", str(test_c), "--out", str(by_ds), *FRAMES]) == 0
    assert main(["identify", *others, "--reference", str(by_rec), "--out", str(by_res), *FRAMES]) == 0
    want = _segments(json.loads(by_rec.read_text()))
    assert _segments(json.loads(by_ds.read_text())) == want
    got = json.loads(by_res.read_text())   # labelled by the earlier result: the same seeds, the same labels
    assert [s[3] for s in _segments(got) if s[0] != first] == [s[3] for s in want if s[0] != first]


def test_a_result_as_reference_gives_seeds_and_no_sequence_prior(test_c, tmp_path):
    from dataclasses import replace

    from ringseg.identify.params import IdentifyParams
    from ringseg.identify.reference import reference_params
    from ringseg.io.reference import read_reference

    first, *others = _bags(test_c)
    res = tmp_path / "res.json"
    assert main(["identify", others[0], "--reference", first, "--out", str(res), *FRAMES]) == 0
    assert read_reference(res).seeds_only and not read_reference(first).seeds_only
    with_prior = replace(IdentifyParams(), sequence="viterbi")
    assert reference_params(with_prior, seeds_only=True).sequence == "off"  # the seeds' order is no sequence
    assert reference_params(with_prior).sequence == "viterbi"


def test_index_still_names_an_execution(test_c, tmp_path):
    out = tmp_path / "r.json"
    assert main(["identify", str(test_c), "--reference", "1", "--out", str(out), *FRAMES]) == 0
    res = json.loads(out.read_text())
    assert {s["recording"] for s in res["seeds"].values()} == {_bags(test_c)[1]}


def test_unlabelled_recordings_run_unsupervised_and_say_so(test_c, tmp_path, capsys):
    bag = tmp_path / "run.bag"
    shutil.copy(_bags(test_c)[0], bag)   # no labels beside it
    out = tmp_path / "r.json"
    assert main(["identify", str(bag), "--out", str(out)]) == 0
    assert json.loads(out.read_text())["mode"] == "unsupervised"
    assert "no labels and no --reference" in capsys.readouterr().out
    assert main(["identify", str(bag), "--mode", "prototype", "--out", str(tmp_path / "p.json")]) == 2


def test_a_reference_without_labels_is_refused_in_one_line(test_c, tmp_path, capsys):
    bag = tmp_path / "run.bag"
    shutil.copy(_bags(test_c)[0], bag)
    assert main(["identify", _bags(test_c)[1], "--reference", str(bag), "--out", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert "run.bag" in err and "no labels" in err and "\n" not in err
    assert main(["identify", _bags(test_c)[1], "--reference", str(tmp_path / "nope.bag"),
                 "--out", str(tmp_path / "r.json")]) == 2
