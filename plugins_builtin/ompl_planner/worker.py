"""The OMPL solver process: ``solve()`` holds the GIL, so it runs outside the planning process.

OMPL's ``solve()`` never releases the GIL (a thread doing 1 ms sleeps ran once during a 1 s
solve), and the fleet runs in a worker thread of the daemon's process: solving there would
freeze the event loop for the whole budget. So problems are solved in a child process:

* One :class:`SolverProcess` per planning process serves every ``ompl`` planner in it. It is
  started on the first plan (creating planners stays cheap), with the ``spawn`` method: a
  fresh interpreter inherits none of the caller's threads, locks or file descriptors. It
  imports OMPL once and then waits for requests.
* For each request it forks a short-lived solver (the spawned process has one thread, so
  forking it is safe), which seeds OMPL's RNG, solves, sends the reply and ``os._exit``\\s.
  Every request therefore starts from the same OMPL state, so equal requests and seeds give
  equal paths however many plans came before; a crash or hang in OMPL kills only that
  solver (the parent waits ``solve_time_s`` plus a grace period, then kills it); and the
  bindings' exit-time leak report is never printed.
* The caller's thread waits on a pipe (GIL released) and holds a lock, so plans from several
  threads take turns.
* Shutdown: :func:`shutdown` (also run at interpreter exit) asks the process to stop, joins it
  and closes the pipe; the process also stops on end-of-file, when the parent dies. A process
  forked from the parent drops the inherited handle instead of using its parent's child.

Where no child process can be started -- inside a daemonic process such as a
``multiprocessing.Pool`` worker, which may not have children -- :func:`solve` solves in the
calling process instead: it then holds the GIL for the whole solve, and OMPL's RNG takes only the
first seed of the process (plans are reproducible per run, not per request).
"""

from __future__ import annotations

import atexit
import contextlib
import logging
import multiprocessing
import os
import signal
import threading
from typing import TYPE_CHECKING

from .messages import SolveReply, SolveRequest

if TYPE_CHECKING:
    from multiprocessing.connection import Connection
    from multiprocessing.process import BaseProcess

logger = logging.getLogger(__name__)

GRACE_S = 3.0
"""How long past ``solve_time_s`` a solver may take (fork, setup, simplification) before it is
killed, s."""
STARTUP_TIMEOUT_S = 60.0
"""How long the solver process may take to start (a fresh interpreter importing OMPL), s."""
_JOIN_TIMEOUT_S = 5.0


class SolverProcess:
    """A spawned process that forks one OMPL solver per request (see the module docstring)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._process: BaseProcess | None = None
        self._connection: Connection | None = None
        self._owner_pid = os.getpid()

    @property
    def pid(self) -> int | None:
        """The process id while the process runs, else None."""
        process = self._process
        return process.pid if process is not None and process.is_alive() else None

    def solve(self, request: SolveRequest) -> SolveReply:
        """Solve ``request`` in a forked solver, starting the process first if needed.

        Raises
        ------
        OSError
            When the process cannot be started (the caller may solve in-process instead).
        """
        with self._lock:
            self._adopt()
            if self._connection is None:
                self._start()
            connection = self._connection
            assert connection is not None
            try:
                connection.send(request)
                if connection.poll(request.solve_time_s + 2 * GRACE_S):
                    return connection.recv()
                reason = f"did not answer within {request.solve_time_s + 2 * GRACE_S:.1f} s"
            except (EOFError, OSError) as error:
                reason = f"failed ({error.__class__.__name__}: {error})"
            self._stop()
            return SolveReply("error", message=f"the OMPL solver process {reason}; restarting it")

    def close(self) -> None:
        """Stop the process (if it runs) and close the pipe; solving again restarts it."""
        with self._lock:
            self._adopt()
            self._stop()

    def _start(self) -> None:
        context = multiprocessing.get_context("spawn")
        parent_end, child_end = context.Pipe()
        process = context.Process(target=serve, args=(child_end,), name="fleetd-ompl", daemon=True)
        try:
            process.start()
        except BaseException:
            parent_end.close()
            raise
        finally:
            child_end.close()
        self._process, self._connection = process, parent_end
        # the first request's deadline must not pay for the interpreter start and imports
        try:
            ready = parent_end.poll(STARTUP_TIMEOUT_S) and parent_end.recv() == "ready"
        except (EOFError, OSError):
            ready = False
        if not ready:
            self._stop()
            raise OSError(f"the OMPL solver process did not start within {STARTUP_TIMEOUT_S:g} s")
        logger.debug("started the OMPL solver process (pid %d)", process.pid)

    def _stop(self) -> None:
        process, connection = self._process, self._connection
        self._process = self._connection = None
        if connection is not None:
            with contextlib.suppress(OSError):
                connection.send(None)
            connection.close()
        if process is not None:
            process.join(_JOIN_TIMEOUT_S)
            if process.is_alive():
                process.kill()
                process.join()
            process.close()

    def _adopt(self) -> None:
        """In a process forked from the owner, forget the owner's child (it is not ours)."""
        if self._owner_pid == os.getpid():
            return
        if self._connection is not None:
            self._connection.close()  # our copy of the descriptor only
        self._process = self._connection = None
        self._owner_pid = os.getpid()
        self._lock = threading.Lock()


