"""Where runs execute: here, a local process pool, or a Dask distributed cluster.

The one process pool of the testbed: sweeps use an ``Executor``; compare and the thesis
chapters use ``map_ordered`` (results in input order, over ``LocalPool``).

Both give ``map_unordered(fn, items)``: ``items`` are ``(key, payload)`` pairs, and it
yields ``(key, fn(payload))`` as each finishes (or ``(key, exception)`` when the
infrastructure lost the run: a worker process that died, a Dask ``KilledWorker``).
At most a few runs per worker are in flight, so an interrupt stops quickly and a
sweep of thousands of runs holds little memory.

- ``LocalPool(workers)``: ``concurrent.futures.ProcessPoolExecutor`` with the ``spawn``
  start method (a fresh interpreter per worker: no GL or MuJoCo state inherited;
  ``MUJOCO_GL=egl`` for headless rendering). Workers exit when the parent dies, even
  by ``kill -9``. A worker that dies mid-run (a segfault, the OOM killer) breaks the
  pool: it is rebuilt and the runs in flight resubmitted; a run that breaks it twice
  is reported lost.
- ``DaskExecutor(scheduler=...)`` connects to a running scheduler with a short timeout
  and checks that its workers can import knee_testbed; ``DaskExecutor(local_workers=N)``
  starts a ``distributed.LocalCluster`` of N single-threaded worker processes (Dask is
  the optional extra ``knee-testbed[dask]``).
"""

from __future__ import annotations

import abc
import concurrent.futures
import contextlib
import logging
import multiprocessing
import os
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from knee_testbed.errors import InvalidInputError, KneeTestbedError

IN_FLIGHT_PER_WORKER = 2
"""Runs submitted ahead per worker."""


class WorkerLostError(KneeTestbedError, RuntimeError):
    """A run whose worker process died before returning (the machine's failure, not the run's:
    a :class:`~knee_testbed.errors.KneeTestbedError`, and as before a :class:`RuntimeError`)."""


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _headless_environment() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])


def _watch_parent(parent: int) -> None:
    """Exits this worker once its parent is gone (a killed sweep leaves no workers)."""
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            os._exit(1)


_progress: Any = None
"""Where ``report_progress`` sends to: the parent's queue in a pool worker, its callback inline."""


def report_progress(message: Any) -> None:
    """Tells the process that started the work how a payload is getting on (a picklable
    message; nothing happens when nobody listens)."""
    if _progress is None:
        return
    if callable(_progress):
        _progress(message)
    else:
        _progress.put(message)


def _init_worker(parent: int, progress: Any = None) -> None:
    global _progress
    _progress = progress
    _headless_environment()
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    with contextlib.suppress(Exception):  # warm up: the first run then costs what the others do
        import controllers  # noqa: F401
        import knee_testbed.experiment  # noqa: F401
        import knee_testbed.reports.run_plots  # noqa: F401


_DONE = "knee-testbed: no more progress"


def _drain(queue: Any, progress: Callable[[Any], None]) -> None:
    while (message := queue.get()) != _DONE:
        with contextlib.suppress(Exception):  # a display problem never stops the work
            progress(message)


