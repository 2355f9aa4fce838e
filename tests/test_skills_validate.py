"""Validation against JIGSAWS ratings: the meta file, the folds, the figures; Knot_Tying for real."""

from __future__ import annotations

import json

import pytest
from skills_data import SURGEONS, write_task

from ringseg.cli import main
from ringseg.core.errors import InputFileError
from ringseg.skills.inputs import jigsaws_executions
from ringseg.skills.measure import measure_all
from ringseg.skills.validate import meta_path, parse_trial, read_meta, validate


@pytest.fixture(scope="module")
def task(tmp_path_factory):
    folder = tmp_path_factory.mktemp("jig") / "Toy_Task"
    return write_task(folder, extra_meta=("Toy_Task_B004\t\tN\t9\t\t1\t1\t2\t2\t1\t2",))


def test_trial_ids():
    assert parse_trial("Knot_Tying_B001") == ("B", 1)
    assert parse_trial("Needle_Passing_H004") == ("H", 4)
    with pytest.raises(InputFileError, match="trial id like"):
        parse_trial("Knot_Tying")


def test_meta_file(task):
    ratings = read_meta(meta_path(task))
    assert len(ratings) == 3 * len(SURGEONS) + 1
    b2 = ratings["Toy_Task_B002"]
    assert (b2.surgeon, b2.number, b2.skill, b2.grs, len(b2.elements)) == ("B", 2, "N", 8.0, 6)


@pytest.mark.parametrize("line, what", [("Toy_Task_B001\tN\t13", "9 fields"),
                                        ("Toy_Task_B001\t\tX\t13\t\t2\t2\t2\t2\t2\t3", "skill level N, I or E"),
                                        ("Toy_Task_B001\t\tN\tabc\t\t2\t2\t2\t2\t2\t3", "numbers"),
                                        ("B001\t\tN\t13\t\t2\t2\t2\t2\t2\t3", "trial id like")])
def test_bad_meta_lines_name_the_line(tmp_path, line, what):
    p = tmp_path / "meta_file_T.txt"
    p.write_text("Toy_Task_C001\t\tI\t20\t\t4\t3\t3\t3\t3\t4\n\n" + line + "\n")
    with pytest.raises(InputFileError, match=what) as err:
        read_meta(p)
    assert err.value.where.endswith("line 3")


def test_missing_meta_file(tmp_path):
    with pytest.raises(InputFileError, match="meta_file_Empty.txt"):
        meta_path(tmp_path / "Empty")


def test_folds_hold_out_trials_or_surgeons(task):
    ratings = read_meta(meta_path(task))
    skills = measure_all(jigsaws_executions(task, {t: r.skill for t, r in ratings.items()}))
    v = validate(skills, ratings)
    assert v["executions"] == 9
    assert v["gaps"] == ["Toy_Task_B004: in the meta file but no kinematics"]
    # longer trials are rated lower, one for one
    assert v["spearman_grs"]["completion_time_s"]["rho"] == pytest.approx(-1.0)
    assert v["spearman_grs"]["completion_time_s"]["n"] == 9
    # leave-one-supertrial-out: every surgeon (so every level) stays in training; the levels' times
    # are far apart, so every held-out trial is classified right
    assert v["loso"]["folds"] == 3 and v["loso"]["accuracy"] == 100.0
    # leave-one-user-out: one surgeon per level, so the held-out level is never in training
    assert v["louo"]["folds"] == 3 and v["louo"]["accuracy"] == 0.0 and v["louo"]["balanced_accuracy"] == 0.0
    assert "action.G1.count" not in v["classifier"]["features"]
    assert "completion_time_s" in v["classifier"]["features"]
    assert "bimanual.handovers" in v["classifier"]["dropped"]  # JIGSAWS arms have no common frame


def test_too_few_rated_executions(task):
    ratings = read_meta(meta_path(task))
    skills = measure_all(jigsaws_executions(task))[:2]
    with pytest.raises(InputFileError, match="validation needs 3"):
        validate(skills, ratings)


@pytest.mark.slow
def test_knot_tying_ratings(shared, tmp_path, capsys):
    folder = shared("jigsaws", "Knot_Tying")
    assert main(["skills", str(folder), "--out", str(tmp_path), "--validate"]) == 0
    printed = capsys.readouterr().out
    v = json.loads((tmp_path / "skills.json").read_text())["validation"]
    assert v["executions"] == 35
    assert v["gaps"] == ["Knot_Tying_G004: in the meta file but no kinematics"]
    # targets from the literature: the best single metric |rho| >= 0.5, LOSO 3-class accuracy >= 80 %
    assert abs(v["best_metric"]["rho"]) >= 0.5 and v["best_metric"]["p"] < 0.01
    assert v["loso"]["folds"] == 5 and v["loso"]["accuracy"] >= 80.0
    assert v["louo"]["folds"] == 8 and 0.0 <= v["louo"]["balanced_accuracy"] <= 100.0
    assert f"accuracy {v['loso']['accuracy']:.1f} %" in printed
    assert f"balanced accuracy {v['louo']['balanced_accuracy']:.1f} %" in printed


def test_command_line_needs_the_meta_file_only_to_validate(tmp_path, capsys):
    folder = write_task(tmp_path / "No_Meta", trials_per_surgeon=1)
    (folder / "meta_file_No_Meta.txt").unlink()
    assert main(["skills", str(folder), "--out", str(tmp_path / "a")]) == 0
    out = json.loads((tmp_path / "a" / "skills.json").read_text())
    assert [e["group"] for e in out["executions"]] == [None] * 3
    assert {e["action_source"] for e in out["executions"]} == {"JIGSAWS transcription"}
    capsys.readouterr()
    assert main(["skills", str(folder), "--out", str(tmp_path / "b"), "--validate"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "meta_file_No_Meta.txt" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "b").exists()
