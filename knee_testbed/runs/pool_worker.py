"""A worker process of ``knee_testbed.runs.pool.LocalPool``: it runs payloads it is sent
over a socket and sends their results back.

The pool's fork server (``knee_testbed.runs.fork_server``), a fresh interpreter started
with the parent's ``sys.path`` that has imported what every run needs (``warm_up``),
forks each worker, which then serves. No worker imports the parent's ``__main__``,
unlike multiprocessing's ``spawn``, which runs the parent's script again in every worker
(a script without an ``if __name__ == "__main__":`` guard then starts its work again in
each, and one read from standard input cannot be found at all).

Each message is a length-prefixed pickle (``send_message``, ``receive_message``). The
parent sends ``(key, pickled (fn, payload))`` or None (stop); the worker answers
``("progress", message)`` for each ``report_progress`` and ``("done", key, result,
traceback)`` once per payload, its result or the exception it raised. The worker exits
when its parent (the server, which exits with the pool) dies, even by ``kill -9``; SIGTERM ends a run as Ctrl-C does, so that the
run's staging folder is removed.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import socket
import struct
import sys
import threading
import time
import traceback
from typing import Any

from knee_testbed.runs.execution import listen_to_progress
from knee_testbed.runs.stop_signals import end_on_sigterm

_HEADER = struct.Struct("!Q")


def send_message(channel: socket.socket, message: Any) -> None:
    """Sends one message: its pickle's length, then the pickle.

    Parameters
    ----------
    channel : socket.socket
        One end of the pool's socket pair.
    message : object
        Anything picklable.

    Raises
    ------
    pickle.PicklingError, TypeError, AttributeError
        If ``message`` cannot be pickled (nothing is sent).
    OSError
        If the other end is gone.
    """
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    channel.sendall(_HEADER.pack(len(data)) + data)


def _receive_exactly(channel: socket.socket, size: int) -> bytes:
    buffer = bytearray(size)
    view, got = memoryview(buffer), 0
    while got < size:
        n = channel.recv_into(view[got:], size - got)
        if n == 0:
            raise EOFError("the other end of the pool's channel closed")
        got += n
    return bytes(buffer)


def receive_message(channel: socket.socket) -> Any:
    """Receives one message sent by ``send_message``.

    Parameters
    ----------
    channel : socket.socket
        One end of the pool's socket pair.

    Returns
    -------
    object
        The message, unpickled.

    Raises
    ------
    EOFError
        If the other end closed (its process ended).
    """
    (size,) = _HEADER.unpack(_receive_exactly(channel, _HEADER.size))
    return pickle.loads(_receive_exactly(channel, size))


def _watch_parent(parent: int) -> None:
    """Exits this worker once its parent is gone (a killed sweep leaves no workers)."""
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            os._exit(1)


def warm_up() -> None:
    """The modules every run needs, imported by the fork server before it forks the workers:
    each inherits them, and its first run costs what the others do.

    scipy.signal (0.5 CPU s) is the metrics' high-pass filter, which every run of 8 s or
    more imports. Not matplotlib (0.19 CPU s): most runs on a pool draw no plot (a
    sweep's, a comparison's without ``run_plots``), and one that does imports it at its
    first plot.
    """
    with contextlib.suppress(Exception):
        import scipy.signal  # noqa: F401

        import controllers  # noqa: F401
        import knee_testbed.runs.experiment  # noqa: F401


def _returned(error: BaseException) -> BaseException:
    """``error`` if it crosses back to the parent intact, else a RuntimeError telling it."""
    try:
        pickle.loads(pickle.dumps(error))
    except Exception:
        return RuntimeError(f"{type(error).__name__}: {error}")
    return error


def _run(blob: bytes) -> tuple[Any, str | None]:
    """A payload's result, or the exception it raised with its traceback."""
    try:
        fn, payload = pickle.loads(blob)
        return fn(payload), None
    except SystemExit as error:  # user code that called sys.exit: the run's failure
        failure = RuntimeError(f"the run called sys.exit({error.code!r})")
        return failure, traceback.format_exc()
    except Exception as error:
        return _returned(error), traceback.format_exc()


def serve(fd: int, parent: int) -> None:
    """Runs the payloads the parent sends on socket ``fd`` until it says stop or is gone.

    Parameters
    ----------
    fd : int
        This worker's end of the pool's socket pair.
    parent : int
        The parent's process id (watched: this worker exits when it changes).
    """
    channel = socket.socket(fileno=fd)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    end_on_sigterm()
    listen_to_progress(lambda message: send_message(channel, ("progress", message)))
    try:
        while (message := receive_message(channel)) is not None:
            key, blob = message
            result, trace = _run(blob)
            try:
                send_message(channel, ("done", key, result, trace))
            except Exception as error:  # a result that does not pickle
                failure = RuntimeError(f"the run's result cannot be sent back: {error}")
                send_message(channel, ("done", key, failure, trace))
    # The parent is gone, or stopped us: SIGTERM raises Terminated, a KeyboardInterrupt.
    except (EOFError, OSError, KeyboardInterrupt):
        pass
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
