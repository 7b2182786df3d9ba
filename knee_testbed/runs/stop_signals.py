"""SIGTERM as an exception, so that a terminated process cleans up as an interrupted one.

Python's default SIGTERM ends the process at once: a run being written leaves its hidden
staging folder (``.<name>.<time>.partial``) behind. ``end_on_sigterm`` makes SIGTERM raise
``Terminated``, a ``KeyboardInterrupt``: every ``finally`` and ``except BaseException``
that handles Ctrl-C (the staging folder removed, the pool's workers stopped) handles it
too, and a law's own ``except Exception`` does not swallow it.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

TERMINATED_STATUS = 128 + signal.SIGTERM
"""The exit status of a process ended by SIGTERM (143), as a shell reports it."""


class Terminated(KeyboardInterrupt):
    """The process received SIGTERM."""


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated


def end_on_sigterm() -> Any:
    """Makes SIGTERM raise ``Terminated`` in the main thread (from here on).

    In another thread than the main one, or where SIGTERM is ignored, it changes nothing.

    Returns
    -------
    object
        The handler it replaced (``signal.signal``'s), or None when it changed nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        return None
    if signal.getsignal(signal.SIGTERM) == signal.SIG_IGN:
        return None
    return signal.signal(signal.SIGTERM, _raise_terminated)


@contextlib.contextmanager
def sigterm_as_exception() -> Iterator[None]:
    """``end_on_sigterm`` for the duration of a block (the command line's ``main``).

    Yields
    ------
    None
    """
    previous = end_on_sigterm()
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


_STOPS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def stops_held() -> Iterator[None]:
    """Ctrl-C and SIGTERM held off during a block that cleans up after a stop.

    A second stop while a staging folder is being removed (the pool sends SIGTERM to a
    worker that Ctrl-C already interrupts) would end the removal half done and leave the
    folder behind. In the block a stop is noted, not raised; after it, the first noted stop
    is raised (``KeyboardInterrupt``, or ``Terminated`` for SIGTERM). In another thread than
    the main one, which no signal handler runs in, the block runs as it is.

    Yields
    ------
    None

    Raises
    ------
    KeyboardInterrupt
        After the block, if Ctrl-C came during it (``Terminated`` if SIGTERM did first).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[int] = []

    def note(signum: int, frame: Any) -> None:
        noted.append(signum)

    previous = {}
    for stop in _STOPS:
        handler = signal.getsignal(stop)
        if handler not in (signal.SIG_IGN, signal.SIG_DFL, None):
            previous[stop] = signal.signal(stop, note)
    try:
        yield
    finally:
        for stop, handler in previous.items():
            signal.signal(stop, handler)
    if noted:
        raise Terminated if noted[0] == signal.SIGTERM else KeyboardInterrupt
