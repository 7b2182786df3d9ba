"""The local pool's fork server: one fresh interpreter imports what every run needs, then
forks each worker of ``knee_testbed.runs.pool.LocalPool`` from that state.

A worker started as a fresh interpreter paid its imports alone (0.85 CPU s: the testbed,
MuJoCo, the laws, and scipy.signal for the metrics' high-pass filter); a forked one
inherits them, so a pool of N workers pays them once instead of N times. The server is
itself started as ``python -c SERVER_BOOT``, with the parent's import path and
environment and nothing else, so what the workers inherit is that fresh interpreter's
state: never the parent's ``__main__``, GL or MuJoCo state. It forks before any thread
of its own starts; each worker then starts its own (``pool_worker.serve``).

The server is the workers' parent: it reaps them and tells the pool how each ended, and
it sends them the pool's signals (it alone knows whether a process id is still its
child). It exits when the pool closes its control socket or dies (even by ``kill -9``),
first stopping the workers left (SIGTERM, SIGKILL after ``STOP_WAIT_S``); a worker whose
server is gone exits too (``pool_worker.serve`` watches its parent).

The control socket is a ``SOCK_SEQPACKET`` pair, one pickle a message: the pool sends
``("fork",)`` with the worker's end of its channel (``SCM_RIGHTS``) and ``("signal", pid,
signum)``; the server answers ``("forked", pid)`` and sends ``("ended", pid, code)`` for
each worker it reaps (``code``: the exit status, or minus the signal that killed it).
"""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import select
import signal
import socket
import subprocess
import sys
import time
import traceback
from typing import Any

from knee_testbed.runs.execution import headless_environment
from knee_testbed.runs.pool_worker import serve, warm_up

SERVER_BOOT = (
    "import json, sys; sys.path[:] = json.loads(sys.argv[3]);"
    " from knee_testbed.runs.fork_server import serve_forks;"
    " serve_forks(int(sys.argv[1]), int(sys.argv[2]))"
)
"""The server's ``python -c`` program: the parent's import path, then ``serve_forks``."""

STOP_WAIT_S = 5.0
"""Seconds a stopped worker has to clean up (its run's staging folder) before SIGKILL."""

_POLL_S = 0.1
"""How often the server looks for workers that ended while no request comes."""

_MESSAGE_BYTES = 4096
"""The largest control message (each is a small tuple)."""


def _reap(children: set[int], control: socket.socket) -> None:
    """Waits for every worker that ended and tells the pool how (nothing blocks)."""
    while children:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        children.discard(pid)
        code = os.waitstatus_to_exitcode(status)  # as subprocess: minus the signal, if one
        with contextlib.suppress(OSError):
            control.send(pickle.dumps(("ended", pid, code)))


def _fork_worker(fd: int, control: socket.socket) -> int:
    """Forks a worker serving channel ``fd``; returns its process id (in the server)."""
    server = os.getpid()
    pid = os.fork()
    if pid == 0:  # the worker: it never returns into the server's loop
        code = 0
        try:
            control.close()
            signal.signal(signal.SIGINT, signal.default_int_handler)
            serve(fd, server)
        except KeyboardInterrupt:  # stopped again (Ctrl-C, then the pool's SIGTERM) as it ended
            code = 1
        except BaseException:
            traceback.print_exc()
            code = 1
        finally:
            os._exit(code)
    os.close(fd)
    return pid


def _stop_children(children: set[int], control: socket.socket) -> None:
    """Stops the workers left (SIGTERM, then SIGKILL after ``STOP_WAIT_S``) and reaps them."""
    for pid in children:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + STOP_WAIT_S
    while children and time.monotonic() < deadline:
        time.sleep(0.05)
        _reap(children, control)
    for pid in children:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    for pid in list(children):
        with contextlib.suppress(ChildProcessError):
            os.waitpid(pid, 0)
    children.clear()


def _serve_requests(control: socket.socket, parent: int, children: set[int]) -> None:
    """Answers the pool's requests until it closes the control socket or dies."""
    while os.getppid() == parent:
        _reap(children, control)
        if not select.select([control], [], [], _POLL_S)[0]:
            continue
        data, fds, _, _ = socket.recv_fds(control, _MESSAGE_BYTES, 1)
        if not data:  # the pool closed it, or its process ended
            for fd in fds:
                os.close(fd)
            return
        request = pickle.loads(data)
        if request[0] == "fork":
            pid = _fork_worker(fds[0], control)
            children.add(pid)
            control.send(pickle.dumps(("forked", pid)))
        elif request[0] == "signal" and request[1] in children:
            with contextlib.suppress(ProcessLookupError):
                os.kill(request[1], request[2])


