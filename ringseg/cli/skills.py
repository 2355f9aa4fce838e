"""`ringseg skills PATH... [--reference PATH...] [--result result.json] --out DIR [--validate]`:
motion and action metrics per execution against a reference group (``DIR/skills.json``,
``DIR/skills.html``); with ``--validate``, the metrics against JIGSAWS' expert ratings."""

from __future__ import annotations

import argparse
from pathlib import Path

from ringseg.cli.arguments import add_batch_arguments, add_overwrite


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="recordings, dataset folders (manifest.json) or JIGSAWS task folders")
    p.add_argument("--reference", nargs="+", metavar="PATH", default=None,
                   help="the reference group, as PATH (default: the executions are compared with each other)")
    p.add_argument("--result", default=None, metavar="RESULT",
                   help="result.json of ringseg identify: its actions replace the labels of the recordings it names")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for skills.json and skills.html")
    add_overwrite(p, "DIR/skills.json and DIR/skills.html")
    p.add_argument("--validate", action="store_true",
                   help="JIGSAWS task folders: correlate the metrics with the GRS ratings and classify N/I/E "
                        "(leave-one-supertrial-out and leave-one-user-out)")
    add_batch_arguments(p, ship=False)


def _load(paths: list[str], option: str, need_ratings: bool = False) -> tuple[list, dict, bool]:
    """Executions of PATHs, the JIGSAWS ratings found (trial -> Rating) and whether any PATH is a
    JIGSAWS folder. A folder's missing or bad meta file is an error only when ``need_ratings``."""
    from ringseg.io.inputs import input_kind
    from ringseg.core.errors import InputFileError
    from ringseg.skills import inputs
    from ringseg.skills.validate import meta_path, read_meta

    out, ratings, jigsaws = [], {}, False
    for p in map(Path, paths):
        kind = input_kind(p)
        if kind == "dataset":
            out.extend(inputs.dataset_executions(p))
        elif kind == "jigsaws":
            jigsaws = True
            try:
                found = read_meta(meta_path(p))
            except InputFileError:
                if need_ratings:
                    raise
                found = {}  # no ratings: the trials have no group
            ratings.update(found)
            out.extend(inputs.jigsaws_executions(p, {t: r.skill for t, r in found.items()}))
        elif kind == "authors":
            raise InputFileError(f"{option} {p}", "pre-cut segments (coefficients) have no kinematics to measure")
        else:
            out.append(inputs.recording_execution(p))
    return out, ratings, jigsaws


def run(args: argparse.Namespace) -> int:
    from ringseg.batch import mapper
    from ringseg.core.atomic import write_json, write_text
    from ringseg.core.errors import ParameterError
    from ringseg.core.output import check_output_folder, staged_folder
    from ringseg.io.sidecar import with_sidecars
    from ringseg.skills import inputs
    from ringseg.skills.compare import compare
    from ringseg.skills.html import render_page
    from ringseg.skills.measure import measure_all
    from ringseg.skills.output import skills_json
    from ringseg.skills.validate import summary_lines, validate

    check_output_folder(args.out, inputs=with_sidecars([*args.paths, *(args.reference or ()), args.result]),
                        overwrite=args.overwrite)
    executions, ratings, jigsaws = _load(args.paths, "PATH", need_ratings=args.validate)
    if args.validate and not jigsaws:
        raise ParameterError("--validate", "needs a JIGSAWS task folder among PATH (with its meta_file_<Task>.txt)")
    reference = _load(args.reference, "--reference")[0] if args.reference is not None else None
    everyone = executions + (reference or [])
    if args.result is not None:
        everyone = inputs.with_result(everyone, inputs.read_result_segments(args.result))
    everyone = inputs.unique_names(everyone)
    measured = measure_all(everyone, map_=mapper(args.workers, args.scheduler, "skills"))
    ours, ref = measured[:len(executions)], (measured[len(executions):] if reference is not None else None)
    comparison = compare(ours, ref)
    validation = validate(ours, ratings) if args.validate else None
    notes = [f"{len(ours)} executions; actions from: {', '.join(sorted({s.action_source for s in ours}))}.",
             "Metric definitions, thresholds and sources: docs/skills.md."]
    page = render_page("ringseg skills: motion and action metrics", ours, ref, validation, notes, comparison)
    out = Path(args.out)
    with staged_folder(out, overwrite=args.overwrite) as tmp:  # both files, or neither
        write_json(tmp / "skills.json", skills_json(ours, comparison, validation))
        write_text(tmp / "skills.html", page)
    for s, words in zip(ours, comparison.deviations):
        t = s.metrics.get("completion_time_s")
        print(f"{s.name}: {'' if t is None else f'{t:.1f} s; '}" + ("; ".join(words) or "no deviation computed"))
    if validation is not None:
        print("\n".join(summary_lines(validation)))
    print(f"-> {out / 'skills.json'}, {out / 'skills.html'}")
    return 0
