"""The testbed's process pool on this machine: ``LocalPool``.

Each worker (``knee_testbed.runs.pool_worker``) is forked by the pool's fork server
(``knee_testbed.runs.fork_server``), a fresh interpreter started with the parent's
import path and environment (``MUJOCO_GL=egl`` for headless rendering) and nothing else,
which has imported what every run needs: the workers pay those imports once, not each.
No GL or MuJoCo state is inherited from the parent, and, unlike multiprocessing's
``spawn``, the parent's ``__main__`` is never imported again. A plain script without an
``if __name__ == "__main__":`` guard, standard input, ``python -c``, the REPL and
Jupyter all start the same workers.

A worker runs one payload at a time, so an interrupt stops quickly and a sweep of
thousands of runs holds little memory. A worker that dies mid-run (a segfault, the OOM
killer, ``os._exit`` in the run's code) is replaced and its run given to another; a run
whose worker died twice is reported lost, with how the worker ended. Workers exit when
the parent dies, even by ``kill -9``.
"""

from __future__ import annotations

import contextlib
import pickle
import selectors
import signal
import socket
import subprocess
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from knee_testbed.errors import InvalidInputError
from knee_testbed.runs.execution import (
    Executor,
    WorkerLostError,
    default_workers,
    headless_environment,
)
from knee_testbed.runs.fork_server import STOP_WAIT_S, ForkServer
from knee_testbed.runs.pool_worker import receive_message, send_message


class RemoteTraceback(Exception):  # noqa: N818 - a traceback, shown as the cause
    """The traceback of an exception raised in a worker, as its ``__cause__``."""

    def __str__(self) -> str:
        return "\n" + str(self.args[0]) if self.args else ""


def _ended(returncode: int | None) -> str:
    """How a worker process ended, in words."""
    if returncode is None:
        return "it closed its channel"
    if returncode < 0:
        with contextlib.suppress(ValueError):
            name = signal.Signals(-returncode).name
            return f"killed by {name}" + (
                " (the out-of-memory killer sends it)" if name == "SIGKILL" else ""
            )
        return f"killed by signal {-returncode}"
    return f"exit status {returncode}: the run's code ended the process (os._exit?)"


class _Worker:
    """One worker process, forked by ``server``, and the parent's end of its channel."""

    def __init__(self, server: ForkServer) -> None:
        self.channel, self.process = server.fork()
        self.job: tuple[str, Any] | None = None

    def send(self, key: str, blob: bytes) -> None:
        send_message(self.channel, (key, blob))

    def ending(self) -> str:
        """Waits for the process to end (its channel closed) and says how it did."""
        self.channel.close()
        try:
            returncode = self.process.wait(timeout=STOP_WAIT_S)
        except subprocess.TimeoutExpired:
            self.process.kill()
            returncode = None
        return _ended(returncode)

    def ask_to_stop(self, now: bool) -> None:
        """Asks it to exit: after its run (its channel: None), or now (SIGTERM)."""
        with contextlib.suppress(OSError):
            if now:
                self.process.terminate()
            else:
                send_message(self.channel, None)

    def wait(self) -> None:
        """Waits for it to exit, ``STOP_WAIT_S`` at most, then kills it."""
        try:
            self.process.wait(timeout=STOP_WAIT_S)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self.channel.close()


def _stop_all(workers: list[_Worker], now: bool = True) -> None:
    """Stops the workers, all asked first, then each waited for."""
    for worker in workers:
        worker.ask_to_stop(now)
    for worker in workers:
        worker.wait()


def _result(message: tuple) -> Any:
    """A ``done`` message's result: the value, or the exception with its worker traceback."""
    _, _, result, trace = message
    if isinstance(result, BaseException) and trace:
        result.__cause__ = RemoteTraceback(trace)
    return result