def serve_forks(fd: int, parent: int) -> None:
    """Imports what every run needs, then forks a worker for each request of the pool.

    Parameters
    ----------
    fd : int
        The server's end of the pool's control socket (``SOCK_SEQPACKET``).
    parent : int
        The pool's process id (watched: the server exits when it changes).
    """
    control = socket.socket(fileno=fd)
    # Ctrl-C reaches the whole process group: the workers stop their runs, and the server
    # stays to reap them and tell the pool, which then closes it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    headless_environment()
    warm_up()
    children: set[int] = set()
    try:
        _serve_requests(control, parent, children)
    except (EOFError, OSError):
        pass
    finally:
        _stop_children(children, control)
        sys.stdout.flush()
        sys.stderr.flush()


class ForkedProcess:
    """A worker forked by the server, as the pool waits for it and signals it (the
    ``subprocess.Popen`` methods the pool uses).

    Parameters
    ----------
    server : ForkServer
        The server that forked it.
    pid : int
        Its process id.
    """

    def __init__(self, server: ForkServer, pid: int) -> None:
        self.server = server
        self.pid = pid
        self.returncode: int | None = None

    def wait(self, timeout: float | None = None) -> int | None:
        """Waits until the server has reaped it.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait at most (default: no limit).

        Returns
        -------
        int or None
            Its exit status, minus the signal that killed it, or None when the server
            ended first (its code is then unknown).

        Raises
        ------
        subprocess.TimeoutExpired
            If it has not ended within ``timeout``.
        """
        if self.returncode is None:
            self.returncode = self.server.wait_for(self.pid, timeout)
        return self.returncode

    def terminate(self) -> None:
        """Sends it SIGTERM (through the server)."""
        self.server.send_signal(self.pid, signal.SIGTERM)

    def kill(self) -> None:
        """Sends it SIGKILL (through the server)."""
        self.server.send_signal(self.pid, signal.SIGKILL)


class ForkServer:
    """The pool's end of a fork server: started at once, warm after its imports."""

    def __init__(self) -> None:
        parent_end, child_end = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        fd = child_end.fileno()
        command = [
            sys.executable,
            "-c",
            SERVER_BOOT,
            str(fd),
            str(os.getpid()),
            json.dumps(sys.path),
        ]
        try:
            self.process = subprocess.Popen(command, pass_fds=(fd,), stdin=subprocess.DEVNULL)
        finally:
            child_end.close()
        self.control = parent_end
        self.ended: dict[int, int | None] = {}
        self.gone = False

    def alive(self) -> bool:
        """Whether the server still serves.

        Returns
        -------
        bool
            True while its process runs and its control socket is open.
        """
        return not self.gone and self.process.poll() is None

    def _receive(self, timeout: float | None) -> tuple[Any, ...] | None:
        """The server's next message (``ended`` ones recorded), None when it is gone."""
        self.control.settimeout(timeout)
        try:
            data = self.control.recv(_MESSAGE_BYTES)
        except TimeoutError:
            raise
        except OSError:
            data = b""
        if not data:
            self.gone = True
            return None
        message = pickle.loads(data)
        if message[0] == "ended":
            self.ended[message[1]] = message[2]
        return message

    def fork(self) -> tuple[socket.socket, ForkedProcess]:
        """A new worker and the pool's end of its channel.

        Returns
        -------
        channel : socket.socket
            The pool's end of the worker's channel (``pool_worker`` messages).
        process : ForkedProcess
            The worker.

        Raises
        ------
        OSError
            If the server is gone.
        """
        parent_end, child_end = socket.socketpair()
        try:
            socket.send_fds(self.control, [pickle.dumps(("fork",))], [child_end.fileno()])
        except OSError:
            parent_end.close()
            raise
        finally:
            child_end.close()
        while (message := self._receive(None)) is not None:
            if message[0] == "forked":
                return parent_end, ForkedProcess(self, message[1])
        parent_end.close()
        raise OSError("the pool's fork server ended")

    def wait_for(self, pid: int, timeout: float | None) -> int | None:
        """Waits until the server has reaped one of its workers.

        Parameters
        ----------
        pid : int
            The worker's process id.
        timeout : float or None
            Seconds to wait at most (None: no limit).

        Returns
        -------
        int or None
            Its exit status, or minus the signal that killed it; None when the server
            ended first.

        Raises
        ------
        subprocess.TimeoutExpired
            If the worker has not ended within ``timeout``.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while pid not in self.ended and not self.gone:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                raise subprocess.TimeoutExpired(f"worker {pid}", timeout or 0.0)
            try:
                self._receive(left)
            except TimeoutError:
                continue
        return self.ended.pop(pid, None)

    def send_signal(self, pid: int, signum: int) -> None:
        """Asks the server to signal one of its workers, if that worker still runs.

        Parameters
        ----------
        pid : int
            The worker's process id (the server signals only its own, unreaped children).
        signum : int
            The signal.
        """
        with contextlib.suppress(OSError):
            self.control.send(pickle.dumps(("signal", pid, signum)))

    def close(self) -> None:
        """Closes the control socket (the server stops the workers left) and waits."""
        self.control.close()
        try:
            self.process.wait(timeout=STOP_WAIT_S + 1.0)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
