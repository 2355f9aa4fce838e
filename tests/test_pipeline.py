"""The whole identification on in-memory traces with a scripted fluent source, result.json and evaluate."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from ringseg.cli import main
from ringseg.core.errors import ParameterError
from ringseg.core.model import ArmTrace, Segment, Trace, feature_names
from ringseg.evaluation.evaluate import evaluate
from ringseg.identify.params import IdentifyParams
from ringseg.identify.pipeline import identify
from ringseg.identify.segmentation import SegmentationParams
from ringseg.io.result import result_json

RATE = 100.0
OPEN, CLOSED = 0.8, 0.1

# (action, duration s, target xyz of PSM1 or None, jaw at the end)
SCRIPT = [("move_ring", 3.0, (0.04, 0.03, 0.02), OPEN), ("grasp", 1.2, None, CLOSED),
          ("move_peg", 3.0, (-0.03, 0.05, 0.05), CLOSED), ("release", 1.2, None, OPEN),
          ("move_ring", 3.0, (0.02, -0.02, 0.02), OPEN), ("grasp", 1.2, None, CLOSED),
          ("move_peg", 3.0, (-0.04, 0.00, 0.05), CLOSED), ("release", 1.2, None, OPEN)]


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def scripted_trace(seed: int, scale: float = 1.0):
    """PSM1 runs SCRIPT after 1.5 s of rest; PSM2 rests. Returns (trace, fluents_at)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 1.5 + sum(s[1] * scale for s in SCRIPT) + 1.5, 1.0 / RATE)
    pos = np.zeros((len(t), 3)) + (0.0, 0.0, 0.06)
    jaw = np.full(len(t), OPEN)
    segs, atoms = [], []
    t0, p, j = 1.5, np.array([0.0, 0.0, 0.06]), OPEN
    held = False
    for action, dur, target, jaw_end in SCRIPT:
        dur *= scale
        t1 = t0 + dur
        m = t >= t0
        s = smoothstep((t[m] - t0) / dur)[:, None]
        q = p if target is None else np.asarray(target) + rng.normal(0, 0.003, 3)
        pos[m] = p + (q - p) * s
        jaw[m] = j + (jaw_end - j) * s[:, 0]
        fl = {("closed_gripper", "PSM1")} if j < np.pi / 8 else set()
        if action in ("grasp",):
            fl |= {("at", "PSM1", "ring", "red")}
        if held:
            fl |= {("in_hand", "PSM1", "ring", "red")}
        if action == "release":
            fl |= {("at", "PSM1", "peg", "red")}
        segs.append(Segment(t0, t1, "PSM1", action))
        atoms.append((t0, frozenset(fl | {("on", "blue", "grey0")})))
        held = action == "grasp" or (held and action != "release")
        t0, p, j = t1, q, jaw_end
    atoms.append((t0, frozenset({("on", "blue", "grey0"), ("on", "red", "red")})))  # the final rest
    pos += rng.normal(0, 2e-5, pos.shape)
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    arms = {"PSM1": ArmTrace("PSM1", jaw=jaw, position=pos, orientation=quat),
            "PSM2": ArmTrace("PSM2", jaw=np.full(len(t), OPEN) + rng.normal(0, 1e-4, len(t)),
                             position=np.tile([0.0, -0.05, 0.06], (len(t), 1)) + rng.normal(0, 2e-5, (len(t), 3)),
                             orientation=quat.copy())}
    starts = np.array([a for a, _ in atoms])
    rest = frozenset({("on", "blue", "grey0")})

    def fluents_at(x: float):
        i = int(np.searchsorted(starts, x + 0.35, side="right")) - 1  # changepoints come a little early
        return rest if i < 0 else atoms[i][1]

    return Trace(time=t, arms=arms, segments=tuple(segs)), fluents_at


@pytest.fixture(scope="module")
def dataset():
    pairs = [scripted_trace(s, scale) for s, scale in [(0, 1.0), (1, 1.15), (2, 0.9)]]
    return [p[0] for p in pairs], [p[1] for p in pairs]


