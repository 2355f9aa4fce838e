"""Interrupts as exceptions: SIGTERM (and SIGHUP) unwind like Ctrl-C, so every clean-up runs.

Python turns SIGINT into :class:`KeyboardInterrupt`; a SIGTERM would kill the process where it
stands and leave temporary files behind. :func:`terminate_as_interrupt` makes SIGTERM raise
:class:`Terminated`, a :class:`KeyboardInterrupt`, so the atomic writers' ``except BaseException``
blocks remove what they had begun.

A signal's exception raised inside a callback (an object's ``__del__``, a weakref callback such as
the import system's module locks) cannot propagate: Python reports it as "unraisable" and goes on.
:func:`terminate_as_interrupt` also installs an unraisable hook that sends such a signal again, so
that it is raised in the code that runs next and the command still stops.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from types import FrameType


class Terminated(KeyboardInterrupt):
    """The process was asked to stop by a signal other than SIGINT."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


def _raise(signum: int, frame: FrameType | None) -> None:
    raise Terminated(signum)


def _unraisable(args) -> None:
    """``sys.unraisablehook``: a signal's exception that a callback swallowed is sent again as its
    signal; any other unraisable exception goes to the hook that was there before."""
    exc = args.exc_value
    if isinstance(exc, KeyboardInterrupt):
        # sent from a thread a moment later: sent from here, it would be raised inside this hook
        signum = exc.signum if isinstance(exc, Terminated) else signal.SIGINT
        resend = threading.Timer(RESEND_S, os.kill, (os.getpid(), signum))
        resend.daemon = True  # a process that ends first needs no resend
        resend.start()
        return
    _previous_hook(args)


#: How long after a swallowed signal it is sent again (s): long enough to be out of the callback.
RESEND_S = 0.01

#: The unraisable hook in place before :func:`terminate_as_interrupt` installed :func:`_unraisable`.
_previous_hook = sys.unraisablehook


def terminate_as_interrupt() -> None:
    """From now on, SIGTERM and SIGHUP raise :class:`Terminated` in the main thread (a call from
    another thread changes nothing: Python delivers signals to the main thread only), and a signal
    whose exception a callback swallowed is sent again (:func:`_unraisable`)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _raise)
    global _previous_hook
    if sys.unraisablehook is not _unraisable:
        _previous_hook, sys.unraisablehook = sys.unraisablehook, _unraisable


def exit_status(exc: KeyboardInterrupt) -> int:
    """The shell's status for a process stopped by ``exc``: 128 + the signal number."""
    return 128 + (exc.signum if isinstance(exc, Terminated) else int(signal.SIGINT))
