"""The compiled kernel of the lockstep simulation: one C call per task run of every run.

For table-driven machines whose two stages learn by the thesis's scheme, steps 4-7 of the
execution algorithm (thesis 5.7: the derivation, each event's choice, its table outcome, the
bottom-stage update (6.10)/(7.2), (5.19), (5.20)/(5.22) with Fu's acceleration, abort on
failure, the cost spent, and the top-stage update (5.1)-(5.5), (5.23), (5.24)/(5.26)) run in C
(``hlsa_kernel.c``), with the same operations in the same order as the numpy path of
:mod:`hgdl.runtime.lockstep`, so the results are bit-identical.  The learning state arrays the
stages hold are updated in place, so snapshots, statistics, the learner and state files see
the same arrays.  Everything before the derivation (the true state's dynamics, the command
issued, the believed state) stays in numpy.

The kernel applies (:func:`unsupported` says why not) when: the machine learns (not a Monte
Carlo estimation), every algorithm draws from its reliability table, no estimator or change
detector runs, no world model's task verdict reinforces productions (a world model that only
feeds command triggers or begins task runs is called in numpy before the kernel), and both
stages use the thesis's scheme only.

``HGDL_KERNEL`` chooses: ``0`` the numpy path always; ``1`` the kernel wherever it applies
(compiled on first use); unset (or anything else) the kernel where it applies and either its
library is already cached or the job is large enough (:data:`BUILD_AT` task runs of all runs)
to repay the compilation, so small jobs never pay the compiler.  Without a working compiler
the numpy path runs (same results) after one ``RuntimeWarning``.

The library is cached on disk as every compiled part of hgdl is (:mod:`hgdl.native`).
"""

from __future__ import annotations

import ctypes
import operator
import os
import re
from typing import TYPE_CHECKING, Any

import numpy as np

from hgdl import native
from hgdl.records import frozen
from hgdl.runtime.program import Program
from hgdl.runtime.task_codes import TaskCodes
from hgdl.runtime.views import Views, detects

if TYPE_CHECKING:
    from hgdl.runtime.lockstep import Lockstep

__all__ = ["BUILD_AT", "ENVIRONMENT", "Kernel", "attach", "build_for", "load", "mode", "prepare",
           "unsupported"]

#: the environment variable that forces the numpy path (0) or the kernel (1)
ENVIRONMENT = "HGDL_KERNEL"
#: runs x iterations from which a job compiles the kernel on a cold cache (about 0.3 s of gcc:
#: what the numpy path spends on about 10^4 task runs of a small machine)
BUILD_AT = 20_000

_NAME = "hlsa_kernel"
#: the C sources, compiled as one library: steps 4-7 and then the block series (which uses the
#: first's pairwise summation)
_SOURCE_FILES = tuple(os.path.join(os.path.dirname(__file__), name)
                      for name in ("hlsa_kernel.c", "series_kernel.c"))
_FLAGS = (*native.FLAGS, "-ffp-contract=off")
_LOADED: dict[str, Any] = {}  # native.library_once's memory: the loaded kernel, a failed build


def _enum(source: str, name: str) -> dict[str, int]:
    """The members of the C ``enum name`` and their values (the C source is the one layout),
    without the last one, which counts them."""
    found = re.search(r"enum " + name + r" \{(.*?)\};", source, re.S)
    assert found is not None, name
    body = re.sub(r"/\*.*?\*/", "", found.group(1), flags=re.S)
    members = [m.strip() for m in body.split(",") if m.strip()]
    assert members[-1] == f"N_{name.upper()}S", members[-1]
    return {m: i for i, m in enumerate(members[:-1])}


_C_SOURCE = "\n".join(native.source(f) for f in _SOURCE_FILES)
DIMENSIONS = _enum(_C_SOURCE, "dimension")
POINTERS = _enum(_C_SOURCE, "pointer")
_U = POINTERS["U"]



