"""Memory a request needs, estimated before the work, so an impossible one is a clear refusal
(exit 2) instead of a ``MemoryError`` after minutes."""

from __future__ import annotations

from typing import TYPE_CHECKING

from hgdl.errors import HgdlUsageError
from hgdl.model.cost import BLOCK, SHARE, physical_bytes, series_bytes
from hgdl.model.cost import gigabytes as _gb

if TYPE_CHECKING:
    from hgdl.runtime.program import Program

__all__ = ["SHARE", "check_simulation", "physical_bytes", "require", "simulation_bytes"]


def require(needed: float, request: str, advice: str) -> None:
    """Refuse ``request`` (a usage error) when it needs more than :data:`SHARE` of the memory."""
    total = physical_bytes()
    if total is not None and needed > SHARE * total:
        raise HgdlUsageError(
            f"{request} needs about {_gb(needed)} of memory, more than this machine's "
            f"{_gb(total)} allow; {advice}"
        )


def simulation_bytes(program: Program, runs: int, iterations: int) -> float:
    """Bytes a simulation keeps per iteration, times the iterations.

    Per iteration: the int64 sums of every series (4 per algorithm and per production slot, 4 per
    event automaton, 1 per subset automaton, 3 per task), held again as float means and once more
    while merging; and one task code per run.  In the sparse layout of the subset automata
    (:func:`hgdl.runtime.subset_series.sparse`) theirs for those a simulation can visit, and the
    runs' event estimates (:func:`hgdl.model.cost.series_bytes`).
    """
    from hgdl.runtime.subset_series import sparse

    ab, kb = program.bottom.mask.shape
    at, kt = program.top.mask.shape
    steps = program.machine.max_derivation_steps if sparse(program, runs, iterations) else None
    return series_bytes(ab, kb, at, kt, runs, iterations, steps)


def spread_bytes(program: Program, runs: int, iterations: int, gather: tuple[str, ...],
                 samples: int = 0, processes: bool = False) -> float:
    """Bytes the spread across runs needs (:mod:`hgdl.runtime.spread`) at its peak.

    ``gather`` names the series gathered per run (none: nothing is needed).  When worker
    ``processes`` ran the runs, their per-run values (:func:`~hgdl.runtime.spread.gather_bytes`:
    8 bytes per value, run and iteration, plus one byte of success) are held twice (the parts
    received and their concatenation) and reducing them adds each run's cumulative success rate
    (an int64 and a float64 per run and iteration).  In this process they are reduced block by
    block as they come (``hgdl.runtime.accumulation``): one byte of success per run and
    iteration, and for one block of at most ``BLOCK`` task runs the values, numpy's copy of them
    for the quantiles and the cumulative success rate.  The results keep the standard deviation
    and five quantiles (6 floats per gathered value and iteration) and the ``samples`` runs'
    series.
    """
    if not gather:
        return 0.0
    from hgdl.runtime import spread as spr

    width = sum(spr.width(program, name) for name in gather)
    kept = 8 * iterations * width * (6 + min(samples, runs))
    if processes:
        held = spr.gather_bytes(program, runs, iterations, gather) * 2
        return float(held + 16 * runs * iterations + kept)
    block = min(iterations, BLOCK) * runs
    return float(runs * iterations + block * (2 * 8 * width + 16) + kept)


def check_simulation(program: Program, runs: int, iterations: int, gather: tuple[str, ...] = (),
                     samples: int = 0, processes: bool = False) -> None:
    """Refuse a simulation whose series and spread (:func:`spread_bytes`) cannot fit in memory."""
    needed = simulation_bytes(program, runs, iterations)
    needed += spread_bytes(program, runs, iterations, gather, samples, processes)
    require(
        needed,
        f"{runs} runs x {iterations} iterations",
        "use fewer iterations" + (" or runs" if gather else ""),
    )
