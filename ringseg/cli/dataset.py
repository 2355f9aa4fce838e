"""`ringseg dataset` (argument definitions and the glue to the implementation)."""

from __future__ import annotations

import argparse

from ringseg.errors import RingsegError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("args", nargs="*")


def run(args: argparse.Namespace) -> int:
    raise RingsegError("ringseg dataset", "this command is not in this build yet")
