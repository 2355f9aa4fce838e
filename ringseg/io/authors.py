"""Reader of the authors' pre-cut segments (``coeffs.npy`` + ``fluents.txt``, see ../shared/data/README.md).

``coeffs.npy``: (N, 96) floats, per feature 6 polynomial coefficients, highest degree first, already
arm-ordered (an idle arm is zeros). ``fluents.txt``: blocks ``TIMESTEP i``, one per segment, each
listing the atoms holding at the segment's start and, last, the segment's true action.

The atoms are translated into ``docs/conventions.md`` tuples by the fluent kinds' text forms
(:mod:`ringseg.fluents.rules`): ``placed(ring,C1,peg,C2)`` -> ``("on", C1, peg)``, ``at(psm1,center)``
-> ``("at_center", "PSM1")``, arms upper-cased, the authors' grey pegs ``white1..white4`` ->
``grey0..grey3``.

The segments carry no times; their features (f3, estimated durations) are derived from the
coefficients by :mod:`ringseg.identify.precut`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ringseg.core.errors import InputFileError
from ringseg.core.model import AuthorsSegments
from ringseg.fluents.kind import split_term
from ringseg.fluents.registry import atom_from_term

_ACTION_HEADS = {"move", "grasp", "extract", "release"}


def parse_atom(text: str, where: str) -> tuple:
    """One atom of ``fluents.txt`` -> a conventions tuple, in any text form of the registered fluent
    kinds (:func:`ringseg.fluents.registry.atom_from_term`); :class:`InputFileError` otherwise."""
    term = split_term(text)
    if term is None:
        raise InputFileError(where, f"expected an atom like at(psm1,ring,red), got {text!r}")
    atom = atom_from_term(*term)
    if atom is None:
        raise InputFileError(where, f"unknown fluent atom {text!r}")
    return atom


def parse_action(text: str, where: str) -> tuple[str, str]:
    """An action term -> (action id, arm): ``move(psm1,ring,red)`` -> ``("move_ring", "PSM1")``."""
    term = split_term(text)
    if term is None or term[0] not in _ACTION_HEADS:
        raise InputFileError(where, f"expected the segment's action (move/grasp/extract/release) as "
                             f"the block's last line, got {text!r}")
    head, args = term
    arm = args[0].upper()
    if head == "move":
        if len(args) < 2 or args[1] not in ("ring", "peg", "center"):
            raise InputFileError(where, f"move needs ring, peg or center as its object, got {text!r}")
        return f"move_{args[1]}", arm
    return head, arm


def read_authors_segments(folder: str | Path) -> AuthorsSegments:
    """Read ``folder/coeffs.npy`` and ``folder/fluents.txt``; errors name the file and line."""
    folder = Path(folder)
    cpath, fpath = folder / "coeffs.npy", folder / "fluents.txt"
    for p in (cpath, fpath):
        if not p.is_file():
            raise InputFileError(p, "missing: a folder of pre-cut segments needs coeffs.npy and fluents.txt")
    try:
        coeffs = np.load(cpath, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise InputFileError(cpath, f"not a numpy array file ({exc})") from None
    if coeffs.ndim != 2 or coeffs.shape[1] != 96 or not np.issubdtype(coeffs.dtype, np.floating):
        raise InputFileError(cpath, f"expected a float array (segments x 96), got {coeffs.dtype} {coeffs.shape}")
    if not np.isfinite(coeffs).all():
        raise InputFileError(cpath, "holds NaN or infinite coefficients")
    blocks: list[list[tuple[int, str]]] = []
    for lineno, line in enumerate(fpath.read_text(encoding="utf-8").splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        if line.startswith("TIMESTEP"):
            blocks.append([])
        elif not blocks:
            raise InputFileError(f"{fpath}:{lineno}", "expected a TIMESTEP line first")
        else:
            blocks[-1].append((lineno, line))
    if len(blocks) != len(coeffs):
        raise InputFileError(fpath, f"{len(blocks)} TIMESTEP blocks but coeffs.npy has {len(coeffs)} segments")
    atoms, actions, arms, raw = [], [], [], []
    for i, block in enumerate(blocks):
        if not block:
            raise InputFileError(fpath, f"TIMESTEP block {i + 1} is empty (its last line must be the action)")
        lineno, last = block[-1]
        action, arm = parse_action(last, f"{fpath}:{lineno}")
        atoms.append(frozenset(parse_atom(t, f"{fpath}:{n}") for n, t in block[:-1]))
        actions.append(action)
        arms.append(arm)
        raw.append(last)
    return AuthorsSegments(folder, coeffs.reshape(-1, 16, 6), tuple(atoms), tuple(actions), tuple(arms), tuple(raw))
