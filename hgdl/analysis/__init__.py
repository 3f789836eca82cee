"""Design-time analysis of a machine (see docs/analysis.md).

* :mod:`hgdl.theory.entropy` - entropies of Defs 5.3.8-5.3.14 (bits);
* :mod:`hgdl.analysis.bounds` - convergence bounds of chapter 6 (n_min, E[p_best(n)], w2);
* :mod:`hgdl.analysis.optimum` - the exact optimum of the hierarchical automaton;
* :mod:`hgdl.analysis.graph` - the machine as a DOT text or a matplotlib picture.

Nothing here imports matplotlib until a picture is drawn, nor the bounds and the graph until
one of their names is read (``hgdl simulate`` reports the optimum, not them).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from hgdl.analysis.optimum import Optimum, ReliabilityUnknownError, optimum

#: the names read from a submodule when first asked for
_LAZY = {
    "convergence_bounds": "bounds",
    "probability_lower_bound": "bounds",
    "w2": "bounds",
    "w2_inf": "bounds",
    "machine_bounds": "bounds",
    "prior_checks": "bounds",
    "machine_graph": "graph",
    "to_dot": "graph",
}

__all__ = [
    # chapter 6
    "convergence_bounds",
    "probability_lower_bound",
    "w2",
    "w2_inf",
    "machine_bounds",
    "prior_checks",
    # exact optimum
    "optimum",
    "Optimum",
    "ReliabilityUnknownError",
    # pictures
    "machine_graph",
    "to_dot",
]


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{_LAZY[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