_shared: SolverProcess | None = None
_shared_lock = threading.Lock()


def shared_process() -> SolverProcess:
    """The one :class:`SolverProcess` of this process (created, not yet started, on first use)."""
    global _shared
    with _shared_lock:
        if _shared is None:
            _shared = SolverProcess()
            atexit.register(shutdown)
        return _shared


def shutdown() -> None:
    """Stop the shared solver process if it runs (idempotent; also run at interpreter exit)."""
    if _shared is not None:
        _shared.close()


def can_start_children() -> bool:
    """False inside a daemonic process (a ``multiprocessing.Pool`` worker), which may not."""
    return not multiprocessing.current_process().daemon


def solve(request: SolveRequest) -> SolveReply:
    """Solve in the shared solver process, or in this process where none can be started."""
    if can_start_children():
        try:
            return shared_process().solve(request)
        except OSError as error:
            logger.warning("cannot start the OMPL solver process (%s): solving in-process", error)
    from . import solver  # ompl loads here, only when this process must solve itself

    return solver.solve(request)


# -- the spawned process ----------------------------------------------------------------------


def serve(connection: Connection) -> None:
    """The spawned process's loop: fork a solver per request until ``None`` or end-of-file."""
    # Ctrl-C reaches the whole process group: the parent decides when this process stops
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from . import solver

    solver.warm_up()
    try:
        connection.send("ready")
    except OSError:
        os._exit(0)
    while True:
        try:
            request = connection.recv()
        except (EOFError, OSError):
            break
        if request is None:
            break
        try:
            connection.send(_solve_in_fork(request, connection))
        except OSError:
            break
    connection.close()
    os._exit(0)  # nothing to clean up; skips the bindings' exit-time leak report


def _solve_in_fork(request: SolveRequest, connection: Connection) -> SolveReply:
    from . import solver

    reader, writer = multiprocessing.Pipe(duplex=False)
    pid = os.fork()
    if pid == 0:  # the solver: seed, solve, answer, vanish
        code = 1
        try:
            connection.close()
            reader.close()
            writer.send(solver.solve(request))
            code = 0
        finally:
            os._exit(code)
    writer.close()
    reply: SolveReply | None = None
    killed = False
    try:
        if reader.poll(request.solve_time_s + GRACE_S):
            reply = reader.recv()
        else:
            os.kill(pid, signal.SIGKILL)
            killed = True
    except EOFError:
        pass
    finally:
        reader.close()
        _, status = os.waitpid(pid, 0)
        with contextlib.suppress(FileNotFoundError):  # left behind by a killed solver
            os.unlink(solver.log_path(pid))
    if reply is not None:
        return reply
    if killed:
        what = f"ran past solve_time_s={request.solve_time_s:g} s + {GRACE_S:g} s and was killed"
    elif os.WIFSIGNALED(status):
        what = f"was killed by signal {os.WTERMSIG(status)}"
    else:
        what = f"exited with code {os.waitstatus_to_exitcode(status)} without an answer"
    return SolveReply("error", message=f"the OMPL solver {what}")
