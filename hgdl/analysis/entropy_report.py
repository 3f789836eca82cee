"""Which fixed task a simulation reports the entropy of (Fig. 7.10).

The fixed task is the one the user names; by default the optimal task of the first command the
machine issues, in the state it believes in at the start (the exact optimum of
:func:`hgdl.analysis.optimum.optimum`), and when the optimum is not known (implemented
algorithms), the task most runs derived at the end of the simulation.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from hgdl.errors import HgdlError, HgdlUsageError
from hgdl.model.machine import MachineModel

if TYPE_CHECKING:
    from hgdl.runtime.results import Results


def parse_task(machine: MachineModel, text: str | Sequence[str]) -> tuple[str, ...]:
    """``"e3 e4 e1 e2"`` (or a sequence of names) as event names; unknown names are a usage
    error."""
    names = tuple(text.replace(",", " ").split()) if isinstance(text, str) else tuple(text)
    known = [e.name for e in machine.events]
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        raise HgdlUsageError(
            f"--entropy-task: unknown event{'s' if len(unknown) > 1 else ''} "
            f"{', '.join(repr(u) for u in unknown) or '(empty task)'} (known: {', '.join(known)})"
        )
    return names


def fixed_task(results: Results, named: tuple[str, ...] | None, command: int = 0
               ) -> dict[str, Any]:
    """``{"events": [...], "chosen": "named" | "optimal" | "most frequent"}`` (module
    docstring)."""
    if named is not None:
        return {"events": list(named), "chosen": "named"}
    prog = results.program
    machine = prog.machine
    if machine.commands:
        from hgdl.analysis.optimum import state_optimum

        scen = prog.scenario.name if prog.scenario is not None else None
        try:  # the optimum in the initial state only
            opt = state_optimum(machine, scen)
        except HgdlError:
            opt = None
        if opt is not None:
            cmd = machine.commands[command]
            c = opt.command(cmd.name, prog.state_dict(prog.initial_state))
            if c.optimal_task is not None:
                return {"events": list(c.optimal_task.events), "chosen": "optimal"}
    if results.tasks:
        events = next(iter(results.tasks))  # sorted most frequent at the end first
        return {"events": list(events), "chosen": "most frequent"}
    return {"events": [], "chosen": "most frequent"}
