"""Groups of runs on threads of the caller's process, for a table-driven program
(:func:`hgdl.runtime.workers.runs_on_threads`).

A table-driven simulation spends almost all of its CPU time in the C kernels (the table
kernel's task run and its block series, :mod:`hgdl.runtime.kernel`), called through ctypes,
which releases the GIL for the call; numpy's random generators release it while they fill the
uniforms.  The runs are split into groups as for worker processes
(:func:`hgdl.runtime.workers.run_isolated`), each group simulated by its own
:class:`~hgdl.runtime.lockstep.Lockstep` (its own learning and kernel arrays, random streams and
world models) on a thread, and the groups' exact sums merged by the same ``merge``
(:func:`hgdl.runtime.accumulation.merge`): the results are bit-identical whatever the number
of groups, and the program is shared, not copied (no fork, no pickling).

Only what the threads share must be safe to share: the program (read only), the loaded kernel
library (loaded once before the threads start, :func:`hgdl.runtime.kernel.prepare`), the
modules' caches of values that do not change, and the class of a world model, which declares
that its instances share no mutable state beyond their group
(:func:`hgdl.protocol.is_thread_safe`; each group builds its own worlds and calls them from its
thread only).  Each thread runs in a copy of the caller's :mod:`contextvars` context, so
numpy's error state (a context variable) is the caller's.

* Ctrl-C: the main thread waits in short joins, so the KeyboardInterrupt reaches it; it asks
  every group to stop after its current task run and returns what they completed, merged, as
  interrupted (a KeyboardInterrupt when no task run was completed, as for one group).
* An error in one group stops the others after their current task run and is raised once, as it
  would be with one group.
* ``progress(iterations)``: the mean task runs completed per group, called from the main thread.
"""

from __future__ import annotations

import contextvars
import signal
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from hgdl.errors import HgdlRuntimeError
from hgdl.runtime import workers

if TYPE_CHECKING:
    from hgdl.runtime.accumulation import Partial

#: seconds between two looks of the main thread at the groups (Ctrl-C and progress)
_POLL = 0.05

Work = Callable[[Callable[[int], None], Callable[[], bool]], "Partial"]


class _Group:
    """One group of runs on its thread: its work, its count of task runs, what it ended with."""

    def __init__(self, work: Work, stop: threading.Event, errors: list[BaseException]) -> None:
        self.done = 0
        self.result: Partial | None = None
        #: set when the work returned or raised (``Thread.is_alive`` is not used: a join
        #: interrupted by Ctrl-C can mark a running thread as stopped in Python 3.11)
        self.ended = threading.Event()
        self._work, self._stop, self._errors = work, stop, errors
        context = contextvars.copy_context()  # the caller's numpy error state
        self.thread = threading.Thread(target=context.run, args=(self._run,), daemon=True,
                                       name="hgdl-group")

    def _tick(self, k: int) -> None:
        self.done += k  # written by this group's thread only

    def _run(self) -> None:
        try:
            self.result = self._work(self._tick, self._stop.is_set)
        except BaseException as exc:  # raised again in the main thread
            self._errors.append(exc)  # in the order the groups failed
            self._stop.set()
        finally:
            self.ended.set()


def _raised(exc: BaseException) -> BaseException:
    """The error to raise for ``exc`` from a group, as :func:`workers.run_in_process` would:
    a SystemExit, GeneratorExit or KeyboardInterrupt raised by code (no signal reaches these
    threads) becomes an error naming what raised it."""
    if not isinstance(exc, (SystemExit, GeneratorExit, KeyboardInterrupt)):
        return exc
    text = f"raised {type(exc).__name__}: {exc}".rstrip(": ")
    return HgdlRuntimeError(f"the simulation {text}")


def _start(running: list[_Group]) -> None:
    """Start every group's thread, a Ctrl-C meanwhile held back until all have started (it
    then arrives at once: no thread is left unstarted or half-started).  A Ctrl-C that arrives
    just before SIGINT is blocked is raised with SIGINT unblocked and no thread started."""
    block = getattr(signal, "pthread_sigmask", None)
    held = None
    if block is not None:
        try:
            held = block(signal.SIG_BLOCK, {signal.SIGINT})
        except KeyboardInterrupt:  # raised once the block was made: undo it
            block(signal.SIG_UNBLOCK, {signal.SIGINT})
            raise
    try:
        for g in running:
            g.thread.start()
    finally:
        if block is not None and held is not None:
            block(signal.SIG_SETMASK, held)


def run_threads(
    groups: list[np.ndarray],
    make_work: Callable[[np.ndarray], Work],
    merge: Callable[[list[Partial]], Partial],
    progress: Callable[[float], None] | None = None,
    meanwhile: Callable[[], None] | None = None,
) -> workers.GroupsOutcome:
    """Simulate each group of runs on its own thread; merge what they produced.

    ``make_work(group)`` returns ``work(tick, stop)`` (as for
    :func:`hgdl.runtime.workers.run_isolated`): it simulates the group, calling ``tick(k)``
    after k task runs and stopping between task runs once ``stop()`` is true.  ``meanwhile()``
    is called once in this thread while the groups run, ``progress`` between waits of at most
    :data:`_POLL` seconds; an error either of them raises stops the groups and is raised once
    they have ended.

    Raises:
        KeyboardInterrupt: Ctrl-C before every group completed a task run.
        BaseException: the first error a group raised (the others stopped), or the error
            ``meanwhile`` or ``progress`` raised.
    """
    stop = threading.Event()
    errors: list[BaseException] = []
    running = [_Group(make_work(group), stop, errors) for group in groups]
    interrupted = False
    with workers.interrupt_guard():
        try:
            try:
                _start(running)
                if meanwhile is not None:
                    meanwhile()
            except KeyboardInterrupt:  # the groups not started yet see ``stop`` at once
                interrupted = True
                stop.set()
                _start([g for g in running if g.thread.ident is None])
            while not all(g.ended.is_set() for g in running):
                try:
                    for g in running:
                        g.ended.wait(_POLL)
                        if progress is not None:
                            progress(sum(g.done for g in running) / len(running))
                except KeyboardInterrupt:  # the groups stop after their current task run
                    interrupted = True
                    stop.set()
        except BaseException:  # ``meanwhile`` or ``progress`` failed: the groups stop first
            stop.set()
            for g in running:
                if g.thread.ident is not None:
                    g.thread.join()
            raise
        for g in running:  # each has ended its work: at most its thread's own exit is left
            g.thread.join()
    if errors:
        error = _raised(errors[0])
        if error is errors[0]:
            raise error
        raise error from None
    parts = [g.result for g in running]
    assert all(p is not None for p in parts)
    merged = merge(parts)  # type: ignore[arg-type]
    if merged.iterations == 0 and interrupted:
        raise KeyboardInterrupt
    return workers.GroupsOutcome(merged, interrupted, 0)
