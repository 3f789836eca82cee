"""The execution algorithm (thesis 5.7) over many sample functions, in lockstep.

Every sample function (run) has its own random streams, derived from the seed alone
(:mod:`hgdl.runtime.streams`), so a run's trajectory does not depend on which other runs share its
batch or process.

One task run of the execution algorithm, for all runs at once:

1. the true state advances (schedule, Markov chains); the machine uses it if it observes it,
   else its own estimate (the initial state);
2. step 4: a task is derived from the command's start symbol by random choice of productions;
3. step 5, position by position: each run chooses an algorithm for its event (a), executes it (b),
   reads the outcome and updates the bottom stage (c); an event declared ``abort`` ends the task
   on failure;
4. steps 6-7: every subset expanded in the derivation updates its probabilities;
5. the statistics of the iteration are recorded (:mod:`hgdl.runtime.series`,
   :mod:`hgdl.runtime.accumulation`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from hgdl.runtime import workers
from hgdl.runtime.accumulation import Accumulator, Partial
from hgdl.runtime.commands import CommandIssuer
from hgdl.runtime.dynamics import StateDynamics
from hgdl.runtime.executor import Executor, build_world, check_verdicts
from hgdl.runtime.hlsa import HLSA
from hgdl.runtime.kernel import attach as attach_kernel
from hgdl.runtime.kernel.statistics import block_series
from hgdl.runtime.program import Program
from hgdl.runtime.regret import known_table
from hgdl.runtime.series import Series
from hgdl.runtime.streams import ChoiceStreams, PlantStreams
from hgdl.runtime.uniforms import Layout, Overflow, TaskUniforms, pick, task_width, widened
from hgdl.runtime.views import Views, detects
from hgdl.runtime.world_hooks import WorldHooks

if TYPE_CHECKING:
    from hgdl.runtime.detection import Detection
    from hgdl.runtime.estimation import Estimation

_CHUNK = 64  # iterations of uniforms drawn at once per run
#: regret is recorded for machines with at most this many full states (the occupancy of the
#: true states is a series per state)
MAX_REGRET_STATES = 256


def estimation_of(program: Program, run_ids: np.ndarray) -> Views:
    """Steps 8-9 for ``run_ids``: the estimators (:class:`hgdl.runtime.estimation.Estimation`,
    imported here) where some view of the believed state reads one, else the views alone."""
    views = Views(program)
    if not views.active:
        return views
    from hgdl.runtime.estimation import Estimation

    return Estimation(program, run_ids)


def detection_of(program: Program, hlsa: HLSA, runs: int, stage: str) -> Detection | None:
    """Change detection of ``stage`` ("bottom" or "top", :mod:`hgdl.runtime.detection`,
    imported here) for ``runs`` sample functions, or None where no detector watches it."""
    if not detects(program, stage):
        return None
    from hgdl.runtime.detection import Detection

    return Detection(program, hlsa.bottom if stage == "bottom" else hlsa.top, runs, stage)


class Lockstep:
    """A group of sample functions simulated in lockstep (the runs of one process)."""

    def __init__(
        self,
        program: Program,
        run_ids: np.ndarray,
        command: int | None = 0,
        learn: bool = True,
        gather: tuple[str, ...] = (),
        whole: int | None = None,
        terms: bool = True,
        runs: int | None = None,
        iterations: int | None = None,
    ) -> None:
        """``learn=False`` executes tasks without updating anything: choices stay at the initial
        probabilities (Monte Carlo estimation of reliabilities, ``hgdl analyze --samples``).
        ``gather`` names series kept per run and iteration (``hgdl.runtime.spread``); when it is
        not empty, each run's task success is kept too.  ``command`` is issued at every task run;
        None issues from the machine's command process (:mod:`hgdl.runtime.commands`).
        ``whole``: these are all the simulation's runs; the gathered series are reduced to their
        spread block by block, keeping the first ``whole`` runs' values (``Partial.reduced``).
        ``terms``: record the entropies in the believed state and the command terms
        (:data:`hgdl.runtime.entropies.TERMS`; False: not computed).  ``runs`` x
        ``iterations``: the simulation's (its runs, this group's among them; default: these,
        for the ``simulation`` settings' iterations), which choose the layout of the subset
        automata's series (:func:`hgdl.runtime.subset_series.sparse`)."""
        self.program = program
        self.learn = learn
        self.gather = gather
        self.whole = whole
        self.run_ids = np.asarray(run_ids, dtype=np.int64)
        self.issuer = CommandIssuer(program, command)
        n = len(self.run_ids)
        self.issued = np.zeros(n, dtype=np.int64)
        self.n = n
        self.hlsa = HLSA(program, n)
        self.dynamics = StateDynamics(program)
        #: steps 8-9 (docs/state.md): the views of the believed state, an Estimation where
        #: they read estimators; change detection of each stage, None where none watches
        self.estimation = estimation_of(program, self.run_ids)
        self.detection = detection_of(program, self.hlsa, n, "bottom")
        self.subset_detection = detection_of(program, self.hlsa, n, "top")
        m = program.machine
        self.layout = Layout.of(
            m.max_derivation_steps,
            m.max_task_length,
            self.dynamics.uniforms_per_task,
            self.hlsa.top.uniforms,
            self.hlsa.bottom.uniforms,
            self.issuer.uniforms,
            program.production_events.shape[1],
        )
        seed = program.seed
        #: every run's choice stream (drawn in C by the compiled kernel until a numpy
        #: generator of it is asked for: :meth:`numpy_generators`) and plant generator (made when
        #: first read)
        self.choice = ChoiceStreams(seed, self.run_ids)
        self.plant_rngs = PlantStreams(seed, self.run_ids)
        self.overflow = Overflow(seed, self.run_ids)  # derivations past the layout's head
        #: the width of the task arrays: the longest task so far (hgdl.model.cost.task_width)
        self.width = task_width(self.layout.length, self.layout.positions)
        self.worlds: list[Any] = [build_world(program.world) for _ in range(n)]
        self.executor = Executor(program, self.worlds, self.plant_rngs, self.run_ids)
        self.hooks = WorldHooks(program, self.worlds, self.plant_rngs, self.run_ids)
        self.executor.count_verdicts = not learn
        self.state = self.dynamics.initial(n)
        self.believed_fixed = program.state_index(self.dynamics.initial(n))
        self.on_failure_abort = np.array([e.on_failure == "abort" for e in m.events])
        self.single_algorithm = [len(e.algorithms) == 1 for e in m.events]
        self._block: np.ndarray | None = None
        self._block_by_kernel: Any = None  # the kernel that drew the block (None: numpy)
        self._last_task = (
            np.full((self.n, 1), -1, dtype=np.int64),
            np.repeat(self.believed_fixed[:, None], len(self.estimation.views), axis=1),
            np.zeros(self.n),
        )
        self._block_start = 0
        #: every run and where the command's uniform is in a row of the uniforms (step 1)
        self._issue_rows = (np.arange(n), self.layout.issue_choice())
        #: regret (hgdl/runtime/regret.py): what was applied, in which true state
        self.last_algorithms = np.full((n, self.width), -1, dtype=np.int64)
        self.last_true_state = np.zeros(n, dtype=np.int64)
        #: the last task run's task codes, when the compiled kernel computed them (else None:
        #: the accumulator encodes the tasks, hgdl.runtime.task_codes.TaskCodes)
        self.last_codes: np.ndarray | None = None
        regret_known = (
            learn and program.n_states <= MAX_REGRET_STATES
            and known_table(program, self.executor.table)
        )
        self.series = Series(program, self.executor.table if regret_known else None,
                             self.estimation, self.detection is not None,
                             self.subset_detection is not None, terms,
                             n if runs is None else runs,
                             program.machine.simulation.iterations if iterations is None
                             else iterations)
        #: steps 4-7 compiled (hgdl.runtime.kernel), chosen by :meth:`run`; None: numpy
        self.kernel: Any = None

    def numpy_generators(self) -> list[np.random.Generator]:
        """Every run's choice generator, numpy's: hands the choice streams over to them
        (:meth:`hgdl.runtime.streams.ChoiceStreams.numpy_generators`; made, where the kernel
        drew in C, at the state it drew to, and from then on the kernel draws through them)."""
        return self.choice.numpy_generators()

    def renew_worlds(self) -> None:
        """Give every run a new world model (a fresh sample function's), in place."""
        self.worlds[:] = [build_world(self.program.world) for _ in self.worlds]
        self.hooks.renewed()

    @functools.cached_property
    def rounds(self) -> Callable[..., Iterator[tuple[int, np.ndarray, np.ndarray]]]:
        """The rounds of step 5 (:mod:`hgdl.runtime.rounds`): implementations' runs merged into
        fewer calls, a table-driven machine's by position; imported on the numpy path's first
        task run (the compiled kernel does step 5 itself)."""
        from hgdl.runtime import rounds

        return rounds.merged if self.program.implemented else rounds.by_position

    def uniforms(self, iteration: int) -> np.ndarray:
        """This task run's uniforms, shape (n, layout.size) (a view); drawn per run in blocks
        of :data:`_CHUNK` task runs, each run's straight into its rows (runs, task runs, ...);
        by the compiled kernel where it runs, the same numbers into (task runs, runs, ...), so
        that a task run's rows are contiguous (:meth:`Kernel.draw`; the kernel reads them in
        place)."""
        if self._block is None or iteration - self._block_start >= _CHUNK:
            self._block_start = iteration
            size = self.layout.size
            shape = (_CHUNK, self.n, size) if self.kernel is not None else (self.n, _CHUNK, size)
            if self._block is None or self._block.shape != shape:
                self._block = np.empty(shape)
            self._block_by_kernel = self.kernel
            if self.kernel is not None:
                self.kernel.draw(self._block)
            else:
                for g, rows in zip(self.numpy_generators(), self._block, strict=True):
                    g.random(out=rows)
        row = iteration - self._block_start
        if self._block_by_kernel is None:  # (the block's layout, whoever drew it)
            return self._block[:, row]
        return self._block[row]

    def believe(self, iteration: int, true_s: np.ndarray) -> np.ndarray:
        """Steps 8-9: the full state each view believes, (views, runs) (hgdl.runtime.estimation);
        without estimators, the true state (``observed yes``) or the initial one."""
        if not self.estimation.active:
            return (true_s if self.program.observed else self.believed_fixed)[None]
        est = cast("Estimation", self.estimation)
        est.read(iteration, self.state, self.worlds, self.plant_rngs)
        return est.believe(self.state, true_s)

    def derive(self, believed: np.ndarray, u: TaskUniforms) -> tuple[np.ndarray, ...]:
        """Step 4: random leftmost derivation from the start symbol, every run at once.

        ``believed``: (views, n) full states; each subset reads its macro-state's view.

        Returns:
            (tasks (n, L) event indices -1 padded, lengths (n,), automata (n, D), slots (n, D)).
        """
        prog, lay, n = self.program, self.layout, self.n
        tasks = np.full((n, self.width), -1, dtype=np.int64)
        lengths = np.zeros(n, dtype=np.int64)
        automata = np.full((n, lay.derivation), -1, dtype=np.int64)
        slots = np.full((n, lay.derivation), -1, dtype=np.int64)
        nt = prog.start[self.issued].astype(np.int64)
        for d in range(lay.steps):
            act = np.flatnonzero(nt >= 0)
            if len(act) == 0:
                break
            if d == automata.shape[1]:  # past the head
                more = min(lay.steps, 2 * d)
                automata, slots = widened(automata, more), widened(slots, more)
            macro = believed[self.estimation.subset_view[nt[act]], act]
            a, k, pid, nt[act] = self.hlsa.derive_production(
                act, nt[act], macro, u.production(act, d)
            )
            automata[act, d] = a
            slots[act, d] = k
            for ev in prog.production_events[pid].T:
                put = act[(ev >= 0) & (lengths[act] < lay.length)]
                evp = ev[(ev >= 0) & (lengths[act] < lay.length)]
                longest = int(lengths[put].max(initial=-1)) + 1
                if longest > tasks.shape[1]:
                    tasks = widened(tasks, task_width(lay.length, longest))
                tasks[put, lengths[put]] = evp
                lengths[put] += 1
        u.derived(lengths)
        self.width = tasks.shape[1]
        return tasks, lengths, automata, slots

    def step(self, iteration: int) -> tuple[np.ndarray, np.ndarray]:
        """One task run of every run.  Returns (tasks (n, L), y_task (n,) bool)."""
        prog, lay = self.program, self.layout
        u = self.uniforms(iteration)
        self.dynamics.advance(self.state, iteration, u[:, lay.chain()])
        true_s = prog.state_index(self.state)
        self.issued = self.issuer.issue(
            iteration, true_s, pick(u, *self._issue_rows),
            lambda names: self.hooks.features(iteration, names, self.state, true_s))
        if prog.world is not None:
            self.hooks.begin_task(iteration, self.state, true_s)
        believed = self.believe(iteration, true_s)
        self.last_true_state = true_s
        self.last_codes = None
        if self.kernel is not None:  # the same steps 4-7, compiled
            done = self.kernel.task_run(u, self.issued, believed[0], true_s)
            if done is not None:  # (None: a derivation went past the head, see below)
                tasks, self.last_algorithms, met, spent = done
                self._last_task = (tasks, believed.T, spent)
                self.last_codes = self.kernel.codes
                return tasks, met
        event_view = self.estimation.event_view
        draws = TaskUniforms(u, lay, self.overflow)
        tasks, lengths, automata, slots = self.derive(believed, draws)
        #: the algorithm applied at each position (-1: none), and the true state (regret.py)
        self.last_algorithms = np.full(tasks.shape, -1, dtype=np.int64)
        met = np.ones(self.n, dtype=bool)
        alive = np.ones(self.n, dtype=bool)
        spent = np.zeros(self.n)
        from hgdl.runtime.rounds import at_positions  # (step 5 of the numpy path only)

        for e, runs, l in self.rounds(tasks, lengths, alive):  # hgdl.runtime.rounds
            a = prog.event_automaton[e, believed[event_view[e], runs]]
            if self.single_algorithm[e]:  # nothing to choose (the same result, cheaper)
                alg = np.zeros(len(runs), dtype=np.int64)
            else:
                alg = self.hlsa.choose_algorithm(runs, a, at_positions(draws.choice, runs, l))
            self.last_algorithms[runs, l] = alg
            y = self.executor.execute(
                iteration,
                int(e),
                runs,
                alg,
                true_s[runs],
                self.state[runs],
                at_positions(draws.outcome, runs, l),  # type: ignore[arg-type]
            )
            if self.learn:
                self.hlsa.update_event(runs, a, alg, y.astype(float))
                if self.detection is not None:
                    self.detection.observe(iteration, runs, a, y.astype(float))
            spent[runs] += prog.bottom.cost[a, alg]
            met[runs] &= y
            if self.on_failure_abort[e]:
                alive[runs] &= y
        y_task = met
        if prog.world is not None and prog.direct.any():
            verdicts = self.hooks.task_verdict()
            check_verdicts(verdicts, self.program.machine.world)
            y_task = np.array(
                [m if v is None else bool(v) for m, v in zip(met, verdicts, strict=True)]
            )
        for d in range(lay.steps if self.learn else 0):
            runs = np.flatnonzero(automata[:, d] >= 0)
            if len(runs) == 0:
                break
            self.hlsa.update_subset(
                runs, automata[runs, d], slots[runs, d], y_task[runs].astype(float)
            )
            if self.subset_detection is not None:
                self.subset_detection.observe(iteration, runs, automata[runs, d],
                                              y_task[runs].astype(float))
        self._last_task = (tasks, believed.T, spent)
        return tasks, met

    def snapshot(self, copy: bool = True) -> dict[str, np.ndarray]:
        """The raw learning arrays after the current task run (runs first) that the recorded
        series read (:class:`hgdl.runtime.series.Series`): copies, or with ``copy=False`` the
        live arrays (read before the next task run, as the accumulator does)."""
        b, t = self.hlsa.bottom, self.hlsa.top
        raw = {
            "bp": b.probabilities(),
            "br": b.reliabilities(),
            "bn": b.state["observations"],
            "bu": b.state["updates"],
            "tp": t.probabilities(),
            "tr": t.reliabilities(),
            "tu": t.state["updates"],
            "tasks": self._last_task[0],
            "believed": self._last_task[1],
            "spent": self._last_task[2],
            **({"applied": self.last_algorithms} if self.series.regret_table is not None
               else {}),
            "true": self.last_true_state,
            **({"alarms": self.detection.alarms.astype(float)}
               if self.detection is not None else {}),
            **({"subset_alarms": self.subset_detection.alarms.astype(float)}
               if self.subset_detection is not None else {}),
            **self.estimation.snapshot(),
            "command": self.issued,
        }
        return {k: v.copy() for k, v in raw.items()} if copy else raw

    def run(
        self,
        iterations: int,
        progress: Callable[[int], None] | None = None,
        stop: Callable[[], bool] | None = None,
    ) -> Partial:
        """Simulate ``iterations`` task runs (fewer if interrupted) and return the statistics,
        accumulated exactly (:class:`hgdl.runtime.accumulation.Accumulator`)."""
        self.kernel = attach_kernel(self, iterations)
        acc = Accumulator(
            iterations, self.n, len(self.program.machine.events), self.series.statistics,
            self.gather, block_series(self.kernel, self.series, self.n), self.whole,
            self.series.sparse,
        )
        try:
            for it in range(iterations):
                if stop is not None and stop():
                    break
                width = self.width
                task_rows, met = self.step(it)
                if self.width != width:  # a longer task: the next buffers are wider
                    acc.flush()
                    acc.buffers.clear()
                acc.record(self.snapshot(copy=False), task_rows, met, self.last_codes)
                if progress is not None:
                    progress(1)
        except KeyboardInterrupt as exc:  # keep what the completed task runs produced
            if acc.done == 0 or workers.foreign_exit(exc):
                raise
        final = self.series.final_values(self.snapshot(copy=False))
        if self.series.belief is not None:  # the machine estimates or detects
            from hgdl.runtime.estimation_report import estimation_final

            final.update(estimation_final(self))
        return acc.partial(final, self.executor.invalid.copy(), self.executor.executions.copy())
