"""Memory a simulation of a machine will need, estimated from the description alone.

``hgdl check`` (and every load) warns when a description's default simulation is beyond this
machine, before anyone simulates it.  The estimate adds the arrays the runtime sizes from the
description (``hgdl.runtime.simulate``, ``executor``, ``memory``), each counted from the model:

* the recorded series: int64 sums of 4 series per (automaton, action), 4 per event automaton,
  1 per subset automaton and 3 per task, held again as float means and once more while merging
  (``hgdl.runtime.memory.simulation_bytes``), and one task code per run, for every iteration.
  Where it pays and no production is directly reinforced (:func:`sparse_layout`) the subset
  automata's are in the sparse layout
  (``hgdl.runtime.subset_series``): their p and updates for the automata a simulation can visit
  (at most one per derivation step of every run and task run) and one row for all, and each
  run's event estimates R(e|x), C(e|x) instead of the productions' R, C, J; and then each run's
  values of every subset automaton the simulation keeps (:data:`_SUBSET_STATE`);
* the raw arrays buffered per block of task runs before they are reduced (the learning arrays
  of both stages: 3 per bottom action, 1 per bottom automaton, 2 per top action, 1 per top
  automaton, and two records per task position of the tasks within the head: ``task_width``),
  for :data:`BLOCK` task runs but at most
  :data:`BLOCK_BYTES` (``hgdl.runtime.accumulation.block_rows``), and the series computed from
  them while a block is reduced (about :data:`_SERIES_COPIES` times the raw arrays), and the
  reliability of every event position of every production of the subset automata (5.3),
  gathered for at most :data:`GATHER_BYTES` at a time (``hgdl.runtime.hlsa``);
* the uniforms of the blocks of :data:`BLOCK` task runs: for each task run, one per derivation
  step, two per task position (the choice and the outcome), drawn for the longest derivation
  and task the grammar allows within :data:`HEAD` steps (longer derivations draw the rest when
  they occur), drawn and stacked (two copies);
* what grows with the full states (every combination of the state variables' values): the
  automaton index of every event and subset in every full state (numpy arrays; the full states
  themselves are never listed; the success and trial tables of every (event, algorithm, full
  state) are made only where the verdicts are counted, by the Monte Carlo estimation, not by a
  simulation);
* the true reliability of every (event automaton, algorithm) (``Executor.reliability``).

The automata are counted as the runtime builds them: one per event (or production subset) per
combination of the values it sees (thesis 5.5).
"""

from __future__ import annotations

import math
import os

from hgdl.model.machine import MachineModel
from hgdl.model.settings import effective_settings
from hgdl.model.states import subset_sees
from hgdl.records import frozen

__all__ = [
    "BLOCK", "BLOCK_BYTES", "GATHER_BYTES", "HEAD", "SHARE", "CostEstimate", "block_rows",
    "estimate", "gigabytes", "physical_bytes", "series_bytes", "sparse_chosen", "sparse_layout",
    "sparse_pays", "task_width", "warn_if_beyond",
]

#: The share of the machine's physical memory one request may plan to use.
SHARE = 0.8
#: Task runs per block of uniforms, and at most per block of buffered raw arrays.
BLOCK = 64
#: Bytes of raw arrays buffered at most per block (``hgdl.runtime.accumulation``).
BLOCK_BYTES = 32 * 2**20
#: The series computed from a block (and their temporaries) alive at once, in units of the
#: block's raw arrays; and copies of the task reliabilities of every subset automaton's
#: productions (5.3): fitted to the peak memory of generated machines (``bench/generated.py``,
#: 10 - 14 binary state variables each seen by one event, and 100 events of 20 algorithms;
#: see docs/performance.md).
_SERIES_COPIES, _TASK_COPIES = 2.0, 1.5
#: In the sparse layout, the values each run keeps of every subset automaton, per action and
#: per automaton: the C series' quantized p and updates (``K_LAST_Q``), p log2 p, the copy of
#: the task run's p whose logarithms are taken and the changed rows (the final values hold
#: the runs' rows of the visited automata only, ``subset_means.CompressedFinal``, and make R, C, J
#: when read; the learning arrays themselves are the buffered ones); as measured at 20 binary
#: state variables (see docs/performance.md).
_SUBSET_STATE = (3, 2)
#: Bytes of the event estimates of the production positions gathered at once
#: (``hgdl.runtime.hlsa.production_estimates_of`` takes the subset automata in chunks beyond).
GATHER_BYTES = 8 * 2**20
#: Derivation steps whose uniforms (and those of every position they can derive) sit in every
#: task run's row of uniforms (``hgdl.runtime.uniforms``: the rest come from an overflow stream).
HEAD = 64
#: numpy's pairwise summation: blocks of at most this many terms are summed directly.
_PAIRWISE_BLOCK = 128