def test_identify_prototype_finds_and_names_the_scripted_actions(dataset):
    traces, sources = dataset
    ident = identify(traces, sources, IdentifyParams(mode="prototype"), names=["a", "b", "c"])
    ev = evaluate(ident)
    assert ev["segments"]["true"] == 24
    assert 24 <= ev["segments"]["found"] <= 30       # + the rests at both ends
    assert ev["matching_score"]["average"] > 85.0
    assert ev["boundary"]["recall"] > 85.0
    assert ev["classification"]["ours"]["average"]["f1"] > 80.0
    assert set(ev["f1_at"]) == {"10", "25", "50"}
    assert ev["timing_ms"]["identify_median"] > 0
    res = result_json(ident, "truth")
    assert res["mode"] == "prototype" and res["frames"] == "truth"
    assert "seed" in res["labels_used"]
    s0 = res["segments"][1]
    assert set(s0) == {"recording", "start", "end", "arms", "action", "distance", "fluents", "cut"}
    for rec in ("a", "b", "c"):  # why each segment starts where it does
        rows = [s for s in res["segments"] if s["recording"] == rec]
        assert rows[0]["cut"] is None and all(s["cut"]["features"] for s in rows[1:])
        assert all(f in feature_names() for s in rows[1:] for f in s["cut"]["features"])
        # after the first changepoint, each one is kept because a fluent changed (Algorithm 1's filter)
        assert all(s["cut"]["fluents_gained"] or s["cut"]["fluents_lost"] for s in rows[2:])
    moves = [s for s in res["segments"] if s["action"] == "move_ring" and s["arms"]]
    assert moves and all(s["arms"] == ["PSM1"] for s in moves)
    assert res["segments"][0]["arms"] == []   # the rest before the first action: no arm acts
    assert all(isinstance(f, str) for s in res["segments"] if s["fluents"] for f in s["fluents"])
    json.dumps(res, allow_nan=False)


def test_unsupervised_uses_no_labels_and_names_groups_at_evaluation(dataset):
    traces, sources = dataset
    ident = identify(traces, sources, IdentifyParams(mode="unsupervised"))
    res = result_json(ident, "truth")
    assert all("group" in s for s in res["segments"])
    groups = {s["group"] for s in res["segments"]}
    assert len(groups) <= 6
    # removing the labels does not change the groups: they never saw a label
    bare = [Trace(time=t.time, arms=t.arms) for t in traces]
    again = identify(bare, sources, IdentifyParams(mode="unsupervised"))
    assert again.ours.groups == ident.ours.groups


@pytest.mark.parametrize("seeds", ["medoid", "first"])
def test_prototype_reads_only_the_reference_executions_labels(dataset, seeds):
    traces, sources = dataset
    params = IdentifyParams(mode="prototype", seeds=seeds)
    ident = identify(traces, sources, params)
    # scramble the labels of the other executions: nothing that prototype mode outputs changes
    names = sorted({s.action for s in traces[0].segments})
    scrambled = [traces[0]] + [replace(t, segments=tuple(replace(s, action=names[(i * 5) % len(names)])
                                                           for i, s in enumerate(t.segments)))
                               for t in traces[1:]]
    again = identify(scrambled, sources, params)
    assert again.ours.seeds == ident.ours.seeds
    assert again.ours.labels == ident.ours.labels
    assert all(j < len(ident.traces[0].bounds) for j in ident.ours.seeds.values())
    with pytest.raises(ParameterError, match="seeds"):
        IdentifyParams(seeds="best").check()


def test_prototype_without_reference_labels_is_refused(dataset):
    traces, sources = dataset
    bare = [Trace(time=t.time, arms=t.arms) for t in traces]
    with pytest.raises(ParameterError, match="reference"):
        identify(bare, sources, IdentifyParams(mode="prototype"))