def learning_constants(program: Program, event_automata: bool = True
                       ) -> dict[str, tuple[np.ndarray, Any]]:
    """The arrays the thesis scheme's C steps (``hlsa_steps.h``) read, by their C pointer
    names, with their dtypes: the grammar's subset automata and productions, each stage's
    constants (actions, mask, initial probabilities, priors, forgetting, acceleration), the
    bottom costs and (``event_automata``) the top automata's event automata, empty and direct
    flags.  Shared by the table kernel (which makes each updated automaton's event automata
    itself) and the learner's compiled step."""
    i64, f64, b8 = np.int64, np.float64, np.bool_
    constants: dict[str, tuple[np.ndarray, Any]] = {
        "SUBSET_AUTOMATON": (program.subset_automaton, i64),
        "SUBSET_PRODUCTIONS": (program.subset_productions, i64),
        "PRODUCTION_NEXT": (program.production_next, i64),
        **({"T_EVENT_AUTOMATA": (program.top_event_automata, i64)} if event_automata else {}),
        "T_EMPTY": (program.empty_reliability, f64),
        "T_DIRECT": (program.direct, b8),
        "B_COST": (program.bottom.cost, f64),
    }
    for prefix, stage in (("B_", program.bottom), ("T_", program.top)):
        constants.update({
            prefix + "ACTIONS": (stage.actions, i64),
            prefix + "MASK": (stage.mask, b8),
            prefix + "INITIAL": (stage.initial, f64),
            prefix + "PRIOR": (stage.prior, f64),
            prefix + "CONFIDENCE": (stage.confidence, f64),
            prefix + "FORGET_R": (stage.forgetting_reliability, f64),
            prefix + "FORGET_P": (stage.forgetting_probability, f64),
            prefix + "ACCELERATION": (stage.acceleration, b8),
        })
    return constants


def mode() -> str:
    """``"numpy"``, ``"kernel"`` or ``"auto"`` from :data:`ENVIRONMENT`."""
    value = os.environ.get(ENVIRONMENT, "").strip()
    return {"0": "numpy", "1": "kernel"}.get(value, "auto")


@frozen
class Library:
    """The kernel's C functions: one task run of every run; a block's changes and series; a
    block of uniforms from every run's bit generator, or from its PCG64 state in C (and those
    states seeded; both None where the compiler has no 128-bit integer)."""

    task_run: Any
    block_series: Any
    block_changes: Any
    uniforms: Any
    pcg64_uniforms: Any
    pcg64_seed: Any


def _open(name: str, path: str) -> Library:
    library = ctypes.CDLL(str(path))
    task_run, block_series = library.hlsa_task_run, library.hlsa_block_series
    block_changes = library.hlsa_block_changes
    task_run.argtypes = block_changes.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    block_series.argtypes = [ctypes.c_void_p] * 4
    task_run.restype = block_series.restype = ctypes.c_int
    block_changes.restype = ctypes.c_int64
    uniforms = library.hlsa_uniforms
    uniforms.argtypes = [ctypes.c_int64] * 5 + [ctypes.c_void_p] * 2
    uniforms.restype = None
    pcg64_uniforms = getattr(library, "hlsa_pcg64_uniforms", None)
    pcg64_seed = getattr(library, "hlsa_pcg64_seed", None)
    if pcg64_uniforms is not None and pcg64_seed is not None:
        pcg64_uniforms.argtypes = [ctypes.c_int64] * 5 + [ctypes.c_void_p] * 2
        pcg64_seed.argtypes = [ctypes.c_int64] + [ctypes.c_void_p] * 2
        pcg64_uniforms.restype = pcg64_seed.restype = None
    else:  # no 128-bit integer (hlsa_kernel.c): the numpy generators' bits only
        pcg64_uniforms = pcg64_seed = None
    return Library(task_run, block_series, block_changes, uniforms, pcg64_uniforms, pcg64_seed)


def _bit_generator(generator: np.random.Generator) -> int:
    """The address of ``generator``'s ``bitgen_t`` (numpy/random/bitgen.h), which its capsule
    holds: the C draws through its ``next_double`` as ``Generator.random`` does."""
    get = ctypes.pythonapi.PyCapsule_GetPointer
    get.restype, get.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    return int(get(generator.bit_generator.capsule, b"BitGenerator"))


def _warn(reason: str) -> bool:
    return native.warn_once(
        _NAME,
        f"hgdl: cannot compile the simulation kernel ({reason}); simulating with numpy "
        "(same results, slower)",
    )


def load(build: bool) -> Library | None:
    """The kernel's C functions, or None (not cached and ``build`` False; no compiler)."""
    return native.library_once(_LOADED, _NAME, _C_SOURCE, _open, (OSError, AttributeError),
                               _warn, build, flags=_FLAGS)