def head_layout(steps: int, length: int, production: int) -> tuple[int, int]:
    """(derivation steps, task positions) of the uniforms' head of a grammar of at most
    ``steps`` derivation steps, ``length`` events and ``production`` events per production:
    the first :data:`HEAD` steps and every position they can derive."""
    head = min(steps, HEAD)
    return head, min(length, head * production)


def task_width(length: int, needed: int) -> int:
    """The width of the task arrays (event positions, -1 padded) of a machine whose tasks have
    at most ``length`` events, when the longest task so far has ``needed``: the smallest width
    over which numpy's pairwise sum (and an ordered product) of every row, zero (one) past its
    task, has the same bits as over ``length`` - so the task series (5.5) follow the tasks that
    occur, not the longest the grammar allows, and do not depend on which runs share a block.

    numpy sums ``n > 128`` terms as the pairwise sums of the first ``n2 = n // 2`` (rounded
    down to a multiple of 8) and of the rest; a rest of exact zeros adds 0.0, so a row whose
    terms all lie within ``n2`` sums to the same bits over ``n2``.
    """
    width = length
    while width > _PAIRWISE_BLOCK:
        half = width // 2
        half -= half % 8
        if needed > half:
            break
        width = half
    return width


def block_rows(per_task_run: int, limit: int = BLOCK_BYTES) -> int:
    """Task runs buffered per block when one task run's raw arrays take ``per_task_run`` bytes:
    :data:`BLOCK`, fewer beyond ``limit`` bytes (at least one)."""
    return max(1, min(BLOCK, limit // max(per_task_run, 1)))


def physical_bytes() -> int | None:
    """The machine's physical memory in bytes (None where the system does not say)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return None


def gigabytes(n: float) -> str:
    """``3.7 TB`` / ``1.9 GB`` / ``80 MB``."""
    if n >= 1e12:
        return f"{n / 1e12:.1f} TB"
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.0f} MB"


@frozen
class CostEstimate:
    """The sizes a simulation of the machine is built from, and the bytes they need.

    Attributes:
        full_states: combinations of every state variable's values.
        bottom_automata: event automata (one per event per state of what it sees).
        top_automata: production-subset automata.
        parts: bytes of each part (see the module docstring), by name.
    """

    full_states: int
    bottom_automata: int
    top_automata: int
    parts: tuple[tuple[str, float], ...]

    @property
    def bytes(self) -> float:
        """The whole estimate."""
        return sum(b for _, b in self.parts)

    @property
    def largest(self) -> str:
        """The name of the largest part."""
        return max(self.parts, key=lambda p: p[1])[0]


def series_bytes(ab: int, kb: int, at: int, kt: int, runs: int, iterations: int,
                 steps: int | None = None) -> float:
    """Bytes of the recorded series of ``ab`` event automata of ``kb`` actions and ``at`` subset
    automata of ``kt`` actions (the first part in the module docstring); ``steps``: in the
    sparse layout, the longest derivation (None: the dense layout)."""
    if steps is None:
        series = 4 * ab * kb + 4 * ab + 4 * at * kt + at + 4
        return float(iterations) * (3 * 8 * series + 8 * runs)
    visited = min(at, runs * iterations * max(steps, 1))
    held = 4 * ab * kb + 4 * ab + 4 + visited * (kt + 1)  # sums per iteration
    return (float(iterations) * (3 * 8 * held + 8 * runs + 2 * 2 * 8 * runs * ab)
            + 3 * 8 * (at * kt + at))


def sparse_pays(ab: int, at: int, kt: int, runs: int, iterations: int) -> bool:
    """Whether the sparse layout of ``at`` subset automata of ``kt`` actions holds less than
    the dense one, for ``runs`` x ``iterations`` (the whole simulation's) and ``ab`` event
    automata: the dense layout's 4 K + 1 sums per subset automaton and task run (held three
    times) and each run's 3 K more quantized values and 2 K production estimates R, C per
    subset automaton (the C series' ``K_LAST_Q``, ``K_PRODUCTION_R``, ``K_PRODUCTION_C``),
    against each run's two event estimates per event automaton and task run (held twice)."""
    dense = iterations * 3 * (4 * kt + 1) * at + runs * 5 * kt * at
    return dense > iterations * 2 * 2 * ab * runs


def sparse_chosen(ab: int, at: int, kt: int, runs: int, iterations: int, direct: bool
                  ) -> bool:
    """The layout of the subset automata's series, from the counts (the model's,
    :func:`sparse_layout`, or the program's, ``hgdl.runtime.subset_series.sparse``): sparse
    where it pays (:func:`sparse_pays`) and no production subset is ``direct``ly reinforced (a
    direct production's R is its automaton's own estimate, which the event estimates do not
    give)."""
    return not direct and sparse_pays(ab, at, kt, runs, iterations)


def sparse_layout(machine: MachineModel, runs: int | None = None,
                  iterations: int | None = None) -> bool:
    """Whether the subset automata's series are in the sparse layout (:func:`sparse_chosen`)
    for ``runs`` x ``iterations`` (default: the ``simulation`` settings')."""
    runs = machine.simulation.runs if runs is None else runs
    iterations = machine.simulation.iterations if iterations is None else iterations
    ab, _, at, kt = _automata(machine)
    learning = effective_settings(machine).subset_learning.values()
    return sparse_chosen(ab, at, kt, runs, iterations,
                         any(lr.reinforcement == "direct" for lr in learning))


def _automata(machine: MachineModel) -> tuple[int, int, int, int]:
    """The event automata, their most actions, the subset automata and their most actions."""
    events = machine.events
    ab = sum(_states(machine, set(e.sees)) for e in events)
    kb = max((len(e.algorithms) for e in events), default=1)
    at = kt = 0
    for (command, premise), pids in machine.subsets().items():
        at += _states(machine, set(subset_sees(machine, command, premise)))
        kt = max(kt, len(pids))
    return ab, kb, at, kt


def _states(machine: MachineModel, sees: set[str]) -> int:
    return math.prod(len(v.values) for v in machine.environment.variables if v.name in sees)


def estimate(machine: MachineModel, runs: int | None = None,
             iterations: int | None = None) -> CostEstimate:
    """Estimated memory of simulating ``machine`` with ``runs`` x ``iterations`` (default: its
    ``simulation`` settings), in one process."""
    runs = machine.simulation.runs if runs is None else runs
    iterations = machine.simulation.iterations if iterations is None else iterations
    variables = machine.environment.variables
    full = math.prod(len(v.values) for v in variables)
    events = machine.events
    subsets = machine.subsets()
    ab, kb, at, kt = _automata(machine)
    length, steps = machine.max_task_length, machine.max_derivation_steps
    chains = len(machine.environment.chains)
    production = max((len(p.events) for p in machine.productions), default=0) or 1
    derivation, head = head_layout(steps, length, production)
    width = task_width(length, head)  # the tasks within the head
    per_task_run = runs * 8.0 * (3 * ab * kb + ab + 2 * at * kt + at + 2 * width + 6)
    rows = block_rows(int(per_task_run))
    sparse = sparse_layout(machine, runs, iterations)
    per_action, per_automaton = _SUBSET_STATE
    kept = (("each run's values of the subset automata",
             runs * 8.0 * (per_action * at * kt + per_automaton * at)),) if sparse else ()
    parts = (
        ("the recorded series",
         series_bytes(ab, kb, at, kt, runs, iterations, steps if sparse else None)),
        *kept,
        ("the buffered learning arrays", (1 + _SERIES_COPIES) * rows * per_task_run),
        ("the task reliabilities of every production subset's automata",
         _TASK_COPIES * min(rows * runs * 8.0 * at * kt * production, GATHER_BYTES)),
        ("the uniforms of the longest task", 2.0 * BLOCK * runs * 8 * (
            derivation + 2 * head + chains)),
        ("the full states", float(full) * 8 * (len(events) + len(subsets))),
        ("the true reliabilities of the event automata", 8.0 * ab * kb),
    )
    return CostEstimate(full, ab, at, parts)


def warn_if_beyond(machine: MachineModel) -> str | None:
    """The warning for a machine whose default simulation needs more than :data:`SHARE` of this
    machine's memory (None when it fits, or where the system does not say its memory)."""
    total = physical_bytes()
    cost = estimate(machine)
    if total is None or cost.bytes <= SHARE * total:
        return None
    sim = machine.simulation
    return (f"simulating {sim.runs} runs x {sim.iterations} iterations needs about "
            f"{gigabytes(cost.bytes)} of memory, more than this machine's {gigabytes(total)} "
            f"allow; most of it for {cost.largest} ({cost.full_states} full states, "
            f"{cost.bottom_automata} event automata, {cost.top_automata} subset automata, "
            f"tasks of up to {machine.max_task_length} events)")
