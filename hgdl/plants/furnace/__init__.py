"""Case Study 1 (thesis section 7.1): a glass-melting furnace with on-line estimators and
CasADi optimizers whose reliabilities emerge from the plant's physics and noise.

``world hgdl.plants.furnace:FurnaceWorld`` and the implementations
``hgdl.plants.furnace:estimate_energy_balance`` (a11), ``estimate_pollutant_levels`` (a21),
``max_thermal_efficiency`` (a31) and ``min_pollutant_levels`` (a41).  See ``docs/furnace.md``.

The four algorithms' module is imported when one of them is first asked for: a table-driven
scenario, whose world model only feeds the trigger, never imports it.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from hgdl.plants.furnace.batch import (
    differential_firing,
    locate_non_melted,
    raise_bubbler_barrier,
)
from hgdl.plants.furnace.world import FurnaceWorld

if TYPE_CHECKING:  # read statically by hgdl check (hgdl.model.bind_static); imported lazily
    from hgdl.plants.furnace.algorithms import (
        estimate_energy_balance,
        estimate_pollutant_levels,
        max_thermal_efficiency,
        min_pollutant_levels,
    )

#: the names read from the algorithms' module when first asked for
_LAZY = ("estimate_energy_balance", "estimate_pollutant_levels", "max_thermal_efficiency",
         "min_pollutant_levels")

__all__ = [
    # world model
    "FurnaceWorld",
    # primitive algorithms
    "estimate_energy_balance",
    "estimate_pollutant_levels",
    "max_thermal_efficiency",
    "min_pollutant_levels",
    # Remove Non Melted Materials (batch.py)
    "locate_non_melted",
    "raise_bubbler_barrier",
    "differential_firing",
]


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.algorithms"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
