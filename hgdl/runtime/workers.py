"""Worker processes for a simulation: foreign code (implementations, world models) that dies,
hangs or misbehaves becomes one clear error naming it, and Ctrl-C always stops within about a
second.

The runs of a simulation are split into groups; each group runs in its own forked process
(:func:`run_isolated`) or, for the Python API's default, in the caller's process
(:func:`run_in_process`); a program that runs no foreign code runs its groups on threads of the
caller's process instead (:func:`runs_on_threads`, :mod:`hgdl.runtime.threads`). Every call into
foreign code is announced with :func:`calling`, so when a worker ends without an answer
(``os._exit``, a segfault, a signal) or overruns the user's time limit, the parent knows which
implementation was running:

* a worker that dies, raises or overruns its limit: the other workers are asked to stop after
  their current task run, their results are merged (``completed`` False) and the failure is
  raised as a :class:`WorkerFailure` carrying them;
* Ctrl-C in the parent: every worker is sent SIGINT, stops after its current task run (or at
  once inside a sleeping implementation) and returns what it completed; a worker that has not
  answered within :data:`GRACE_SECONDS` is killed and its runs are left out.

``KeyboardInterrupt``, ``SystemExit`` and ``GeneratorExit`` raised by an implementation (not by
a real Ctrl-C) are that implementation's errors.
"""

from __future__ import annotations

import _signal  # (the built-in: ``signal`` makes enums of the signals at its import, ~1 ms)
import contextlib
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

import numpy as np

from hgdl.errors import HgdlError, HgdlRuntimeError, HgdlUsageError
from hgdl.protocol import is_thread_safe
from hgdl.records import record

if TYPE_CHECKING:
    from multiprocessing.connection import Connection

    from hgdl.runtime.accumulation import Partial
    from hgdl.runtime.program import Program

#: Seconds a worker has to answer after Ctrl-C before it is killed.
GRACE_SECONDS = 1.0
_POLL = 0.05
_LABEL_BYTES = 1024


# ------------------------------------------------------------------ who is running now
class _Current:
    """The foreign code this process is running (a label), and since when."""

    label: str | None = None
    started: float = 0.0
    shared_label: Any = None  # RawArray('c') in a worker process, read by the parent
    shared_started: Any = None  # RawValue('d')
    guarded: bool = False  # SIGINTs are recorded (interrupt_guard or a worker process)
    signalled: bool = False  # a real SIGINT arrived (not a KeyboardInterrupt raised by code)
    signalled_during: str | None = None


def calling(label: str | None) -> None:
    """Announce that foreign code ``label`` starts now (``None``: hgdl's own code again)."""
    _Current.label = label
    if _Current.shared_label is not None:
        _Current.shared_label.value = (label or "").encode("utf-8", "replace")[: _LABEL_BYTES - 1]
        _Current.shared_started.value = time.monotonic()


def current() -> str | None:
    """The label of the foreign code running now, if any."""
    return _Current.label


def foreign_exit(exc: BaseException) -> bool:
    """Whether ``exc`` is a process-ending exception raised by foreign code, not by a signal."""
    if isinstance(exc, KeyboardInterrupt):
        return _Current.guarded and not _Current.signalled
    return isinstance(exc, (SystemExit, GeneratorExit))


def _on_sigint(signum: int, frame: Any) -> None:
    if _Current.signalled:  # a second SIGINT while stopping: already on the way out
        return
    _Current.signalled = True
    _Current.signalled_during = _Current.label
    raise KeyboardInterrupt


@contextlib.contextmanager
def interrupt_guard() -> Iterator[None]:
    """Record real SIGINTs (main thread only), so code-raised KeyboardInterrupts are told apart."""
    _Current.signalled = False
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = _signal.getsignal(_signal.SIGINT)
    if previous == _signal.SIG_IGN:
        yield
        return
    _signal.signal(_signal.SIGINT, _on_sigint)
    _Current.guarded = True
    try:
        yield
    finally:
        _signal.signal(_signal.SIGINT, previous)
        _Current.guarded = False
        _Current.label = None


def _failure_text(label: str | None, what: str) -> str:
    return f"{label or 'the simulation'} {what}"


# ------------------------------------------------------------------ results
class WorkerFailure(HgdlRuntimeError):
    """Foreign code failed in a worker; ``partial`` holds what the other workers completed."""

    def __init__(self, message: str, partial: Partial | None = None) -> None:
        super().__init__(message)
        self.partial = partial
        self.results: Any = None  # the Results built from ``partial`` by Machine.simulate

    def __reduce__(self) -> Any:
        return (WorkerFailure, (str(self), None))