def unsupported(program: Program, learn: bool = True) -> str | None:
    """Why the kernel does not simulate ``program`` (None: it does)."""
    if not learn:
        return "no learning (Monte Carlo estimation)"
    if program.world is not None and program.direct.any():
        return "a world model's task verdicts reinforce productions"
    if not program.machine.events:
        return "no events"
    if program.implemented:
        return "an algorithm runs its implementation"
    views = Views(program)
    if views.active or not views.single:
        return "estimators"
    if detects(program, "bottom") or detects(program, "top"):
        return "change detection"
    for name, stage in (("bottom", program.bottom), ("top", program.top)):
        if [s.name for s in stage.schemes] != ["thesis"]:
            return f"the {name} stage's scheme is not the thesis's"
    return None


def build_for(runs: int, iterations: int) -> bool:
    """Whether a job of ``runs`` x ``iterations`` compiles the kernel on a cold cache."""
    return mode() == "kernel" or runs * iterations >= BUILD_AT


def prepare(program: Program, runs: int, iterations: int) -> Library | None:
    """Load (or, for a large job, build) the kernel before the runs are split over processes,
    so that the worker processes inherit it, or the one warning that it cannot be had; the
    library, or None when the kernel will not simulate the program's task runs."""
    if mode() != "numpy" and unsupported(program) is None:
        return load(build_for(runs, iterations))
    return None


def attach(lockstep: Lockstep, iterations: int) -> Kernel | None:
    """The kernel for ``lockstep`` (about to simulate ``iterations`` task runs), or None."""
    if mode() == "numpy" or unsupported(lockstep.program, lockstep.learn) is not None:
        return None
    function = load(build_for(lockstep.n, iterations))
    return None if function is None else Kernel(lockstep, function)


