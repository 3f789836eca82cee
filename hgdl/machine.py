"""A compiled machine: the public object users load, simulate, and drive on-line.

``hgdl.load(path)`` / ``hgdl.loads(text)`` run the whole pipeline (parse -> build -> analyze ->
compile) and return a :class:`Machine`; its :attr:`Machine.model` is the frozen semantic model.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from hgdl.errors import HgdlError, HgdlUsageError
from hgdl.files import text_name
from hgdl.model import machine as model_types
from hgdl.model.machine import MachineModel
from hgdl.model.observation import Estimator, Sensor
from hgdl.model.settings import effective_settings
from hgdl.runtime.executor import build_world
from hgdl.runtime.program import Program, compile_machine

if TYPE_CHECKING:  # (pathlib is imported where results are read: not by a simulation)
    from pathlib import Path

    from hgdl.runtime.results import Results


def _fingerprint(model: MachineModel, scenario: str | None) -> str:
    """A hash of what shapes the learning state: names, costs, grammar, states, settings."""
    import json  # here: only a learner's state file reads the fingerprint

    from hgdl.native import sha256

    parts: list[Any] = [model.name, scenario]
    parts.append([(v.name, v.values, v.initial) for v in model.environment.variables])
    for e in model.events:
        parts.append(
            (
                e.name,
                e.sees,
                [(a.name, a.cost, a.probability, a.prior, a.confidence) for a in e.algorithms],
            )
        )
    parts.append(
        [(p.id, p.command, p.premise, p.events, p.next, p.probability) for p in model.productions]
    )
    parts.append(_learning_key(model.learning))
    environment = effective_settings(model, scenario).environment
    chosen = dict(environment.estimates)
    own = [dict(e.estimates) for e in model.events]
    if chosen or any(own):  # the estimated state (docs/state.md) shapes the learner's state too
        parts.append([chosen, own])
        used = set(chosen.values()).union(*(o.values() for o in own))
        parts.append([_estimator_key(e) for e in environment.estimators if e.name in used])
    text = json.dumps(parts, sort_keys=True, default=str)
    return str(sha256(text.encode()).hexdigest()[:32])


def _estimator_key(estimator: Estimator) -> list[Any]:
    """What an estimator in use contributes to the fingerprint: a sensor's confusion table and
    filter (its model and what the machine acts on), a monitor's implementation and classifier
    (paths and parameters), so a state file saved under one is refused by a machine with
    another (its estimates and beliefs were formed by it)."""
    if isinstance(estimator, Sensor):
        return [estimator.name, estimator.variable, estimator.confusion, estimator.model,
                estimator.act]
    classifier = None if estimator.classifier is None else dict(estimator.classifier[1])
    return [estimator.name, estimator.variable, estimator.path, dict(estimator.parameters),
            estimator.classifier_path, classifier]


def _learning_key(learning: model_types.Learning) -> dict[str, Any]:
    """The machine's learning settings as the fingerprint has always read them: the schemes as
    one ``scheme`` entry, the name alone while both stages use the default (so state files
    saved before stages had schemes of their own still match)."""
    key = dataclasses.asdict(learning)
    if key["detector"] is None:  # machines without change detection keep their fingerprint
        del key["detector"]
    bottom, top = key.pop("bottom_scheme"), key.pop("top_scheme")
    default = dataclasses.asdict(model_types.SchemeChoice())
    key["scheme"] = default["name"] if bottom == top == default else [bottom, top]
    return key


class Machine:
    """A machine compiled for one scenario (or none): simulate it, or drive it on-line."""

    def __init__(self, model: MachineModel, scenario: str | None = None) -> None:
        self.model = model
        self.scenario = scenario
        self.program: Program = compile_machine(model, scenario)

    @functools.cached_property
    def fingerprint(self) -> str:
        """:func:`_fingerprint` of the model and scenario, computed when first read (a learner's
        state file is written or checked)."""
        return _fingerprint(self.model, self.scenario)

    def __repr__(self) -> str:
        scen = f", scenario={self.scenario!r}" if self.scenario else ""
        return f"<hgdl.Machine {self.model.name!r}{scen}>"

    @property
    def name(self) -> str:
        return self.model.name

    def with_scenario(self, scenario: str | None) -> Machine:
        """The same model compiled for another scenario."""
        return Machine(self.model, scenario)

    def program_subset_production(self, automaton: int, slot: int) -> int:
        """The production id in action ``slot`` of top-stage automaton ``automaton``."""
        prog = self.program
        return int(prog.subset_productions[prog.automaton_subset[automaton], slot])

    def make_world(self) -> Any:
        """A new world model instance (None if the machine declares none)."""
        return build_world(self.program.world)

    def simulate(
        self,
        runs: int | None = None,
        iterations: int | None = None,
        seed: int | None = None,
        scenario: str | None = None,
        jobs: int | None = None,
        command: str | None = None,
        progress: Callable[[float, int], None] | None = None,
        samples: int = 0,
        spread: bool = True,
        timeout: float | None = None,
        isolated: bool = False,
        entropy_task: str | Sequence[str] | None = None,
        series: Collection[str] | None = None,
    ):  # -> Results
        """Run the execution algorithm over ``runs`` sample functions (defaults from the file).

        ``jobs`` groups share the runs; the results do not depend on it.  A table-driven
        machine (no implementation or monitor, and no world model or one whose class declares
        itself thread-safe, :func:`hgdl.protocol.is_thread_safe`:
        :func:`~hgdl.runtime.workers.runs_on_threads`) runs its groups on threads of this
        process (:mod:`hgdl.runtime.threads`; the C kernels release the GIL).  Its default is
        as many groups as CPUs, but no more than leave each group
        :data:`~hgdl.runtime.workers.RUNS_PER_THREAD` runs and
        :data:`~hgdl.runtime.workers.GROUP_WORK` of the C kernels' work per task run (its runs
        times :func:`~hgdl.runtime.workers.kernel_work`, from the sizes of the learning
        arrays: inspection's 1000 runs and the 7-event Markov machine's split in two),
        when that is 2 or more, the kernels simulate it and the spread's per-run values held
        meanwhile stay within :data:`~hgdl.runtime.workers.THREAD_SPREAD_BYTES`, else 1
        (:func:`~hgdl.runtime.workers.thread_jobs`).  Any other
        machine's default is one group in this thread, so implementations with side effects act
        in the caller's process; for it ``jobs > 1``, and for any machine ``isolated=True`` or a
        ``timeout``, run the runs in forked worker processes (:mod:`hgdl.runtime.workers`), where
        an implementation that ends its process is reported as an error naming it.
        ``timeout`` bounds every call into an implementation or world model, in seconds.  A
        failing worker raises :class:`~hgdl.runtime.workers.WorkerFailure` whose ``results``
        holds what the other workers completed (``completed`` False).

        A KeyboardInterrupt stops within about one task run and returns what was completed
        (``results.completed`` is False).

        ``spread`` keeps the standard deviation and quantiles over runs of the headline series
        (``results.spread``, :mod:`hgdl.runtime.spread`, which says what memory it costs);
        ``samples`` keeps the whole series of the first ``samples`` runs (``results.samples``).

        ``entropy_task`` names the fixed task whose entropy is reported (``"e3 e4 e1 e2"``, Fig.
        7.10; :mod:`hgdl.analysis.entropy_report`): by default the optimal one.

        ``series`` names the series asked for (None: every series).  The entropies in the
        believed state and the command terms (:data:`hgdl.runtime.entropies.TERMS`, with the
        entropies of :data:`~hgdl.runtime.entropies.DERIVED` that follow from them) are
        computed only when one of them is named; every other series is always recorded.  A
        series not recorded raises :class:`~hgdl.errors.HgdlUsageError` naming it when read
        (:mod:`hgdl.runtime.recorded`); whatever is recorded is bit-identical either way.
        """
        from hgdl.runtime.simulate import run_simulation

        machine = (
            self if scenario is None or scenario == self.scenario else self.with_scenario(scenario)
        )
        prog = machine.program
        if seed is not None:
            settings = dataclasses.replace(prog.settings, seed=int(seed))
            prog = dataclasses.replace(prog, settings=settings)
        runs = prog.runs if runs is None else int(runs)
        iterations = prog.iterations if iterations is None else int(iterations)
        if runs < 1:
            raise HgdlUsageError(f"runs must be at least 1 (got {runs})")
        if iterations < 1:
            raise HgdlUsageError(f"iterations must be at least 1 (got {iterations})")
        names = [c.name for c in self.model.commands]
        if command is not None and command not in names:
            raise HgdlUsageError(f"unknown command '{command}' (known: {', '.join(names)})")
        c_idx = 0 if command is None else names.index(command)
        if entropy_task is None:
            named = None
        else:
            from hgdl.analysis.entropy_report import parse_task

            named = parse_task(self.model, entropy_task)
        from hgdl.runtime import memory
        from hgdl.runtime.entropies import terms_asked
        from hgdl.runtime.spread import gathered_series
        from hgdl.runtime.workers import WorkerFailure, thread_jobs

        if samples < 0:
            raise HgdlUsageError(f"samples must be at least 0 (got {samples})")
        if isinstance(series, str):  # one name, not its letters
            series = (series,)
        gather = gathered_series(prog, runs, iterations) if spread or samples else ()
        forked = isolated or timeout is not None
        if jobs is None and forked:
            jobs = 1
        elif jobs is None:  # with the spread's per-run values threads would hold meanwhile
            held = (memory.spread_bytes(prog, runs, iterations, gather, samples, True)
                    - memory.spread_bytes(prog, runs, iterations, gather, samples, False))
            jobs = thread_jobs(prog, runs, iterations, held)
        processes = min(jobs, runs) > 1 or forked
        memory.check_simulation(prog, runs, iterations, gather, samples, processes)
        try:
            outcome = run_simulation(
                prog, runs, iterations, jobs=jobs,
                command=None if command is None else c_idx, progress=progress,
                gather=gather, isolated=isolated, timeout=timeout, samples=samples,
                meanwhile=lambda: _report_ready(prog), terms=terms_asked(series),
            )
        except WorkerFailure as failure:
            from hgdl.runtime.results import Results

            if failure.partial is not None:
                failure.results = Results.from_partial(
                    prog, failure.partial, iterations, False, 0.0, samples
                )
            raise
        from hgdl.analysis.entropy_report import fixed_task
        from hgdl.runtime.results import Results

        results = Results.from_partial(
            prog, outcome.partial, iterations, outcome.completed, outcome.elapsed, samples
        )
        from hgdl.analysis.optimality import optimality

        results.extra["optimality"] = optimality(results)
        from hgdl.analysis.regret_report import regret

        results.extra["regret"] = regret(results, c_idx)
        results.fixed_task = fixed_task(results, named, c_idx)
        return results

    def learner(self, seed: int = 0):  # -> Learner
        """One on-line sample function (see :mod:`hgdl.runtime.learner`)."""
        from hgdl.runtime.learner import Learner

        return Learner(self, seed)

    def restore(self, path: str | Path):  # -> Learner
        """A learner continuing from a file written by ``Learner.save``."""
        from hgdl.runtime.learner import Learner, read_state

        return Learner.from_state(self, read_state(path), str(path))


def _report_ready(program: Program) -> None:
    """What :meth:`Machine.simulate` needs after the runs and can have before them: the
    results' and the reports' modules imported and the model's optimum computed (shared,
    :func:`hgdl.analysis.optimum.state_optimum`) - done while worker processes run the runs."""
    from hgdl.analysis import entropy_report, optimality, regret_report  # noqa: F401
    from hgdl.analysis.optimum import state_optimum
    from hgdl.runtime import results  # noqa: F401

    scenario = program.scenario.name if program.scenario is not None else None
    with contextlib.suppress(HgdlError):  # the reports say so after the runs
        state_optimum(program.machine, scenario)


def load(
    path: str | Path,
    implementations: Mapping[str, Any] | None = None,
    scenario: str | None = None,
) -> Machine:
    """Parse, check and compile the ``.hgd`` file at ``path``.  Raises :class:`hgdl.HgdlError`."""
    from hgdl.model.bind import bind_file

    return Machine(bind_file(path, implementations=implementations), scenario)


def loads(
    text: str,
    filename: str = "<string>",
    implementations: Mapping[str, Any] | None = None,
    scenario: str | None = None,
) -> Machine:
    """Parse, check and compile ``.hgd`` source text.  Raises :class:`hgdl.HgdlError`."""
    from hgdl.model.bind import bind_text

    return Machine(bind_text(text, filename, implementations=implementations), scenario)


def load_results(path: str | Path, machine: Machine | None = None) -> Results:
    """Read results written by ``Results.to_json`` back (mean series, spreads, samples).

    The machine is ``machine`` or the ``.hgd`` file named by the results (relative to the
    working folder, then to the results' folder), compiled with the results' scenario.
    """
    from pathlib import Path

    from hgdl.runtime.results import Results
    from hgdl.runtime.results_io import read_document

    path = Path(path)
    if machine is None:
        machine = _machine_for(path, read_document(path))
    return Results.load(path, machine)


def _machine_for(path: Path, doc: dict[str, Any]) -> Machine:
    from pathlib import Path

    source = Path(text_name(doc["file"]))
    candidates = [source] if source.is_absolute() else [source, path.parent / source]
    for candidate in candidates:
        if candidate.is_file():
            return load(candidate, scenario=doc.get("scenario"))
    raise HgdlUsageError(
        f"{path}: machine file {doc['file']} not found (give it with --machine FILE, or "
        "machine= in Python, or run from the folder the simulation ran in)"
    )