class Executor(abc.ABC):
    """Runs payloads somewhere and yields the results as they finish."""

    workers: int = 1
    description: str = ""

    @abc.abstractmethod
    def map_unordered(
        self, fn: Callable[[Any], Any], items: Sequence[tuple[str, Any]]
    ) -> Iterator[tuple[str, Any]]: ...

    def close(self) -> None:  # noqa: B027 - nothing to release by default
        """Releases workers and connections."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class InlineExecutor(Executor):
    """Runs each payload in this process, one after the other (for tests and debugging)."""

    workers = 1
    description = "this process"

    def map_unordered(
        self, fn: Callable[[Any], Any], items: Sequence[tuple[str, Any]]
    ) -> Iterator[tuple[str, Any]]:
        for key, payload in items:
            try:
                result = fn(payload)
            except Exception as error:
                result = error
            yield key, result


class LocalPool(Executor):
    """A pool of ``workers`` spawned processes on this machine."""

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
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None
        self._queue: Any = None
        if progress is not None:  # the workers' report_progress messages, read by a thread
            self._queue = multiprocessing.get_context("spawn").Queue()
            threading.Thread(target=_drain, args=(self._queue, progress), daemon=True).start()

    def _new_pool(self) -> concurrent.futures.ProcessPoolExecutor:
        _headless_environment()
        return concurrent.futures.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_worker,
            initargs=(os.getpid(), self._queue),
        )

    def map_unordered(
        self, fn: Callable[[Any], Any], items: Sequence[tuple[str, Any]]
    ) -> Iterator[tuple[str, Any]]:
        pending = list(reversed(items))  # pop() takes them in order
        payloads = dict(items)
        strikes: dict[str, int] = {}
        window = self.workers * IN_FLIGHT_PER_WORKER
        futures: dict[concurrent.futures.Future, str] = {}
        if self._pool is None:
            self._pool = self._new_pool()
        try:
            while pending or futures:
                while pending and len(futures) < window:
                    key, payload = pending.pop()
                    futures[self._pool.submit(fn, payload)] = key
                done, _ = concurrent.futures.wait(
                    futures, return_when=concurrent.futures.FIRST_COMPLETED
                )
                broken: list[str] = []
                for future in done:
                    key = futures.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken.append(key)
                        continue
                    except Exception as error:  # fn's own failure: report it
                        yield key, error
                        continue
                    yield key, result
                if broken:
                    # The pool is unusable: every run in flight is lost with it.
                    broken += list(futures.values())
                    futures.clear()
                    self._pool.shutdown(wait=False, cancel_futures=True)
                    self._pool = self._new_pool()
                    for key in broken:
                        strikes[key] = strikes.get(key, 0) + 1
                        if strikes[key] >= 2:
                            yield key, WorkerLostError("the worker process died during the run")
                        else:
                            pending.append(key_payload(key, payloads))
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._queue is not None:
            self._queue.put(_DONE)
            self._queue = None

    def terminate(self) -> None:
        """Stops the workers now, runs in flight abandoned (their folders stay absent)."""
        if self._pool is None:
            return
        for process in list(getattr(self._pool, "_processes", {}).values()):
            with contextlib.suppress(Exception):
                process.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = None

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is None:
            self.close()
        else:  # interrupted or failed: do not wait for the runs in flight
            self.terminate()


def key_payload(key: str, payloads: dict[str, Any]) -> tuple[str, Any]:
    return key, payloads[key]


def _probe() -> dict[str, str]:
    """Runs on each Dask worker: can it run knee-testbed?"""
    import importlib.metadata

    _headless_environment()
    import knee_testbed

    try:
        version = importlib.metadata.version("knee-testbed")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover
        version = getattr(knee_testbed, "__version__", "?")
    return {"knee-testbed": version}


class DaskExecutor(Executor):
    """Runs on a Dask distributed cluster: a scheduler's address, or a LocalCluster."""

    def __init__(
        self,
        scheduler: str | None = None,
        *,
        local_workers: int | None = None,
        processes: bool = True,
        timeout: float = 5.0,
    ) -> None:
        if (scheduler is None) == (local_workers is None):
            raise InvalidInputError("give either a scheduler address or a number of local workers")
        try:
            import distributed
        except ImportError:
            raise KneeTestbedError(
                "Dask is not installed (pip install 'knee-testbed[dask]')",
                argument="scheduler" if scheduler else "local_workers",
            ) from None
        self._cluster = None
        self._quiet = _QuietLogs()
        _headless_environment()
        if scheduler is not None:
            scheduler = scheduler_address(scheduler)
            try:
                self.client = distributed.Client(
                    scheduler, timeout=f"{timeout}s", set_as_default=False
                )
            except Exception as error:
                message = " ".join(str(error).split()) or type(error).__name__
                raise InvalidInputError(
                    f"cannot reach {scheduler}: {message}", argument="scheduler"
                ) from None
            try:
                self.client.wait_for_workers(1, timeout=timeout)
            except Exception:
                self.client.close()
                raise InvalidInputError(
                    f"{scheduler} has no workers (waited {timeout:g} s)", argument="scheduler"
                ) from None
            self.description = f"the Dask scheduler at {scheduler}"
        else:
            if (
                isinstance(local_workers, bool)
                or not isinstance(local_workers, int)
                or local_workers < 1
            ):
                raise InvalidInputError(
                    f"expected a positive number of workers, got {local_workers!r}",
                    argument="local_workers",
                )
            # Quiet workers: their logging is set up from the environment on import.
            os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
            self._cluster = distributed.LocalCluster(
                n_workers=local_workers,
                threads_per_worker=1,
                processes=processes,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            self.client = distributed.Client(self._cluster, set_as_default=False)
            kind = "processes" if processes else "threads"
            self.description = f"a Dask LocalCluster of {local_workers} worker {kind}"
        try:
            probes = self.client.run(_probe)
        except Exception as error:
            self.close()
            message = " ".join(str(error).split()) or type(error).__name__
            raise KneeTestbedError(f"a Dask worker cannot import knee_testbed: {message}") from None
        info = self.client.scheduler_info()
        self.workers = max(
            1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()) or len(probes)
        )

    def map_unordered(
        self, fn: Callable[[Any], Any], items: Sequence[tuple[str, Any]]
    ) -> Iterator[tuple[str, Any]]:
        import distributed

        pending = list(reversed(items))
        window = self.workers * IN_FLIGHT_PER_WORKER
        keys: dict[Any, str] = {}
        tag = uuid.uuid4().hex[:8]
        if not pending:
            return

        def submit() -> Any:
            key, payload = pending.pop()
            future = self.client.submit(fn, payload, key=f"knee-run-{key}-{tag}", pure=False)
            keys[future] = key
            return future

        try:
            first = [submit() for _ in range(min(window, len(pending)))]
            stream = distributed.as_completed(first, loop=self.client.loop)
            for future in stream:
                key = keys.pop(future)
                try:
                    result = future.result()
                except Exception as error:  # KilledWorker, a lost connection
                    result = error
                future.release()
                if pending:
                    stream.add(submit())
                yield key, result
        finally:
            for future in list(keys):
                with contextlib.suppress(Exception):
                    future.cancel()

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.client.close()
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()
            self._cluster = None
        self._quiet.restore()


