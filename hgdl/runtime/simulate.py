"""Simulation of many sample functions: runs split into groups, their statistics merged.

Each group of runs is simulated in lockstep (:class:`hgdl.runtime.lockstep.Lockstep`) in this
process, on threads of this process (:mod:`hgdl.runtime.threads`, a table-driven program:
:func:`hgdl.runtime.workers.runs_on_threads`) or in worker processes
(:mod:`hgdl.runtime.workers`); the groups' exact sums merge bit-identically whatever ``jobs``
is (:mod:`hgdl.runtime.accumulation`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from hgdl.errors import HgdlUsageError
from hgdl.records import record
from hgdl.runtime import kernel, memory, workers
from hgdl.runtime.accumulation import Partial, merge
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.program import Program
from hgdl.runtime.world_hooks import hands_generators

#: The largest number of runs one simulation takes: sums of values up to 1 + max_task_length in
#: units of QUANTUM must stay within int64.
MAX_RUNS = 100_000


def _group_work(
    program: Program, iterations: int, command: int | None, gather: tuple[str, ...] = (),
    terms: bool = True, runs: int | None = None,
) -> Callable[[np.ndarray], Callable[[Callable[[int], None], Callable[[], bool]], Partial]]:
    # the program (with its Python callables) reaches the workers by fork, not by pickling
    def make(run_ids: np.ndarray) -> Callable[[Callable[[int], None], Callable[[], bool]], Partial]:
        def work(tick: Callable[[int], None], stop: Callable[[], bool]) -> Partial:
            return Lockstep(program, run_ids, command, gather=gather,
                            terms=terms, runs=runs,
                            iterations=iterations).run(iterations, tick, stop)

        return work

    return make


def import_for_workers(program: Program, streams_in_c: bool = False) -> None:
    """Import here, once, before the fork, what every worker would otherwise import for itself
    at its first task run: the classes of the program's schemes, and numpy's random generators
    where the runs make them (``numpy.random``, with :mod:`hgdl.runtime.seeded`): the choice
    streams where the compiled kernel does not draw them in C (``streams_in_c`` False), the
    plant generators that implementations draw from or that a world model's per-run hook is
    handed (:func:`hgdl.runtime.world_hooks.hands_generators`).  The workers inherit them by
    fork, each saving the imports' CPU time."""
    from hgdl.schemes.registry import scheme_class

    for stage in (program.bottom, program.top):
        for choice in stage.schemes:
            scheme_class(choice.name)
    world = program.world
    if (program.implemented or not streams_in_c
            or (world is not None and hands_generators(world.factory))):
        from hgdl.runtime import seeded  # noqa: F401


@record
class Outcome:
    """The merged statistics of a simulation and whether it completed."""

    partial: Partial
    completed: bool
    elapsed: float


def run_simulation(
    program: Program,
    runs: int,
    iterations: int,
    jobs: int = 1,
    command: int | None = 0,
    progress: Callable[[int, int], None] | None = None,
    gather: tuple[str, ...] = (),
    isolated: bool = False,
    timeout: float | None = None,
    samples: int = 0,
    meanwhile: Callable[[], None] | None = None,
    terms: bool = True,
) -> Outcome:
    """Simulate ``runs`` sample functions for ``iterations`` task runs in ``jobs`` groups.

    With ``jobs > 1`` the groups run on threads of this process when the program's runs may
    share it (:func:`hgdl.runtime.workers.runs_on_threads`) and neither ``isolated`` nor
    ``timeout`` is asked, else in forked worker processes.

    ``progress(done, total)`` is called with the task runs completed so far (summed over runs /
    number of runs, i.e. in iterations).  A KeyboardInterrupt stops the simulation within about one
    task run; what was completed is returned with ``completed`` False.  ``gather``: series kept
    per run (see :class:`Lockstep`).  ``isolated`` runs even a single job in a worker process,
    so foreign code that ends its process is reported (:mod:`hgdl.runtime.workers`);
    ``timeout`` bounds every call into foreign code (seconds).  In this process the gathered
    series are reduced as they come, keeping the first ``samples`` runs' values.
    ``meanwhile()``: the caller's work for after the runs (imports, analyses of the model) done
    in this process while worker processes or threads run them; not called when one group
    runs here.  ``terms``: record the entropies in the believed state and the command terms
    (:data:`hgdl.runtime.entropies.TERMS`; False: they are not computed).
    """
    if runs < 1 or iterations < 1:
        raise HgdlUsageError("runs and iterations must be at least 1")
    if runs > MAX_RUNS:
        raise HgdlUsageError(f"at most {MAX_RUNS} runs per simulation (got {runs})")
    if jobs < 1:
        raise HgdlUsageError("--jobs must be at least 1")
    memory.check_simulation(program, runs, iterations)
    # before any fork: one build, one warning (None: the numpy path draws the streams)
    streams_in_c = kernel.prepare(program, runs, iterations) is not None
    timeout = workers.check_timeout(timeout)
    t0 = time.perf_counter()
    jobs = min(jobs, runs)
    groups = np.array_split(np.arange(runs), jobs)
    if jobs == 1 and not isolated and timeout is None:
        done = [0]

        def tick(k: int) -> None:
            done[0] += k
            if progress is not None:
                progress(done[0], iterations)

        part = workers.run_in_process(
            lambda: Lockstep(program, groups[0], command, gather=gather,
                             whole=samples, terms=terms, runs=runs,
                             iterations=iterations).run(iterations, tick)
        )
        return Outcome(part, part.iterations == iterations, time.perf_counter() - t0)

    def report(done: float) -> None:
        if progress is not None:
            progress(done, iterations)  # type: ignore[arg-type]

    import_for_workers(program, streams_in_c)
    make = _group_work(program, iterations, command, gather, terms, runs)
    if not isolated and timeout is None and workers.runs_on_threads(program):
        from hgdl.runtime import threads  # (several groups only)

        got = threads.run_threads(groups, make, merge, report, meanwhile)
    else:
        got = workers.run_isolated(groups, make, merge, report, timeout, meanwhile)
    assert got.partial is not None
    part = got.partial
    return Outcome(
        part, part.iterations == iterations and not got.interrupted, time.perf_counter() - t0
    )
