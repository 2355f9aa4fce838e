"""The ``ringseg`` command line. The only place where ``ringseg``, ``twin`` and ``viewer`` meet.

Each subcommand lives in its own module of this package with ``add_arguments(parser)`` and
``run(args) -> int``; modules import their heavy dependencies inside ``run`` so that
``ringseg --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ringseg.core.errors import RingsegError
from ringseg.core.interrupts import Terminated, exit_status, terminate_as_interrupt

#: subcommand -> (module in this package, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "info": ("info", "describe a recording: arms, topics, rates, gaps, cameras, labels"),
    "replay": ("replay", "replay a recording in the twin: object poses, FK parity, RGB-D frames"),
    "simulate": ("simulate", "make one labelled ring-transfer recording in the twin"),
    "dataset": ("dataset", "make the paper's Test A, B or C dataset in the twin"),
    "perceive": ("perceive", "perceive rings and pegs in RGB-D frames and compare with the twin's truth"),
    "calibrate": ("calibrate", "solve each arm's board_from_rcm from jaw-tip touches of known scene points"),
    "identify": ("identify", "segment and classify the actions of recordings"),
    "evaluate": ("evaluate", "evaluate identification against true labels; print the paper's tables"),
    "skills": ("skills", "motion and action metrics per execution against a reference group; JIGSAWS validation"),
    "watch": ("watch", "label actions online while a recording plays: one JSON line per segment as it is decided"),
    "view": ("view", "write a self-contained browser replay of a recording and its result"),
    "clip": ("clip", "render video clips of a recording's identified actions in the twin"),
    "demo": ("demo", "the main job: make Test C in the twin, identify, evaluate, report"),
}


class _Parser(argparse.ArgumentParser):
    """argparse with ringseg's one-line errors: ``error: <command>: <what>``, exit status 2."""

    def error(self, message: str):  # type: ignore[override]
        print(f"error: {self.prog}: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand, or with ``only``, of that one's options alone (the others
    listed with their help, as ``ringseg --help`` shows them): a run imports what its subcommand's
    options need (``identify``'s defaults import the identification's modules) and nothing more."""
    parser = _Parser(
        prog="ringseg",
        description="Unsupervised identification of surgical robot actions in dVRK ring-transfer recordings, "
        "with a PyBullet digital twin (Meli and Fiorini, RA-L 2021).",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        if only is not None and name != only:
            continue
        mod = importlib.import_module(f"ringseg.cli.{module}")
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks")
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run, _parser=p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input, 1 internal error)."""
    try:
        terminate_as_interrupt()
        argv = sys.argv[1:] if argv is None else list(argv)
        args, extra = build_parser(_command(argv)).parse_known_args(argv)
        if extra:  # named by the subcommand they were given to
            args._parser.error(f"unrecognized arguments: {' '.join(extra)}")
        status = int(args._run(args) or 0)
        flush_stdout()
        return status
    except RingsegError as exc:
        if "args" in locals() and args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        return interrupted(exc)
    except OSError as exc:  # a write to stdout (a full disk, a closed pipe) or a file not written through the policy
        if "args" in locals() and args.debug:
            raise
        print(f"error: {exc.filename or 'stdout'}: {exc.strerror or exc}", file=sys.stderr)
        return 2


def _command(argv: Sequence[str]) -> str:
    """The subcommand ``argv`` names: its first argument that is not an option ('' if none; the
    only options before a subcommand, ``--debug`` and ``--help``, take no value)."""
    return next((a for a in argv if not a.startswith("-")), "")


def flush_stdout() -> None:
    """Flush stdout now, so that a failed write (``ringseg info --json > /dev/full``) is an error of
    the command rather than a message at exit. A reader that left (``| head``) is not an error."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        sys.stdout = None  # type: ignore[assignment]  # nothing more to say, and nothing at exit


def interrupted(exc: KeyboardInterrupt) -> int:
    """Say ``error: interrupted`` in one line; the shell's status for ``exc`` (128 + the signal)."""
    print("error: interrupted" + (f" ({exc})" if isinstance(exc, Terminated) else ""), file=sys.stderr)
    return exit_status(exc)


def entry() -> None:
    """The ``ringseg`` script: :func:`main`, and an interrupt before it runs is one line too."""
    try:
        status = main()
    except KeyboardInterrupt as exc:
        status = interrupted(exc)
    sys.exit(status)