class _QuietLogs:
    """Dask's INFO chatter off (it reaches the root handler otherwise) until ``restore``."""

    NAMES = ("distributed", "tornado")

    def __init__(self) -> None:
        self._levels = {name: logging.getLogger(name).level for name in self.NAMES}
        for name in self.NAMES:
            logging.getLogger(name).setLevel(logging.ERROR)

    def restore(self) -> None:
        for name, level in self._levels.items():
            logging.getLogger(name).setLevel(level)


def scheduler_address(text: str) -> str:
    """``tcp://HOST:PORT`` from ``HOST:PORT`` or a full address; ValueError on anything else
    (before any connection is tried: a malformed address would wait out the timeout)."""
    from urllib.parse import urlsplit

    address = text.strip() if "://" in text else f"tcp://{text.strip()}"
    try:
        parts = urlsplit(address)
        port = parts.port
    except ValueError:
        port = None
        parts = None
    if (
        parts is None
        or parts.scheme not in ("tcp", "tls", "ws", "wss")
        or not parts.hostname
        or port is None
    ):
        raise InvalidInputError(f"expected tcp://HOST:PORT, got {text!r}", argument="scheduler")
    return address


def make_executor(
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    dask_processes: bool = True,
    timeout: float = 5.0,
) -> Executor:
    """The executor the sweep options ask for (ValueError on contradictions)."""
    chosen = [
        name
        for name, value in (
            ("workers", workers),
            ("scheduler", scheduler),
            ("dask_local", dask_local),
        )
        if value is not None
    ]
    if len(chosen) > 1:
        raise InvalidInputError(
            f"excludes {chosen[0]}: give one of workers, scheduler and dask_local",
            argument=chosen[1],
        )
    if scheduler is not None:
        return DaskExecutor(scheduler, timeout=timeout)
    if dask_local is not None:
        return DaskExecutor(local_workers=dask_local, processes=dask_processes, timeout=timeout)
    return LocalPool(workers)


__all__ = [
    "DaskExecutor",
    "Executor",
    "InlineExecutor",
    "LocalPool",
    "WorkerLostError",
    "default_workers",
    "make_executor",
]


def map_ordered(
    fn: Callable[[Any], Any],
    payloads: Sequence[Any],
    workers: int,
    *,
    done: Callable[[int, Any], None] | None = None,
    progress: Callable[[Any], None] | None = None,
) -> list[Any]:
    """``fn`` over ``payloads``, here (``workers`` <= 1) or on a ``LocalPool``; the results
    in input order, the first failure raised; ``done(index, result)`` as each finishes;
    ``progress(message)`` for each ``report_progress(message)`` the runs make."""
    global _progress
    items = [(str(index), payload) for index, payload in enumerate(payloads)]
    if workers <= 1 or len(items) <= 1:
        executor: Executor = InlineExecutor()
        _progress = progress
    else:
        executor = LocalPool(min(workers, len(items)), progress=progress)
    results: list[Any] = [None] * len(items)
    with executor:
        for key, result in executor.map_unordered(fn, items):
            if isinstance(result, BaseException):
                raise result
            results[int(key)] = result
            if done is not None:
                done(int(key), result)
    if workers <= 1 or len(items) <= 1:
        _progress = None
    return results