class Kernel:
    """The C kernel bound to one lockstep group's program, learning state and executor."""

    def __init__(self, lockstep: Lockstep, library: Library) -> None:
        self.lockstep = lockstep
        self.library = library
        self.function = library.task_run
        program, lay, hlsa = lockstep.program, lockstep.layout, lockstep.hlsa
        bottom, top = program.bottom, program.top
        n = lockstep.n
        self.n = n
        dims = {
            "N_RUNS": n, "N_STATES": program.n_states, "POSITIONS": lockstep.width,
            # one step past the head (a derivation reaching it returns to numpy)
            "DERIVATION": min(lay.steps, lay.derivation + 1),
            "PRODUCTION_WIDTH": program.production_events.shape[1],
            "BOTTOM_SIZE": bottom.size, "BOTTOM_WIDTH": bottom.width, "TOP_SIZE": top.size,
            "TOP_WIDTH": top.width, "UNIFORMS": lay.size, "CHOICE_AT": lay.derivation,
            "OUTCOME_AT": lay.derivation + lay.positions,
            "BOTTOM_ACCELERATES": int(bottom.accelerates),
            "TOP_ACCELERATES": int(top.accelerates),
        }
        self.dims = np.zeros(len(DIMENSIONS), dtype=np.int64)
        for key, value in dims.items():
            self.dims[DIMENSIONS[key]] = value
        i64, f64, b8 = np.int64, np.float64, np.bool_
        single = np.array(lockstep.single_algorithm, dtype=b8)
        constants = {
            "PRODUCTION_EVENTS": (program.production_events, i64),
            "START": (program.start, i64),
            "EVENT_AUTOMATON": (program.event_automaton, i64),
            "SINGLE_EVENT": (single, b8),
            "ABORT": (lockstep.on_failure_abort, b8),
            "TABLE": (lockstep.executor.reliability, f64),
        }
        # the top automata's event automata made per automaton updated (T_READS), from its
        # subset and first full state: no (A_top, K, L) table of a wide machine
        constants.update(learning_constants(program, event_automata=False))
        constants["T_SUBSET"] = (program.automaton_subset, i64)
        constants["T_FIRST"] = (program.automaton_first, i64)
        self.pointers = np.zeros(len(POINTERS), dtype=np.uintp)
        self._keep: list[np.ndarray] = []
        for key, (array, dtype) in constants.items():
            self._set(key, np.ascontiguousarray(array, dtype=dtype))
        #: the task codes' numbering (the accumulator's: hgdl.runtime.task_codes)
        self._task_codes = TaskCodes(len(program.machine.events))
        #: the last task run's task codes when the kernel ran it and numbers its tasks
        #: arithmetically (None: encode them from the tasks)
        self.codes: np.ndarray | None = None
        self._scratch = np.zeros(bottom.width + 2 * program.production_events.shape[1]
                                 + top.width)
        self._set("SCRATCH", self._scratch)
        self._set("T_READS", np.zeros(max(1, top.width * program.production_events.shape[1]),
                                      dtype=np.int64))
        self._executions = lockstep.executor.executions
        #: when the kernel ran the last task run, the length D of its derivations' automata
        #: (what it updated - the algorithm applied at each position and the subset automata
        #: of the derivation - the series read from the kernel's own arrays); None after a task
        #: run left to numpy
        self.touched: int | None = None
        #: the learning state arrays the pointers address (written in place; pointed again
        #: when a stage holds new ones)
        self._live: tuple[np.ndarray, ...] = ()
        self._call: tuple[np.ndarray, ...] = ()
        self._states = (("B_", hlsa.bottom.state), ("T_", hlsa.top.state))
        self._names = (("P", "p"), ("RELIABILITY", "reliability"), ("MEAN", "mean"),
                       ("OBSERVATIONS", "observations"), ("UPDATES", "updates"))
        #: the live learning arrays of both stages, read in one call per stage
        self._live_of = tuple((operator.itemgetter(*(name for _, name in self._names)), state)
                              for _, state in self._states)
        #: the kernel's own input and output arrays, of fixed addresses (_allocate: no array
        #: address is read at a task run), for task arrays of this width and uniforms' rows
        #: of this size
        self._inputs: tuple[np.ndarray, ...] = ()
        self._outputs: tuple[np.ndarray, ...] = ()
        self._automata = np.zeros((0, 0), dtype=np.int64)
        self._outputs_for: tuple[int, int] = (-1, -1)
        self._dims_at, self._pointers_at = self.dims.ctypes.data, self.pointers.ctypes.data
        per_call = {"U", "ISSUED", "BELIEVED", "TRUE_STATE", "TASKS", "APPLIED", "LENGTHS",
                    "AUTOMATA", "SLOTS", "MET", "SPENT", "EXECUTIONS", "CODES"}
        per_call |= {prefix + key for prefix, _ in self._states for key, _ in self._names}
        #: every run's bit generator (the choice streams' numpy generators, once made), for
        #: :meth:`draw`: the group's own, so drawn without their locks
        self._generators: np.ndarray | None = None
        # every pointer of the C layout is set, here or at every call (never a null one)
        assert set(constants) | {"SCRATCH", "T_READS"} | per_call == set(POINTERS), set(POINTERS)

    def _set(self, key: str, array: np.ndarray) -> None:
        self.pointers[POINTERS[key]] = array.ctypes.data
        self._keep.append(array)

    def _point(self, key: str, array: np.ndarray, dtype: Any) -> None:
        """Point ``key`` at ``array`` itself (written in place: never a copy)."""
        if array.dtype != dtype or not array.flags.c_contiguous or not array.flags.writeable:
            raise ValueError(f"simulation kernel: {key} is not a contiguous {dtype} array")
        self.pointers[POINTERS[key]] = array.ctypes.data

    @property
    def automata(self) -> np.ndarray:
        """The subset automata of each run's derivation in the last task run the kernel ran,
        (n, D), -1 past its end (the kernel's own array: read before the next task run)."""
        return self._automata

    def draw(self, block: np.ndarray) -> None:
        """Fill ``block`` (task runs, runs, layout.size; C-contiguous doubles: each task run's
        rows together, read in place by :meth:`task_run`) with every run's next uniforms from
        its choice stream, in one C call: run r's rows ``block[:, r]`` hold the numbers
        ``Generator.random(out=...)`` gives into (task runs, layout.size)."""
        if (block.dtype != np.float64 or not block.flags.c_contiguous
                or not block.flags.writeable or block.ndim != 3 or block.shape[1] != self.n):
            raise ValueError("simulation kernel: the uniforms' block is not (task runs, runs, "
                             "size) doubles")
        rows, _, size = block.shape
        streams = self.lockstep.choice
        seeder = self.library.pcg64_seed
        states = None if seeder is None else streams.states(seeder)
        if states is not None:  # no numpy generator made: their PCG64 in C
            self.library.pcg64_uniforms(self.n, rows, size, size, self.n * size,
                                        states.ctypes.data, block.ctypes.data)
            return
        if self._generators is None:
            self._generators = np.array([_bit_generator(g) for g in streams.numpy_generators()],
                                        dtype=np.uintp)
        self.library.uniforms(self.n, rows, size, size, self.n * size,
                              self._generators.ctypes.data, block.ctypes.data)

    def task_run(
        self, u: np.ndarray, issued: np.ndarray, believed: np.ndarray, true_state: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """Steps 4-7 for every run: (tasks (n, L), applied (n, L), met (n,), spent (n,)); None,
        with nothing updated, when a derivation goes past the head of the uniforms' rows
        (:mod:`hgdl.runtime.uniforms`: the numpy path then runs the task run).

        Args:
            u: this task run's uniforms, (n, layout.size): read in place when they are
                C-contiguous doubles (a task run's rows of a block the kernel drew,
                :meth:`draw`), else copied.
            issued: each run's command, (n,).
            believed: each run's believed full state, (n,).
            true_state: each run's true full state, (n,).
        """
        width = self.lockstep.width  # the task arrays' (hgdl.model.cost.task_width)
        if (width, u.shape[-1]) != self._outputs_for:
            self._allocate(width, u.shape)
        inputs = self._inputs
        if u.dtype == np.float64 and u.flags.c_contiguous:
            self.pointers[_U] = u.ctypes.data
        else:
            np.copyto(inputs[0], u, casting="unsafe")
            self.pointers[_U] = self._u_held
        for held, given in zip(inputs[1:], (issued, believed, true_state), strict=True):
            np.copyto(held, given, casting="unsafe")
        (get_bottom, bottom), (get_top, top) = self._live_of
        live = get_bottom(bottom) + get_top(top)
        if len(live) != len(self._live) or not all(map(operator.is_, live, self._live)):
            for prefix, state in self._states:  # checked when the arrays are new
                for key, name in self._names:
                    self._point(prefix + key, state[name], np.float64)
            self._point("EXECUTIONS", self._executions, np.int64)
            self._live = live
        self.touched = self.codes = None
        if self.function(self._dims_at, self._pointers_at):
            return None
        # new arrays for the caller (the kernel's own are written again at the next task run)
        tasks, applied, met, spent = map(np.ndarray.copy, self._outputs)
        if self._coded:
            self.codes = self._codes  # (read before the next task run)
        self.touched = self._automata.shape[-1]
        return tasks, applied, met, spent

    def _allocate(self, width: int, u_shape: tuple[int, ...]) -> None:
        """The kernel's input arrays for ``u`` of ``u_shape`` and its output arrays for task
        arrays of ``width`` positions, pointed at once (the task runs copy into and out of
        them)."""
        n = self.n
        derivation = int(self.dims[DIMENSIONS["DERIVATION"]])
        self.dims[DIMENSIONS["POSITIONS"]] = width
        self._coded = self._task_codes.arithmetic(width)
        self.dims[DIMENSIONS["CODE_BASE"]] = self._task_codes.base if self._coded else 0
        self._codes = np.zeros(n, dtype=np.int64)
        i64 = np.int64
        self._inputs = (np.empty(u_shape), *(np.empty(n, dtype=i64) for _ in range(3)))
        self._u_held = self._inputs[0].ctypes.data
        tasks, applied = np.empty((n, width), dtype=i64), np.empty((n, width), dtype=i64)
        self._automata = np.empty((n, derivation), dtype=i64)
        met, spent = np.empty(n, dtype=np.bool_), np.empty(n)
        self._outputs = (tasks, applied, met, spent)
        arrays = (*zip(("U", "ISSUED", "BELIEVED", "TRUE_STATE"), self._inputs, strict=True),
                  ("TASKS", tasks), ("APPLIED", applied), ("LENGTHS", np.empty(n, dtype=i64)),
                  ("AUTOMATA", self._automata), ("SLOTS", np.empty((n, derivation), dtype=i64)),
                  ("MET", met), ("SPENT", spent), ("CODES", self._codes))
        for key, array in arrays:
            self.pointers[POINTERS[key]] = array.ctypes.data
        #: the arrays the pointers address, alive while they do
        self._call = tuple(array for _, array in arrays)
        self._outputs_for = (width, u_shape[-1])
