"""The fluent kinds in use, one :class:`~ringseg.fluents.kind.FluentKind` record each, and what every
consumer asks of them: an atom's kind, arm and objects, its text form both ways, the f2 kinds.

At import the registry holds the paper's seven kinds (:data:`ringseg.fluents.rules.PAPER_KINDS`) in the
paper's f2 order: ``at_ring, at_peg, in_hand, on, closed_gripper, at_center``, then ``reachable``
(not in f2), then the kinematic ``holding`` and ``still`` (:mod:`ringseg.fluents.kinematic_rules`,
not in f2). :func:`register` adds a kind after them (an f2 kind takes the next f2 column pair),
:func:`unregister` removes one, :func:`registered` does both around a block. Two kinds may not share an
atom layout or a text form (a layout is a kind's only if no other one can fit the same atom or text).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

from ringseg.core.errors import ParameterError
from ringseg.fluents.kind import AtomForm, FluentKind, arg_type, layouts_overlap
from ringseg.fluents.kinematic_rules import KINEMATIC_KINDS
from ringseg.fluents.rules import PAPER_KINDS

_KINDS: dict[str, FluentKind] = {}
_BY_ATOM: dict[tuple[str, int], list[tuple[FluentKind, AtomForm]]] = {}
_BY_TEXT: dict[tuple[str, int], list[tuple[FluentKind, AtomForm]]] = {}
#: Atoms matched so far (a recording has few distinct atoms, met at every changepoint); cleared when
#: the registry changes.
_MATCHED: dict[tuple, "AtomMatch"] = {}
_SUBJECTS: dict[tuple, tuple[str, str]] = {}


def _reindex() -> None:
    _MATCHED.clear()
    _SUBJECTS.clear()
    _BY_ATOM.clear()
    _BY_TEXT.clear()
    for k in _KINDS.values():
        for f in k.forms:
            _BY_ATOM.setdefault((f.layout[0][1], len(f.layout)), []).append((k, f))
            for toks in f.text_layouts:
                _BY_TEXT.setdefault((toks[0][1], len(toks) - 1), []).append((k, f))


def register(kind: FluentKind) -> None:
    """Add ``kind`` after the kinds registered so far; every consumer follows (its atoms are computed,
    written and read, counted per kind and, when ``kind.in_f2``, given the next f2 column pair).

    Raises:
        ParameterError: the name is taken, or an atom layout or text form of ``kind`` could also fit
            one of another kind (or another of its own forms).
    """
    if not isinstance(kind, FluentKind):
        raise ParameterError("fluent kind", f"expected a FluentKind, got {type(kind).__name__}")
    if kind.name in _KINDS:
        raise ParameterError(f"fluent kind {kind.name!r}", "is registered already")
    placed = [(k.name, f) for k in _KINDS.values() for f in k.forms]
    for i, f in enumerate(kind.forms):
        for other, g in placed + [(kind.name, g) for g in kind.forms[:i]]:
            if layouts_overlap(f.layout, g.layout):
                raise ParameterError(f"fluent kind {kind.name!r}",
                                     f"its atom layout {f.atom} can also be an atom of {other!r} ({g.atom})")
            for a in f.text_layouts:
                if any(layouts_overlap(a, b) for b in g.text_layouts):
                    raise ParameterError(f"fluent kind {kind.name!r}",
                                         f"a text form of {f.atom} can also be read as {other!r} ({g.atom})")
    _KINDS[kind.name] = kind
    _reindex()


def unregister(name: str) -> FluentKind:
    """Remove the kind ``name`` and return it (:class:`ParameterError` if there is none)."""
    if name not in _KINDS:
        raise ParameterError("fluent kind", f"{name!r} is not registered (kinds: {', '.join(_KINDS)})")
    kind = _KINDS.pop(name)
    _reindex()
    return kind


@contextmanager
def registered(*kinds: FluentKind) -> Iterator[None]:
    """Register ``kinds`` for the duration of a ``with`` block, then remove them."""
    done: list[str] = []
    try:
        for k in kinds:
            register(k)
            done.append(k.name)
        yield
    finally:
        for name in reversed(done):
            unregister(name)


def kinds() -> tuple[FluentKind, ...]:
    """The registered kinds in registration order."""
    return tuple(_KINDS.values())


def f2_kinds() -> tuple[FluentKind, ...]:
    """The kinds of f2, in f2 column-pair order."""
    return tuple(k for k in _KINDS.values() if k.in_f2)


def fluent_kind(name: str) -> FluentKind:
    """The registered kind ``name`` (:class:`ParameterError` if there is none)."""
    if name not in _KINDS:
        raise ParameterError("fluent kind", f"{name!r} is not registered (kinds: {', '.join(_KINDS)})")
    return _KINDS[name]


class KindNames(Sequence[str]):
    """The names of the registered kinds (only the f2 kinds with ``f2_only``), in registration
    order, read from the registry at each use (a tuple-like view that follows :func:`register`)."""

    def __init__(self, f2_only: bool):
        self._f2_only = f2_only

    def _names(self) -> tuple[str, ...]:
        return tuple(k.name for k in (f2_kinds() if self._f2_only else kinds()))

    def __getitem__(self, i):  # type: ignore[override]
        return self._names()[i]

    def __len__(self) -> int:
        return len(self._names())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Sequence) and tuple(self) == tuple(other)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return repr(self._names())


#: All fluent kinds, in registration order (the paper's: its f2 order, then ``reachable``).
FLUENT_KINDS: Sequence[str] = KindNames(f2_only=False)
#: The f2 kinds, in f2 column order (the paper's six first; ``reachable`` is not one).
F2_KINDS: Sequence[str] = KindNames(f2_only=True)


@dataclass(frozen=True)
class AtomMatch:
    """An atom read through its kind: the ``kind``, the ``form`` it has, ``values`` placeholder -> value."""

    kind: FluentKind
    form: AtomForm
    values: Mapping[str, str]

    @property
    def arm(self) -> str | None:
        """The ``{arm}`` value, None when the atom has none."""
        return self.values.get("arm")

    @property
    def arms(self) -> tuple[str, ...]:
        """Every arm the atom names, in atom order."""
        return tuple(self.values[p] for p in self.form.placeholders if arg_type(p).name == "arm")

    @property
    def objects(self) -> tuple[str, ...]:
        """The objects the atom is about, ``"ring:red"``, ``"peg:grey1"``, in atom order."""
        return tuple(f"{arg_type(p).name}:{self.values[p]}" for p in self.form.placeholders
                     if arg_type(p).is_object)


def match_atom(atom: tuple) -> AtomMatch:
    """The registered kind and form of ``atom`` (:class:`ParameterError` for an unknown atom)."""
    if isinstance(atom, tuple) and atom:
        if (found := _MATCHED.get(atom)) is not None:
            return found
        for kind, form in _BY_ATOM.get((atom[0], len(atom)), ()):
            values = form.match(atom)
            if values is not None:
                _MATCHED[atom] = AtomMatch(kind, form, values)
                return _MATCHED[atom]
    raise ParameterError("atom", f"unknown fluent atom {atom!r} (kinds: {', '.join(_KINDS)})")


def atom_subject(atom: tuple) -> tuple[str, str]:
    """(kind name, subject value) of ``atom``: what f2 counts (``FluentKind.subject``; "" when the
    kind has none). Memoised with the matches."""
    key = ("subject",) + atom
    if (found := _SUBJECTS.get(key)) is None:
        m = match_atom(atom)
        found = _SUBJECTS[key] = (m.kind.name, m.values.get(m.kind.subject, ""))
    return found


def atom_kind(atom: tuple) -> str:
    """The kind of an atom: ``("at", "PSM1", "ring", "red") -> "at_ring"``."""
    return match_atom(atom).kind.name


def atom_objects(atom: tuple) -> tuple[str, ...]:
    """The object ids an atom is about: ``("on", "red", "grey1") -> ("ring:red", "peg:grey1")``."""
    return match_atom(atom).objects


def format_atom(atom: tuple) -> str:
    """The atom's written text form (the authors' format): ``at(psm1,ring,red)``,
    ``on(ring,red,peg,grey)``, ``closed_gripper(psm2)``, ``at(psm1,center)``, ``reachable(psm1,peg,grey)``."""
    m = match_atom(atom)
    return m.form.write(m.values)


def atom_from_term(head: str, args: list[str]) -> tuple | None:
    """The atom of a text term ``head(args)`` in any registered text form (the written one or an
    alias such as the authors' ``placed(ring,red,peg,white2)`` -> ``("on", "red", "grey1")``);
    None when no form fits."""
    for _, form in _BY_TEXT.get((head, 0 if args == [""] else len(args)), ()):
        values = form.read(head, args)
        if values is not None:
            return form.build(values)
    return None


for _kind in PAPER_KINDS + KINEMATIC_KINDS:
    register(_kind)