@record
class GroupsOutcome:
    """What the groups produced: their merged partial (None if nothing), and how it ended."""

    partial: Partial | None
    interrupted: bool
    dropped_runs: int  # runs of workers killed after Ctrl-C


#: the fewest runs per group: each group repeats the Python of a task run (about 150 - 200 us
#: holding the GIL, and per-run loops such as the uniforms' draws), shared by fewer runs
RUNS_PER_THREAD = 200
#: the C kernels' work per run and task run that does not grow with the learning arrays (the
#: derivation, the draws, the task counts), in entries of the learning arrays (below)
KERNEL_BASE = 8
#: the least work of the C kernels per group and task run, in entries of the learning arrays
#: (:func:`kernel_work` times the group's runs), for which a group of its own pays: measured on
#: this project's machine with the uniforms drawn and the task codes numbered in C (so less
#: GIL-held Python per group), two groups of 500 runs and 10,000 - 11,500 entries each beat one
#: group by 12 - 25 % of wall time (inspection 1000 runs x 20, four_algorithms 1600 x 13, the
#: furnace's thesis 900 x 23; docs/performance.md, "The default by the kernels' work per task
#: run")
GROUP_WORK = 10_000
#: the most bytes of per-run values (the spread over runs) that splitting over threads may hold
#: beyond what one group reducing them block by block holds (hgdl.runtime.memory.spread_bytes)
THREAD_SPREAD_BYTES = 128 * 2**20


def cpus() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def default_jobs(program: Program) -> int | None:
    """The command line's default: every CPU when implementations run (worker processes), else
    None: :func:`thread_jobs`, :meth:`hgdl.Machine.simulate`'s default."""
    return cpus() if program.implemented else None


def kernel_work(program: Program) -> int:
    """The C kernels' work per run and task run, in entries of the learning arrays:
    :data:`KERNEL_BASE` plus every entry of both stages' (automata x actions: the task run's
    choices and updates and the block series walk them, :mod:`hgdl.runtime.kernel`).  Measured
    in thread CPU time, the kernels spend 0.06 - 0.11 us per entry and run here (four_algorithms
    13 entries, inspection 20, the furnace's thesis 23, the Markov machine 62, six binary
    variables 96: ``bench/bench_threads.py --work``)."""
    return KERNEL_BASE + int(program.bottom.mask.size) + int(program.top.mask.size)


