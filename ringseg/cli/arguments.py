"""Argument types shared by the subcommands: values are checked while parsing, before any work."""

from __future__ import annotations

import argparse
import math


def non_negative_int(text: str) -> int:
    """An integer >= 0 (seeds, counts)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {value}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (seconds, rates, frequencies)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text}")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1 (worker counts)."""
    value = non_negative_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {value}")
    return value


def add_batch_arguments(p: argparse.ArgumentParser, ship: bool = True) -> None:
    """``--workers``, ``--scheduler`` (and ``--ship``) of the commands that take many recordings
    (:mod:`ringseg.batch`)."""
    g = p.add_argument_group("many recordings at once (Dask)")
    g.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="local worker processes, one recording each at a time (default: one per core, "
                        "$RINGSEG_WORKERS; 1: in this process, no cluster)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on the Dask cluster whose scheduler is at ADDRESS (tcp://host:port) instead")
    if ship:
        g.add_argument("--ship", action="store_true",
                       help="with --scheduler: send each recording's bytes to its worker (default: workers "
                            "read the recordings' paths, which they must share)")


def add_overwrite(p: argparse.ArgumentParser, what: str) -> None:
    """The ``--overwrite`` flag of a command whose outputs are ``what`` (the rule is
    :mod:`ringseg.core.output`'s: without it an existing output is refused)."""
    p.add_argument("--overwrite", action="store_true", help=f"replace {what} if it exists")