def test_cli_evaluates_the_authors_segments(tmp_path, shared):
    root = shared("ring_transfer_segments")
    out = tmp_path / "ev.json"
    rc = main(["evaluate", str(root / "full"), str(root / "blue_red"), "--json", str(out)])
    assert rc == 0
    ev = json.loads(out.read_text())
    assert ev["segments"] == {"found": 51, "true": 51}
    assert ev["classification"]["ours"]["average"]["f1"] > ev["classification"]["f1_only"]["average"]["f1"]
    assert ev["matching_score"] is None and ev["boundary"] is None


def test_cli_bad_input_exits_2(tmp_path, capsys):
    rc = main(["evaluate", str(tmp_path / "nothing"), "--json", str(tmp_path / "x.json")])
    assert rc == 2
    assert "error:" in capsys.readouterr().err
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "manifest.json").write_text("{\"recordings\": []}")
    assert main(["evaluate", str(tmp_path / "m"), "--json", str(tmp_path / "x.json")]) == 2
    assert not (tmp_path / "x.json").exists()


def test_cli_identify_writes_result_json(tmp_path, shared):
    root = shared("ring_transfer_segments")
    out = tmp_path / "result.json"
    assert main(["identify", str(root / "blue_red"), str(root / "full"), "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["mode"] == "prototype" and res["frames"] == "none"
    assert len(res["segments"]) == 51
    assert {s["action"] for s in res["segments"]} <= {"move_ring", "move_peg", "move_center", "grasp",
                                                      "extract", "release"}
    assert res["parameters"]["segmentation"]["alpha"] == 0.2
    assert res["seeds"]["release"]["recording"].endswith("blue_red")   # the first PATH is the reference


def test_tables_print_ours_beside_the_papers_numbers_and_plot(tmp_path):
    from ringseg.evaluation.tables import (
        PAPER_CLASSIFICATION,
        plot_results,
        print_tables,
    )

    per = {a: {"precision": 50.0, "recall": 40.0, "f1": 44.44} for a in
           ("move_ring", "move_peg", "move_center", "grasp", "extract", "release", "average")}
    result = {"matching_score": {"move_ring": 90.0, "average": 90.0},
              "classification": {"ours": per, "f1_only": per}, "segments": {"found": 10, "true": 12},
              "edit_score": 55.5, "f1_at": {"10": 1.0, "25": 2.0, "50": 3.0},
              "boundary": {"precision": 1.0, "recall": 2.0, "f1": 1.33, "tolerance_s": 0.5},
              "timing_ms": {"identify_median": 12.3}}
    text = print_tables(result, "test-a")
    assert "84.79" in text and "58.68" in text and "23.93" in text     # the paper's averages
    assert f"{PAPER_CLASSIFICATION['test-a']['ours']['grasp']['f1']:.2f}" in text
    assert "segments found / true: 10 / 12" in text and "edit score: 55.50" in text
    assert "Paper test-a (%)" in text and "60.30" in text and "57.32" in text   # the paper's own Pr, Rec
    png = tmp_path / "fig.png"
    plot_results(result, str(png), "test-a")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_identify_a_real_dvrk_bag_without_labels(tmp_path, shared):
    bag = shared("dvrk", "pitch_exp_traj_01_test_cropped.bag")
    out = tmp_path / "result.json"
    assert main(["identify", str(bag), "--mode", "unsupervised", "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    segs = res["segments"]
    assert len(segs) >= 5 and segs[0]["start"] == 0.0
    assert all(a["end"] == b["start"] for a, b in zip(segs, segs[1:]))
    assert {a for s in segs for a in s["arms"]} <= {"PSM2"}   # the only arm of the recording
    assert all(s["action"].startswith("group") and s["fluents"] is None for s in segs)
    # prototype mode asked for needs the reference execution's labels: a clear error, nothing written;
    # not asked for, nothing labelled: unsupervised, as above
    out2 = tmp_path / "r2.json"
    assert main(["identify", str(bag), "--mode", "prototype", "--out", str(out2)]) == 2 and not out2.exists()
    assert main(["identify", str(bag), "--out", str(out2)]) == 0
    assert json.loads(out2.read_text())["segments"] == segs


def _flat(params: IdentifyParams) -> dict:
    d = params.to_dict()
    out = {f"segmentation.{k}": v for k, v in d.pop("segmentation").items()}
    out.update({f"features.{k}": v for k, v in d.pop("features").items()})
    return {**out, **d}


def _differ(a: IdentifyParams, b: IdentifyParams) -> set[str]:
    fa, fb = _flat(a), _flat(b)
    return {k for k in fa if fa[k] != fb[k]}


def test_for_inputs_decides_from_the_inputs_and_keeps_the_users_changes():
    plain = IdentifyParams.for_inputs()
    assert (plain.split, plain.group_distance) == ("none", "mixed")  # kinematics only: f3 alone would be short's
    seen = IdentifyParams.for_inputs(kind="dataset", frames="twin")
    assert _differ(plain, seen) == {"split", "group_distance", "segmentation.anchors", "sequence"}  # no camera: jaw anchors, the sequence prior
    assert (seen.split, seen.group_distance) == ("auto", "boolean")
    assert seen == IdentifyParams()  # with fluents: the dataclasses' defaults
    authors = IdentifyParams.for_inputs(kind="authors")  # pre-cut segments carry fluents
    assert (authors.split, authors.group_distance) == ("auto", "boolean")
    jig = IdentifyParams.for_inputs(kind="jigsaws", n_classes=10)
    assert _differ(plain, jig) == {"segmentation.tracks", "n_clusters_long", "n_clusters_short"}
    assert (jig.segmentation.tracks, jig.n_clusters_long, jig.n_clusters_short) == ("joint", 10, 0)
    mine = IdentifyParams.for_inputs(kind="jigsaws", n_classes=10, tracks="apart", split=2.5, alpha=0.3,
                                     f3_tolerance=0.1, mode="unsupervised", n_clusters_short=2, reference=None)
    assert _differ(jig, mine) == {"segmentation.tracks", "split", "segmentation.alpha", "features.f3_tolerance",
                                  "mode", "n_clusters_short"}
    assert (mine.segmentation.alpha, mine.features.f3_tolerance, mine.n_clusters_short) == (0.3, 0.1, 2)
    # the speed gate needs motion placement: another placement turns its default off, an explicit gate is refused
    assert plain.segmentation.speed_gate == SegmentationParams().speed_gate > 0
    assert IdentifyParams.for_inputs(placement="peak").segmentation.speed_gate == 0.0
    assert IdentifyParams.for_inputs(speed_gate=0.0).segmentation.speed_gate == 0.0
    with pytest.raises(ParameterError, match="speed_gate: keeps peaks placed where the tool is slow"):
        IdentifyParams.for_inputs(placement="peak", speed_gate=0.4)


@pytest.mark.parametrize("kw, where", [({"kind": "bag"}, "kind"), ({"frames": "video"}, "frames"),
                                       ({"preset": "fast"}, "preset"), ({"penalty": 0.6}, "penalty"),
                                       ({"segmentation": SegmentationParams()}, "segmentation"),
                                       ({"alpha": 2.0}, "alpha"), ({"split": "sometimes"}, "split"),
                                       ({"split": -1.0}, "split"), ({"group_distance": "cosine"}, "group_distance")])
def test_for_inputs_refuses_unknown_names_and_bad_values(kw, where):
    with pytest.raises(ParameterError, match=f"^{where}: "):
        IdentifyParams.for_inputs(**kw)


def test_paper_preset_is_the_papers_literal_reading(dataset):
    for frames in ("none", "truth"):
        ours, paper = IdentifyParams.for_inputs(frames=frames), IdentifyParams.for_inputs(frames=frames, preset="paper")
        assert _differ(ours, paper) == {"segmentation.placement", "segmentation.spacing", "segmentation.speed_gate",
                                        "seeds"} | ({"segmentation.anchors", "sequence"} if frames == "none" else set())
        assert (paper.segmentation.placement, paper.segmentation.spacing, paper.segmentation.speed_gate,
                paper.seeds) == ("peak", "strongest", 0.0, "first")
    traces, sources = dataset
    runs = {p: identify(traces, sources, IdentifyParams.for_inputs(kind="dataset", frames="truth", preset=p))
            for p in ("default", "paper")}
    bounds = {p: [b for t in r.traces for b in t.bounds] for p, r in runs.items()}
    assert bounds["default"] != bounds["paper"]
    ev = evaluate(runs["paper"])
    assert ev["segments"]["true"] == 24 and ev["segments"]["found"] >= 20
    assert ev["classification"]["ours"]["average"]["f1"] > 50.0


def _identification_options(capsys, monkeypatch, command: str) -> dict[str, str]:
    """option -> its entry in ``ringseg COMMAND --help`` (the option, its metavar and its help)."""
    monkeypatch.setenv("COLUMNS", "1000")
    with pytest.raises(SystemExit):
        main([command, "--help"])
    entries: dict[str, str] = {}
    current = None
    for line in capsys.readouterr().out.splitlines():
        if line.startswith("  -"):
            current = line.split()[0].rstrip(",")
            entries[current] = line.strip()
        elif line.startswith("    ") and current:
            entries[current] += " " + line.strip()
        else:
            current = None
    inputs = ("--columns", "--rate", "--label-map", "--scene")  # where and how the inputs are read, not identification
    batch = ("--workers", "--scheduler", "--ship")  # how many recordings are run, not identification
    return {k: v for k, v in entries.items()
            if k not in ("-h", "--debug", "--out", "--json", "--overwrite", *inputs, *batch)}


def test_identify_help_shows_few_options_each_with_its_default(capsys, monkeypatch):
    import argparse

    from ringseg.cli.identify import add_identification_arguments

    shown = _identification_options(capsys, monkeypatch, "identify")
    assert 6 <= len(shown) <= 10
    assert all(h.rstrip().endswith(")") and "(default: " in h for h in shown.values()), shown
    ap = argparse.ArgumentParser()
    add_identification_arguments(ap)
    for action in ap._actions:
        if action.option_strings and action.default is not None and action.dest != "help":
            assert f"(default: {action.default})" in shown[action.option_strings[0]]
    s = SegmentationParams()
    assert {ap.get_default(k) for k in ("alpha", "cutoff_hz", "window", "min_spacing")} == \
        {s.alpha, s.cutoff_hz, s.savgol_window, s.min_spacing_s}
    evaluate_own = {"--paper", "--tolerance", "--plot"}
    assert set(_identification_options(capsys, monkeypatch, "evaluate")) - evaluate_own == set(shown)


def test_preset_paper_reaches_the_parameters_from_the_command_line(tmp_path):
    import argparse

    from ringseg.cli.identify import add_identification_arguments, params_from_args
    from ringseg.io import write_recording

    ap = argparse.ArgumentParser()
    add_identification_arguments(ap)
    assert params_from_args(ap.parse_args(["--preset", "paper"])) == IdentifyParams.for_inputs(preset="paper")
    assert params_from_args(ap.parse_args(["--split", "1.5"])).split == 1.5
    trace, _ = scripted_trace(0)
    bag = write_recording(trace, tmp_path / "run.bag")
    rows = {}
    for preset in ("default", "paper"):
        out = tmp_path / f"{preset}.json"
        assert main(["identify", str(bag), "--preset", preset, "--out", str(out)]) == 0
        res = json.loads(out.read_text())
        rows[preset] = [(r["start"], r["end"]) for r in res["segments"]]
        assert res["parameters"]["segmentation"]["placement"] == ("peak" if preset == "paper" else "motion")
    assert rows["default"] != rows["paper"]


def test_bad_options_are_refused_before_the_recording_is_read(tmp_path, capsys):
    bag = tmp_path / "run.bag"
    bag.write_bytes(b"")
    for option, value, said in (("--alpha", "-1", "alpha: expected 0 < alpha < 1"),
                                ("--split", "maybe", "--split: expected auto, seed")):
        assert main(["identify", str(bag), option, value, "--out", str(tmp_path / "r.json")]) == 2
        assert said in capsys.readouterr().err
    assert not (tmp_path / "r.json").exists()
