"""`ringseg clip RECORDING --result result.json (--segment N | --action A | --from T --to T) --out clip.mp4`:
a video of the twin replaying the recording over an identified action (or a span), or ``--gallery DIR``:
one clip per identified segment and an ``index.html`` that plays them grouped by action, offline.

Rendered at 30 fps by PyBullet from ``--view`` (``overview``, the default; ``camera``: the twin's RGB-D
camera as perception sees it, primitive arms; ``psm1``/``psm2``: following that arm's jaws), the time,
the arm and the action burnt into each frame. ``.mp4`` files are MPEG-4 part 2 (OpenCV's ``mp4v``),
``.webm`` files VP8; gallery clips are WebM because Chromium does not play ``mp4v``. Segments are
numbered from 0 in the order of start time (then arm) of the recording's segments in the result.
Nothing is written on a bad input or when interrupted (clips and gallery are renamed into place whole);
an existing ``--out`` clip or a non-empty ``--gallery`` folder is replaced only with ``--overwrite``,
and never an input or its sidecars (:mod:`ringseg.core.output`).
"""

from __future__ import annotations

import argparse
import html
import re
from pathlib import Path

from ringseg.core.errors import ParameterError

#: Frames of a single clip beyond this need ``--max-frames`` (10 minutes at 30 fps).
MAX_FRAMES = 18_000


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recording", help="a ROS 1 .bag, a ROS 2 bag folder, an .mcap, or a .csv trace")
    p.add_argument("--result", required=True, metavar="FILE", help="result.json of `ringseg identify`")
    p.add_argument("--scene", metavar="FILE", help="scene file (default: the recording's .scene.json, else the default scene)")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--segment", type=int, metavar="N", help="the N-th identified segment of the recording (from 0)")
    what.add_argument("--action", metavar="ACTION", help="the first identified segment of this action")
    what.add_argument("--from", dest="start", type=float, metavar="T", help="a span from T s (with --to)")
    what.add_argument("--gallery", metavar="DIR", help="one WebM clip per identified segment and DIR/index.html")
    p.add_argument("--to", dest="end", type=float, metavar="T", help="end of the --from span (s)")
    p.add_argument("--view", default="overview", help="camera, overview (default), psm1 or psm2")
    p.add_argument("--out", metavar="FILE", help="the clip (.mp4 or .webm); not with --gallery")
    p.add_argument("--max-frames", type=int, default=MAX_FRAMES, help=f"refuse longer clips ({MAX_FRAMES} frames)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing --out clip, or the clips and index.html of a --gallery folder")


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_") or "action"


def choose(args: argparse.Namespace, segments, t0: float, t1: float):
    """(start, end, fixed label or None) of the single clip asked for, checked."""
    if args.segment is not None:
        if not 0 <= args.segment < len(segments):
            raise ParameterError("--segment", f"expected 0..{len(segments) - 1} (the recording has {len(segments)} "
                                 f"identified segments), got {args.segment}")
        s = segments[args.segment]
        return s.start, s.end, s
    if args.action is not None:
        hits = [s for s in segments if s.action == args.action]
        if not hits:
            found = sorted({s.action for s in segments})
            raise ParameterError("--action", f"no identified segment of action {args.action!r} (actions: {', '.join(found)})")
        return hits[0].start, hits[0].end, hits[0]
    if args.end is None:
        raise ParameterError("--from", "expected --to T as well")
    if not (t0 <= args.start < args.end <= t1):
        raise ParameterError("--from/--to", f"expected {t0:.3f} <= from < to <= {t1:.3f} s (the recording), "
                             f"got {args.start} .. {args.end}")
    return args.start, args.end, None


def gallery_index(title: str, clips: list[tuple[str, object]]) -> str:
    """The gallery page: for each action (in :data:`ACTIONS` order, then others), its clips as ``<video>``
    tags with relative links (plays from the folder, offline)."""
    from ringseg.core.model import ACTIONS

    by_action: dict[str, list] = {}
    for name, s in clips:
        by_action.setdefault(s.action, []).append((name, s))
    order = [a for a in ACTIONS if a in by_action] + sorted(a for a in by_action if a not in ACTIONS)
    parts = [f"<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>\n"
             "<style>body{font-family:sans-serif;margin:1em}figure{display:inline-block;margin:.5em}"
             "video{width:360px;display:block}</style></head><body>\n"
             f"<h1>{html.escape(title)}</h1>\n"]
    for action in order:
        parts.append(f'<section class="action" data-action="{html.escape(action)}"><h2>{html.escape(action)} '
                     f"({len(by_action[action])})</h2>\n")
        for name, s in by_action[action]:
            parts.append(f'<figure><video src="{html.escape(name)}" controls muted preload="metadata"></video>'
                         f"<figcaption>{html.escape(s.arm)} {s.start:.2f}-{s.end:.2f} s</figcaption></figure>\n")
        parts.append("</section>\n")
    parts.append("</body></html>\n")
    return "".join(parts)


