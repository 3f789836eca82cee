"""The on-line learner's compiled step: the thesis's scheme on one run's arrays, in C.

For a machine whose two stages learn by the thesis's scheme only, the learner's per-step work
(step 4's production choices, step 5(a)'s algorithm choice, step 5(c)'s observation
(7.2)/(6.10) with Fu's running mean, J of (5.19) and p by (5.20)/(5.22), and steps 6-7: direct
observation, (5.1)-(5.5), J of (5.23) and p by (5.24)/(5.26)) runs in ``learner_kernel.c``, a
CPython extension built on the step functions the lockstep kernel uses (``hlsa_steps.h``), so
the learner gives the lockstep simulation's bits.  :class:`OneRun` has the methods of
:class:`hgdl.runtime.single_run.SingleRun` (``choose_algorithm``, ``derive_production``,
``update_event``, ``update_subset``) and points into the HLSA's arrays, resolved once: the
arrays are the learning state of record, written in place, so snapshots, state files and
change detection (which restarts automata in the arrays) see them as before.

When it is used (:func:`attach`): ``HGDL_KERNEL`` (:data:`hgdl.runtime.kernel.ENVIRONMENT`)
``0`` never (the learner's Python path); ``1`` always, compiled when the learner is made;
otherwise from the first episode when the extension is already cached on disk, else from
episode :data:`BUILD_AT` on (compiled once then: about 0.6 s of the compiler's CPU), so
short-lived embeddings never pay the compiler.  Without a compiler or Python's headers the
learner stays on its Python path (same results) after one ``RuntimeWarning``.  The library is
cached as every compiled part of hgdl is (:mod:`hgdl.native`; its key includes the Python
version).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys
import sysconfig
from typing import Any

import numpy as np

from hgdl import native
from hgdl.runtime.hlsa import HLSA
from hgdl.runtime.kernel import _enum, learning_constants, mode
from hgdl.schemes.thesis import Thesis

__all__ = ["BUILD_AT", "NEVER", "attach", "load", "unsupported"]

#: the episode from which a learner compiles the step on a cold cache: the compiler's 0.6 s
#: of CPU is what the Python path's extra 110 us an episode adds up to over 5,000 - 6,000
#: episodes (docs/performance.md)
BUILD_AT = 5_000
#: no episode
NEVER = sys.maxsize

_NAME = "learner_kernel"
_C_SOURCE = native.source(os.path.join(os.path.dirname(__file__), "learner_kernel.c"))
DIMENSIONS = _enum(_C_SOURCE, "dimension")
POINTERS = _enum(_C_SOURCE, "pointer")
_FLAGS = (*native.FLAGS, "-ffp-contract=off", "-I" + sysconfig.get_paths()["include"])
#: the interpreter the extension is built for
_EXTRA = (sys.version, str(sysconfig.get_config_var("EXT_SUFFIX")))
_LOADED: dict[str, Any] = {}  # native.library_once's memory: the OneRun type, a failed build


def _open(name: str, path: str) -> Any:
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module.OneRun


def _warn(reason: str) -> bool:
    return native.warn_once(
        _NAME,
        f"hgdl: cannot compile the learner's step ({reason}); learning on the Python path "
        "(same results, slower)",
    )


def load(build: bool) -> Any:
    """The extension's ``OneRun`` type, or None (not cached and ``build`` False; no compiler)."""
    return native.library_once(_LOADED, _NAME, _C_SOURCE, _open,
                               (ImportError, OSError, AttributeError), _warn, build,
                               flags=_FLAGS, extra=_EXTRA)


def unsupported(hlsa: HLSA) -> str | None:
    """Why the compiled step does not serve ``hlsa`` (None: it does)."""
    if hlsa.runs != 1:
        return "more than one run"
    for name in ("bottom", "top"):
        if any(type(s) is not Thesis for s in getattr(hlsa, name).schemes):
            return f"the {name} stage's scheme is not the thesis's"
    return None


def attach(hlsa: HLSA, episodes: int) -> tuple[Any, int]:
    """The compiled step on ``hlsa``'s arrays for a learner at episode ``episodes`` (None: not
    applicable, ``HGDL_KERNEL=0``, not cached and too early to compile, no compiler), and the
    episode from which to ask again (:data:`NEVER`: no need)."""
    if mode() == "numpy" or unsupported(hlsa) is not None:
        return None, NEVER
    build = mode() == "kernel" or episodes >= BUILD_AT
    one_run = load(build)
    if one_run is not None:
        return _bind(one_run, hlsa), NEVER
    return None, NEVER if build else BUILD_AT


def _array(array: np.ndarray, dtype: Any, keep: list[np.ndarray]) -> int:
    """The address of ``array`` as a contiguous ``dtype`` array (a copy kept if need be)."""
    got = np.ascontiguousarray(array, dtype=dtype)
    keep.append(got)
    return int(got.ctypes.data)


def _state(array: np.ndarray, key: str, keep: list[np.ndarray]) -> int:
    """The address of a learning-state array itself (written in place: never a copy)."""
    if (array.dtype != np.float64 or not array.flags.c_contiguous
            or not array.flags.writeable or array.shape[0] != 1):
        raise ValueError(f"learner step: {key} is not a contiguous float array of one run")
    keep.append(array)
    return int(array.ctypes.data)


def _bind(one_run: Any, hlsa: HLSA) -> Any:
    """``OneRun`` on ``hlsa``'s program and arrays."""
    program = hlsa.program
    bottom, top = program.bottom, program.top
    positions = int(program.top_event_automata.shape[-1])
    dims = {
        "N_STATES": program.n_states, "N_NONTERMINALS": program.subset_automaton.shape[0],
        "POSITIONS": positions,
        "BOTTOM_SIZE": bottom.size, "BOTTOM_WIDTH": bottom.width, "TOP_SIZE": top.size,
        "TOP_WIDTH": top.width, "BOTTOM_ACCELERATES": int(bottom.accelerates),
        "TOP_ACCELERATES": int(top.accelerates),
    }
    constants = learning_constants(program)
    constants["SCRATCH"] = (np.zeros(bottom.width + 2 * positions + top.width), np.float64)
    keep: list[np.ndarray] = []
    pointers = {key: _array(array, dtype, keep) for key, (array, dtype) in constants.items()}
    for prefix, learning in (("B_", hlsa.bottom), ("T_", hlsa.top)):
        for key, name in (("P", "p"), ("RELIABILITY", "reliability"), ("MEAN", "mean"),
                          ("OBSERVATIONS", "observations"), ("UPDATES", "updates")):
            pointers[prefix + key] = _state(learning.state[name], prefix + key, keep)
    # every slot of the C layout is set (never a null pointer, never a missing dimension)
    assert set(pointers) == set(POINTERS) and set(dims) == set(DIMENSIONS)
    return one_run(tuple(dims[k] for k in DIMENSIONS), tuple(pointers[k] for k in POINTERS),
                   tuple(keep))