class LocalPool(Executor):
    """A pool of ``workers`` processes on this machine, started on first use and reused.

    Used as a context manager, it waits for its workers on a normal exit and stops them
    (SIGTERM, then SIGKILL after ``STOP_WAIT_S``) on an exception, a ``KeyboardInterrupt``
    included.

    Parameters
    ----------
    workers : int, optional
        The number of worker processes, at least 1. Default: ``default_workers()``.
    progress : callable, optional
        Called in this process with each message the workers send with
        ``report_progress``, while ``map_unordered`` is iterated. Its exceptions are
        ignored.

    Raises
    ------
    InvalidInputError
        If ``workers`` is not a positive integer.
    """

    def __init__(
        self, workers: int | None = None, progress: Callable[[Any], None] | None = None
    ) -> None:
        if workers is None:
            workers = default_workers()
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InvalidInputError(
                f"expected a positive integer, got {workers!r}", argument="workers"
            )
        self.workers = workers
        self.description = f"a local pool of {workers} worker{'s' if workers > 1 else ''}"
        self.progress = progress
        self._idle: list[_Worker] = []
        self._busy: dict[socket.socket, _Worker] = {}
        self._server: ForkServer | None = None

    def _new_worker(self) -> _Worker:
        """A worker forked by the server, started (again, if it ended) on first use; a
        ``WorkerLostError`` if the server ends before it forks one (its error, on stderr)."""
        if self._server is not None and not self._server.alive():
            self._server.close()
            self._server = None
        if self._server is None:
            self._server = ForkServer()
        try:
            return _Worker(self._server)
        except OSError:
            server, self._server = self._server, None
            server.close()
            how = _ended(server.process.returncode).split(":")[0]
            raise WorkerLostError(
                f"the pool's fork server ended before it started a worker ({how})"
            ) from None

    def _close_server(self) -> None:
        if self._server is not None:
            self._server.close()
            self._server = None

    def map_unordered(
        self, fn: Callable[[Any], Any], items: Sequence[tuple[str, Any]]
    ) -> Iterator[tuple[str, Any]]:
        """Runs ``fn`` on each payload in the worker processes, one per worker at a time.

        Parameters
        ----------
        fn : callable
            A picklable, module-level function of one payload.
        items : sequence of (str, object)
            ``(key, payload)`` pairs with unique keys; payloads must be picklable.

        Yields
        ------
        key : str
            The key of a finished payload, in order of completion.
        result : object
            ``fn(payload)``, the exception ``fn`` raised (its worker's traceback as
            ``__cause__``), or a ``WorkerLostError`` for a run whose worker died twice.
        """
        pending, strikes = deque(items), dict.fromkeys((key for key, _ in items), 0)
        headless_environment()
        with selectors.DefaultSelector() as selector:
            try:
                while pending or self._busy:
                    yield from self._submit(fn, pending, selector)
                    if not self._busy:  # every payload left failed to pickle
                        continue
                    for ready, _ in selector.select():
                        worker = self._busy[ready.fileobj]
                        yield from self._answer(worker, selector, pending, strikes)
            finally:  # the caller stopped early: runs in flight are abandoned
                _stop_all(list(self._busy.values()))
                self._busy.clear()

    def _submit(self, fn: Callable[[Any], Any], pending: deque, selector: Any) -> Iterator:
        """Gives idle (or new) workers the next payloads; yields those that cannot be sent."""
        while pending and len(self._busy) < self.workers:
            key, payload = pending.popleft()
            try:
                blob = pickle.dumps((fn, payload), protocol=pickle.HIGHEST_PROTOCOL)
            except Exception as error:  # not picklable: the payload's failure
                yield key, error
                continue
            try:
                worker = self._idle.pop() if self._idle else self._new_worker()
                try:
                    worker.send(key, blob)
                except OSError:  # an idle worker that died meanwhile: a new one takes the run
                    worker.ending()
                    worker = self._new_worker()
                    worker.send(key, blob)
            except WorkerLostError as lost:  # no worker could be started for it
                yield key, lost
                continue
            worker.job = (key, payload)
            self._busy[worker.channel] = worker
            selector.register(worker.channel, selectors.EVENT_READ)

    def _answer(
        self, worker: _Worker, selector: Any, pending: deque, strikes: dict[str, int]
    ) -> Iterator[tuple[str, Any]]:
        """Reads one message of ``worker``: progress, a result, or its death."""
        try:
            message = receive_message(worker.channel)
        except (EOFError, OSError):
            message = None
        except Exception as error:  # a result this process cannot unpickle
            message = ("done", worker.job[0], RuntimeError(f"unreadable result: {error}"), None)
        if message is not None and message[0] == "progress":
            if self.progress is not None:
                with contextlib.suppress(Exception):  # a display problem never stops the work
                    self.progress(message[1])
            return
        selector.unregister(worker.channel)
        del self._busy[worker.channel]
        key, payload = worker.job
        worker.job = None
        if message is not None:
            self._idle.append(worker)
            yield key, _result(message)
            return
        how = worker.ending()
        strikes[key] += 1
        if strikes[key] >= 2:
            yield key, WorkerLostError(f"the worker process died during the run ({how})")
        else:
            pending.appendleft((key, payload))

    def close(self) -> None:
        """Stops the idle workers (each finishes what it is doing first), then the server."""
        _stop_all(self._idle, now=False)
        self._idle.clear()
        if not self._busy:
            self._close_server()

    def terminate(self) -> None:
        """Stops every worker now, runs in flight abandoned (their folders removed)."""
        _stop_all([*self._idle, *self._busy.values()])
        self._idle.clear()
        self._busy.clear()
        self._close_server()

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is None:
            self.close()
        else:  # interrupted or failed: do not wait for the runs in flight
            self.terminate()