def run(args: argparse.Namespace) -> int:
    from ringseg.cli.replay import _read
    from ringseg.core.atomic import write_text
    from ringseg.core.output import check_output_file, check_output_folder, staged_folder
    from ringseg.core.progress import progress, stage
    from ringseg.io.sidecar import with_sidecars
    from ringseg.io.scene import scene_for_recording
    from twin.clip import ClipRenderer, clip_frames, frame_times, video_fourcc, write_video
    from twin.clip_views import check_view
    from twin.replay import replay
    from viewer.result import read_result
    from viewer.timeline import class_color, labels_at

    if (args.gallery is None) == (args.out is None):
        raise ParameterError("--out", "expected --out FILE for one clip, or --gallery DIR (not both)")
    if args.end is not None and args.start is None:
        raise ParameterError("--to", "expected --from T as well")
    inputs = with_sidecars([args.recording, args.result, args.scene])
    if args.gallery is None:
        video_fourcc(args.out, "--out")
        check_output_file(args.out, inputs=inputs, overwrite=args.overwrite, option="--out")
    else:
        check_output_folder(args.gallery, inputs=inputs, overwrite=args.overwrite, option="--gallery")
    trace = _read(args.recording)
    scene = scene_for_recording(args.recording, args.scene)
    check_view(args.view, scene)
    arms = [a for a in scene.arms if a in trace.arms]
    segments = read_result(args.result, args.recording, all_arms=arms or list(scene.arms))
    colors = {s.action: class_color(s.action) for s in segments}  # actions, or an unsupervised result's groups
    t0, t1 = float(trace.time[0]), float(trace.time[-1])
    if args.gallery is not None:
        folder = Path(args.gallery)
        # a segment shorter than one frame has no clip (the gallery says how many)
        spans = [(s.start, s.end, s) for s in segments if (min(s.end, t1) - max(s.start, t0)) * 30 >= 1 - 1e-9]
        if not spans:
            raise ParameterError("--gallery", "every identified segment is shorter than one frame at 30 fps")
    else:
        spans = [choose(args, segments, t0, t1)]
    times = [frame_times(max(a, t0), min(b, t1)) for a, b, _ in spans]
    for (a, b, _), ts in zip(spans, times):
        if len(ts) > args.max_frames:
            raise ParameterError("--max-frames", f"the clip {a:.2f}-{b:.2f} s has {len(ts)} frames, more than {args.max_frames}")
    stage(f"replaying {len(trace.time)} samples in the twin")
    replayed = replay(trace, scene, progress=True, pivots=False)  # the clip reads the rings; the arms are posed anew
    scene_arms = list(scene.board_from_rcm)

    def labeller(seg):
        if seg is not None:
            return lambda t: [(seg.arm, seg.action)]
        return lambda t: [(a, act) for a, act in labels_at(segments, scene_arms, t).items()]

    with ClipRenderer(trace, scene, replayed, args.view) as renderer:
        if args.gallery is None:
            n = write_video(args.out, progress(clip_frames(renderer, times[0], labeller(spans[0][2]), colors),
                                               desc="frames", total=len(times[0])))
            print(f"wrote {args.out}: {n} frames ({n / 30:.2f} s at 30 fps) of {spans[0][0]:.2f}-{spans[0][1]:.2f} s, "
                  f"view {args.view}")
            return 0
        with staged_folder(folder, overwrite=args.overwrite, option="--gallery") as tmp:
            clips = []
            for k, ((_, _, seg), ts) in enumerate(progress(list(zip(spans, times)), desc="clips", total=len(spans))):
                name = f"{k:03d}_{_slug(seg.action)}_{_slug(seg.arm)}.webm"
                write_video(tmp / name, clip_frames(renderer, ts, labeller(seg), colors))
                clips.append((name, seg))
            # moved into DIR when complete
            write_text(tmp / "index.html", gallery_index(f"{Path(args.recording).name}: identified actions", clips))
    short = len(segments) - len(clips)
    print(f"wrote {folder}/index.html and {len(clips)} clips (view {args.view})"
          + (f"; {short} segments shorter than one frame have none" if short else ""))
    return 0
