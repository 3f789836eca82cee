"""Case study 2: a PUMA 560 grabs a strut (thesis chapter 7.2 and Appendix A).

The world model and the implementations of the ten primitive algorithms, re-exported lazily:
importing :mod:`hgdl.plants.robot` imports neither python-control nor CasADi (each is imported
inside the function that runs a plant).

World model:
    :class:`StrutWorld` (:mod:`.world`).
Implementations (``hgdl.plants.robot:<name>`` in a ``.hgd`` file):
    ``locate_object`` - e3, a31 / a32, stereo vision (:mod:`.stereo`);
    ``plan_trajectory`` - e4, a41, minimum-jerk planner (:mod:`.trajectory`);
    e1, a11 / a12: ``hgdl.plants.robot.computed_torque:computed_torque`` - not re-exported
    here, because the function has its module's name: once the submodule is imported, the
    package attribute ``computed_torque`` is the module, whatever this file does;
    ``grasp_with_compliance`` - e2, a21-a24, and ``grasp_hard`` - e5, a51 (:mod:`.compliance`).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the lazy names below, for type checkers and for `hgdl check`'s reading
    from hgdl.plants.robot.compliance import grasp_hard, grasp_with_compliance
    from hgdl.plants.robot.stereo import locate_object
    from hgdl.plants.robot.trajectory import plan_trajectory
    from hgdl.plants.robot.world import StrutWorld

__all__ = [
    # world model
    "StrutWorld",
    # primitive algorithms
    "locate_object",
    "plan_trajectory",
    "grasp_with_compliance",
    "grasp_hard",
]

_SOURCES = {
    "StrutWorld": "world",
    "locate_object": "stereo",
    "plan_trajectory": "trajectory",
    "grasp_with_compliance": "compliance",
    "grasp_hard": "compliance",
}


def __getattr__(name: str) -> Any:
    """Import a re-exported name's module on first use (PEP 562)."""
    module = _SOURCES.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