def thread_jobs(program: Program, runs: int, iterations: int, spread_bytes: float = 0.0) -> int:
    """:meth:`hgdl.Machine.simulate`'s default number of groups.

    For a program whose runs may share this process on threads (:func:`runs_on_threads`) and
    whose task runs the C kernels simulate (without them nearly everything holds the GIL): as
    many groups as there are CPUs, but no more than leave each group at least
    :data:`RUNS_PER_THREAD` runs and :data:`GROUP_WORK` of the kernels' work per task run
    (``runs x`` :func:`kernel_work` ``// GROUP_WORK``), when that is two or more and the
    per-run values held for the spread (``spread_bytes`` more than one group holds) stay within
    :data:`THREAD_SPREAD_BYTES`; else 1 (this process, this thread).  The choice depends on the
    program and the sizes only (the results do not depend on it at all)."""
    n = min(cpus(), runs // RUNS_PER_THREAD, runs * kernel_work(program) // GROUP_WORK)
    if n < 2 or not runs_on_threads(program):
        return 1
    if spread_bytes > THREAD_SPREAD_BYTES or not _compiled(program, runs, iterations):
        return 1
    return n


def _compiled(program: Program, runs: int, iterations: int) -> bool:
    """Whether the C kernels will simulate the program's task runs (the library loaded, or
    built now as :func:`hgdl.runtime.kernel.prepare` builds it for a large job)."""
    from hgdl.runtime import kernel

    return kernel.prepare(program, runs, iterations) is not None


def runs_foreign_code(program: Program) -> bool:
    """Whether the runs call code that may end or hang its process: an implementation (hgdl's
    plant models included: CasADi's C code), a monitor, or a world model from outside hgdl.
    A world model of hgdl's own plants that only begins task runs and gives a trigger its
    features (a table-driven scenario: plain Python and numpy) is not."""
    world = program.world
    if program.implemented or program.monitored:
        return True
    if world is None:
        return False
    module = getattr(world.factory, "__module__", None) or ""
    return not module.startswith("hgdl.plants.")


def runs_on_threads(program: Program) -> bool:
    """Whether groups of the program's runs may share this process on threads
    (:mod:`hgdl.runtime.threads`): no implementation and no monitor, and either no world model
    or one whose class declares itself thread-safe (``__hgdl_thread_safe__ = True``,
    :func:`hgdl.protocol.is_thread_safe`: its instances share no mutable state across groups,
    as the furnace's world does).  Whether such a world model from outside hgdl runs in worker
    processes on the command line is :func:`runs_foreign_code`'s to say."""
    if program.implemented or program.monitored:
        return False
    world = program.world
    return world is None or is_thread_safe(world.factory)


def check_timeout(timeout: float | None) -> float | None:
    """``timeout`` as a positive number of seconds (or None)."""
    if timeout is None:
        return None
    if not (isinstance(timeout, (int, float)) and np.isfinite(timeout) and timeout > 0):
        raise HgdlUsageError(f"the time limit must be a positive number of seconds (got {timeout})")
    return float(timeout)


# ------------------------------------------------------------------ in the caller's process
def run_in_process(work: Callable[[], Partial]) -> Partial:
    """Run ``work`` here; foreign ``SystemExit``/``GeneratorExit``/``KeyboardInterrupt`` become
    errors naming the code that raised them."""
    with interrupt_guard():
        try:
            return work()
        except HgdlError:
            raise
        except BaseException as exc:
            if not foreign_exit(exc):
                raise
            raise HgdlRuntimeError(
                _failure_text(current(), f"raised {type(exc).__name__}: {exc}".rstrip(": "))
            ) from None


# ------------------------------------------------------------------ in worker processes
def _child(
    conn: Connection,
    work: Callable[[Callable[[int], None], Callable[[], bool]], Partial],
    counter: Any,
    stop: Any,
    label: Any,
    started: Any,
) -> None:
    """A worker: run ``work``, send ``(kind, payload)`` and leave without running exit hooks."""
    _Current.shared_label, _Current.shared_started = label, started
    _Current.signalled = False
    _Current.guarded = True
    _signal.signal(_signal.SIGINT, _on_sigint)
    _signal.signal(_signal.SIGTERM, _signal.SIG_DFL)

    def tick(k: int) -> None:
        with counter.get_lock():
            counter.value += k

    message: tuple[str, Any]
    try:
        try:
            part = work(tick, stop.is_set)
            if _Current.signalled:
                message = ("interrupted", (part, _Current.signalled_during))
            else:
                message = ("ok", part)
        except KeyboardInterrupt:  # interrupted before one task run was complete
            if not _Current.signalled:
                raise
            message = ("interrupted", (None, _Current.signalled_during))
    except HgdlError as exc:
        message = ("error", str(exc))
    except BaseException as exc:  # foreign code ended the worker's work: name it
        text = f"raised {type(exc).__name__}: {exc}".rstrip(": ")
        message = ("error", _failure_text(current(), text))
    _signal.signal(_signal.SIGINT, _signal.SIG_IGN)
    native = sys.modules.get("hgdl.native")  # not imported: the worker compiled nothing
    if native is not None:  # the worker leaves without the command's end: said here
        native.warn_others()
    try:
        conn.send(message)
    except Exception as exc:  # e.g. unpicklable: say so rather than die silently
        conn.send(("error", f"a worker could not send its results ({type(exc).__name__}: {exc})"))
    conn.close()


def _death(process: Any) -> str:
    code = process.exitcode
    if code is not None and code < 0:
        try:
            import signal  # (its names of the signals)

            return f"killed its worker process (signal {signal.Signals(-code).name})"
        except ValueError:
            return f"killed its worker process (signal {-code})"
    return f"ended its worker process (exit code {code})"


def run_isolated(
    groups: list[np.ndarray],
    make_work: Callable[
        [np.ndarray], Callable[[Callable[[int], None], Callable[[], bool]], Partial]
    ],
    merge: Callable[[list[Partial]], Partial],
    progress: Callable[[float], None] | None = None,
    timeout: float | None = None,
    meanwhile: Callable[[], None] | None = None,
) -> GroupsOutcome:
    """Run each group of runs in its own forked process.

    ``make_work(group)`` returns ``work(tick, stop)`` which simulates the group (``tick(k)`` after
    k task runs, stopping between task runs once ``stop()`` is true).  ``progress(iterations)``
    is called with the mean task runs completed per worker.  ``timeout`` bounds each call into
    foreign code (seconds; None: no limit).  ``meanwhile()`` is called once in this process
    while the workers run (work of the caller's for after them, e.g. imports; a Ctrl-C during
    it is one like any other).

    Raises:
        WorkerFailure: a worker raised, died or overran ``timeout``; carries the others' merge.
        KeyboardInterrupt: Ctrl-C before any worker completed a task run.
    """
    import multiprocessing  # only where runs are forked (about 30 ms of imports)

    ctx = multiprocessing.get_context("fork")
    counter = ctx.Value("q", 0)
    stop = ctx.Event()
    sys.stdout.flush()
    sys.stderr.flush()
    workers: list[dict[str, Any]] = []
    try:
        for group in groups:
            receive, send = ctx.Pipe(duplex=False)
            label = ctx.RawArray("c", _LABEL_BYTES)
            started = ctx.RawValue("d", 0.0)
            process = ctx.Process(
                target=_child,
                args=(send, make_work(group), counter, stop, label, started),
                daemon=True,
            )
            process.start()
            send.close()
            workers.append(
                {"process": process, "conn": receive, "label": label, "started": started,
                 "runs": len(group), "result": None, "done": False}
            )
        return _supervise(workers, stop, counter, merge, progress, timeout, meanwhile)
    finally:
        for w in workers:
            if w["process"].is_alive():
                w["process"].kill()
            w["process"].join(timeout=5)
            w["conn"].close()


def _supervise(
    workers: list[dict[str, Any]],
    stop: Any,
    counter: Any,
    merge: Callable[[list[Partial]], Partial],
    progress: Callable[[float], None] | None,
    timeout: float | None,
    meanwhile: Callable[[], None] | None,
) -> GroupsOutcome:
    from multiprocessing.connection import wait

    failure: str | None = None
    interrupted = False
    deadline: float | None = None  # after Ctrl-C or a failure: when stragglers are killed

    def finish(w: dict[str, Any], kind: str, payload: Any) -> None:
        nonlocal failure
        w["done"] = True
        if kind == "ok":
            w["result"] = payload
        elif kind == "interrupted":
            part, during = payload
            w["result"] = part
            if not interrupted and failure is None:  # the worker was not asked to stop
                failure = _failure_text(during, "sent an interrupt signal (SIGINT)")
        else:
            failure = failure or payload

    def ask_to_stop() -> None:
        nonlocal deadline
        stop.set()
        if deadline is None:
            deadline = time.monotonic() + GRACE_SECONDS

    while not all(w["done"] for w in workers):
        try:
            if meanwhile is not None:
                later, meanwhile = meanwhile, None
                later()
            pending = [w for w in workers if not w["done"]]
            ready = wait([w["conn"] for w in pending] + [w["process"].sentinel for w in pending],
                         timeout=_POLL)
            for w in pending:
                if w["conn"] in ready:
                    try:
                        kind, payload = w["conn"].recv()
                    except (EOFError, OSError):
                        w["process"].join(timeout=1)
                        kind = "error"
                        payload = _failure_text(_label_of(w), _death(w["process"]))
                    finish(w, kind, payload)
                elif w["process"].sentinel in ready:
                    w["process"].join(timeout=1)
                    finish(w, "error", _failure_text(_label_of(w), _death(w["process"])))
                elif _overran(w, timeout) and not interrupted:
                    label = _label_of(w)
                    w["process"].kill()
                    w["process"].join(timeout=5)
                    finish(w, "error", _failure_text(
                        label, f"did not return within the time limit of {timeout:g} s"))
            if failure is not None:
                ask_to_stop()
            if deadline is not None and time.monotonic() > deadline:
                for w in workers:
                    if not w["done"]:
                        w["process"].kill()
                        w["process"].join(timeout=5)
                        w["done"] = True
            if progress is not None:
                progress(counter.value / len(workers))
        except KeyboardInterrupt:
            interrupted = True
            ask_to_stop()
            for w in workers:
                if not w["done"] and w["process"].pid is not None:
                    with contextlib.suppress(OSError):
                        os.kill(w["process"].pid, _signal.SIGINT)
    parts = [w["result"] for w in workers if w["result"] is not None]
    dropped = sum(w["runs"] for w in workers if w["result"] is None)
    merged = merge(parts) if parts else None
    if failure is not None:
        raise WorkerFailure(failure, merged)
    if merged is None:
        raise KeyboardInterrupt
    return GroupsOutcome(merged, interrupted or dropped > 0, dropped)


def _overran(worker: dict[str, Any], timeout: float | None) -> bool:
    """Whether the worker's current call into foreign code has run longer than ``timeout``."""
    if timeout is None or not _label_of(worker):
        return False
    return time.monotonic() - float(worker["started"].value) > timeout


def _label_of(worker: dict[str, Any]) -> str | None:
    raw = worker["label"].value
    return raw.decode("utf-8", "replace") if raw else None
