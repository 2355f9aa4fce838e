"""Options shared by the commands that read a recording: how to read a kinematics table."""

from __future__ import annotations

import argparse
from typing import Any

from ringseg.cli.arguments import positive_float


def add_table_arguments(p: argparse.ArgumentParser) -> None:
    """``--columns MAP``, ``--rate HZ``, ``--label-map FILE`` (see :mod:`ringseg.io.table`)."""
    g = p.add_argument_group("kinematics tables")
    g.add_argument("--columns", default=None, metavar="MAP",
                   help="column map (.json or .toml) of a kinematics table: per arm position, rotation, jaw, "
                        "joints, and time; docs/io.md (default: ringseg's CSV trace, or the COMPASS/DESK "
                        "layout from its header)")
    g.add_argument("--rate", type=positive_float, default=None, metavar="HZ",
                   help="sample rate of a table without a time column (default: the map's rate_hz)")
    g.add_argument("--label-map", default=None, metavar="FILE",
                   help="JSON of a table's gesture labels -> our action names (default: their own names)")


def read_options(args: argparse.Namespace) -> dict[str, Any]:
    """The keyword arguments of :func:`ringseg.io.recording.read_recording` for the table options."""
    from ringseg.io.table import read_label_map

    out: dict[str, Any] = {}
    if args.columns is not None:
        out["columns"] = args.columns
    if args.rate is not None:
        out["rate_hz"] = args.rate
    if args.label_map is not None:
        out["label_map"] = read_label_map(args.label_map)
    return out
