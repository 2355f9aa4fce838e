"""One self-contained HTML replay page: meshcat's bundled ``main.min.js`` inlined, no server, no network.

The page holds four blobs: the view model (JSON), the static scene as meshcat commands (each
msgpack-serialised, base64), the animation tracks (one Float32 buffer, base64) and the scripts.
Its own script (the parts in ``assets/``, :data:`SCRIPTS`, inlined in order inside one function so
they share its scope) feeds the commands to ``viewer.handle_command_bytearray`` and then poses the
scene nodes itself from the tracks. A Content-Security-Policy forbids any request.
"""

from __future__ import annotations

import base64
import html
import json
import re
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat
import msgpack
import numpy as np
import umsgpack

from ringseg.core.atomic import write_text
from ringseg.core.model import Segment
from viewer.animation import MAX_FPS, Motion, build_tracks, encode, status_runs
from viewer.perception import Snapshot, overlay
from viewer.scene import (
    ArmModel,
    SceneGeometry,
    arm_spec,
    board_commands,
    environment_commands,
    marker_commands,
    scene_spec,
)
from viewer.timeline import arms_in, build_gallery, build_timeline

ASSETS = Path(__file__).with_name("assets")
#: The parts of the page's own script, by panel, in the order they run.
SCRIPTS = ("util.js", "scene.js", "timeline.js", "overlay.js", "perception.js", "gallery.js", "state.js", "main.js")
MESHCAT_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"


@dataclass(frozen=True)
class PageInput:
    """Everything one page shows.

    Attributes:
        title: shown in the header (a recording's file name; escaped).
        motion: what moves (:class:`viewer.animation.Motion`).
        scene: what is drawn (:class:`viewer.scene.SceneGeometry`).
        arms: URDF models of the arms (may be empty: then only jaw-pivot markers move).
        identified: identified segments (one per arm), or None without a result.
        truth: true segments, or None without labels.
        subtitle: a second header line (e.g. the result file's name).
        fps: animation frame rate (<= 30).
        perception: optional perception snapshots (:mod:`viewer.perception`).
        notes: ``(arm, start, end) -> text`` shown in identified segments' tooltips (distance, fluents).
    """

    title: str
    motion: Motion
    scene: SceneGeometry
    arms: Sequence[ArmModel] = ()
    identified: Sequence[Segment] | None = None
    truth: Sequence[Segment] | None = None
    subtitle: str = ""
    fps: float = MAX_FPS
    perception: Sequence[Snapshot] = ()
    notes: Mapping[tuple[str, float, float], str] | None = None


def _ext_default(obj: Any) -> Any:
    """msgpack fallback for what meshcat's ``lower()`` produces beyond plain types."""
    if isinstance(obj, umsgpack.Ext):
        return msgpack.ExtType(obj.type, obj.data)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot serialise {type(obj).__name__} for meshcat")


def pack_command(cmd: dict[str, Any]) -> bytes:
    """One lowered meshcat command as msgpack bytes (what ``handle_command_bytearray`` decodes)."""
    return msgpack.packb(stable_ids(cmd), default=_ext_default, use_bin_type=True)


def stable_ids(cmd: dict[str, Any]) -> dict[str, Any]:
    """``cmd`` with meshcat's random ``uuid`` values (objects, geometries, materials) replaced by ids
    derived from the command's path and their order in it, so the same page is the same bytes.
    Every reference to an id (an object's ``geometry``, ``material``) follows it."""
    found: list[str] = []

    def collect(obj: Any) -> None:
        if isinstance(obj, dict):
            if isinstance(obj.get("uuid"), str) and obj["uuid"] not in found:
                found.append(obj["uuid"])
            for v in obj.values():
                collect(v)
        elif isinstance(obj, list):
            for v in obj:
                collect(v)

    collect(cmd)
    if not found:
        return cmd
    where = f"{cmd.get('type', '')}:{cmd.get('path', '')}"
    ids = {old: str(uuid.uuid5(uuid.NAMESPACE_URL, f"ringseg:{where}#{k}")) for k, old in enumerate(found)}

    def swap(obj: Any) -> Any:
        if isinstance(obj, dict):
            return {k: swap(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return [swap(v) for v in obj]
        return ids.get(obj, obj) if isinstance(obj, str) else obj

    return swap(cmd)


def script_json(obj: Any) -> str:
    """JSON safe inside ``<script type="application/json">``: no ``<``, ``>``, ``&`` or line separators."""
    text = json.dumps(obj, allow_nan=False, separators=(",", ":"))
    return (text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
            .replace("\u2028", "\\u2028").replace("\u2029", "\\u2029"))


def _finite(obj: Any) -> Any:
    """Replace non-finite floats by None so the model is valid JSON."""
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def build_model(inp: PageInput) -> tuple[dict[str, Any], list[dict[str, Any]], bytes]:
    """(view model, meshcat commands, track bytes) of a page."""
    index, buf = build_tracks(inp.motion, inp.fps)
    arm_names = arms_in([inp.identified, inp.truth], [a.name for a in inp.arms] or list(inp.motion.jaw_pivot))
    commands = environment_commands() + board_commands(inp.scene)
    present = {a.name for a in inp.arms}
    for arm in sorted(set(inp.motion.jaw_pivot) | present):
        commands += marker_commands(arm)
    arms_json = []
    for a in inp.arms:
        commands += a.commands
        arms_json.append(arm_spec(a))
    for arm in sorted(set(inp.motion.jaw_pivot) - present):
        arms_json.append({"name": arm, "root": "", "joints": [], "actuated": [], "links": [],
                          "pivot_link": "", "base": np.eye(4).ravel().tolist()})
    overlay_cmds, overlay_info = overlay(inp.perception) if inp.perception else ([], [])
    commands += overlay_cmds
    model = {
        "title": inp.title,
        "animation": index,
        "arms": arms_json,
        "scene": scene_spec(inp.scene),
        "timeline": build_timeline(arm_names, inp.identified, inp.truth, inp.notes),
        "gallery": build_gallery(inp.identified, inp.truth),
        "perception": overlay_info,
        "ring_status": {c: status_runs(inp.motion.time, st) for c, st in inp.motion.ring_status.items()},
    }
    return _finite(model), commands, buf


_SLOT = re.compile(r"\{\{([A-Z_]+)\}\}")


def app_script() -> str:
    """The page's own script: the parts of :data:`SCRIPTS` in order, inside one strict-mode function."""
    parts = [(ASSETS / name).read_text(encoding="utf-8") for name in SCRIPTS]
    return '(function () {\n"use strict";\n' + "\n".join(parts) + "})();\n"


def render(inp: PageInput) -> str:
    """The page's HTML text."""
    model, commands, buf = build_model(inp)
    values = {
        "TITLE": html.escape(inp.title),
        "SUBTITLE": html.escape(inp.subtitle),
        "CSS": (ASSETS / "app.css").read_text(encoding="utf-8"),
        "MODEL": script_json(model),
        "COMMANDS": script_json([base64.b64encode(pack_command(c)).decode("ascii") for c in commands]),
        "TRACKS": encode(buf),
        "MESHCAT_JS": MESHCAT_JS.read_text(encoding="utf-8").replace("</script", "<\\/script"),
        "APP_JS": app_script().replace("</script", "<\\/script"),
    }
    template = (ASSETS / "page.html").read_text(encoding="utf-8")
    return _SLOT.sub(lambda m: values[m.group(1)], template)


def write_page(path: str | Path, inp: PageInput) -> Path:
    """Write the page to ``path`` atomically; return the path."""
    return write_text(path, render(inp))
