"""Entropy series of a simulation: events in the believed state, commands and the machine.

Per run and task run (from the estimates after the task run's updates), in the state x^ the run
believes in (the automata it uses):

* ``event_entropy_believed`` (E,): ``H(e|x^)`` of every event (Def. 5.3.11 as rebuilt,
  :func:`hgdl.theory.entropy.event_entropy`); a fixed task's entropy ``H(t|x^) = sum_{e in t}
  H(e|x^)`` (5.13) is the sum of these series over its events, for any task, since the mean over
  runs of a sum is the sum of the means (Figs 7.9 and 7.10);
* ``command_task_equivocation``, ``command_mean_task_entropy``, ``command_reliability`` (nc,):
  ``H(T_i|x^)``, ``<H(t_i|x^)>`` and ``R(c_i|x^)`` of every command's grammar
  (:func:`hgdl.theory.entropy.derivation_terms`), whichever command the run issued;
* ``issued_command_entropy``: ``H_b(R(c|x^))`` of the command the run issued;
* ``state_command_occupancy`` (S, nc), counted: whether the run's true state, over the variables
  any event sees or an ``issue ... when`` names, is s and it issued command c - the sample's
  ``Pr{x}`` and ``Pr{c|x}``.

:func:`entropy_series` turns the means into the unconditional command entropies (5.15),
``H(c_i) = H(T_i|X) + <H(t_i|X)> + H(X)``, and the machine's, Def. 5.3.14, ``H(IM) = H(C|X) +
<H(c|X)> + H(X)``, with ``Pr{x}`` the fraction of runs in x at that task run and ``Pr{c|x}`` the
fraction of those that issued c: the sum over x of ``Pr{x}`` times a mean over the runs in x is
the mean over all runs.  The occupancy is recorded for at most :data:`MAX_OCCUPANCY` (state,
command) pairs; beyond, ``H(X)`` and ``H(C|X)`` are not available.
"""

from __future__ import annotations

from collections.abc import Collection

import numpy as np

from hgdl.records import frozen
from hgdl.runtime.arrays import take_rows
from hgdl.runtime.json_series import json_series
from hgdl.runtime.program import Program
from hgdl.theory import entropy as H
from hgdl.theory.sums import prod_last, sum_last

#: (state, command) pairs beyond which the occupancy is not recorded
MAX_OCCUPANCY = 256
#: the counted series of this module
COUNTED = frozenset({"state_command_occupancy"})
#: the series of the believed state's entropy terms: recorded only when one of them (or of
#: :data:`DERIVED`, which follow from them) is asked for (:func:`terms_asked`)
TERMS = ("event_entropy_believed", "command_task_equivocation", "command_mean_task_entropy",
         "command_reliability", "issued_command_entropy")


@frozen
class EntropyLayout:
    """What the entropy series need of a program, computed once."""

    commands: int
    start: np.ndarray  # (nc, N) one-hot start symbol of each command
    premise: np.ndarray  # (P,) nonterminal of each production
    slot: np.ndarray  # (P,) action slot of each production
    following: np.ndarray  # (P,) next nonterminal or -1
    events: np.ndarray  # (P, L) event indices, -1 padded
    steps: int
    state_key: np.ndarray | None  # (n_states,) index of the seen key of each full state
    keys: int

    @staticmethod
    def of(program: Program) -> EntropyLayout:
        m = program.machine
        n_nt = len(program.nonterminals)
        nc = len(m.commands)
        start = np.zeros((nc, n_nt))
        start[np.arange(nc), program.start] = 1.0
        process = m.command_process
        named = {v for r in process.rows for v, _ in r.when} if process is not None else set()
        seen = tuple(v for v in program.variables
                     if v in named or any(v in e.sees for e in m.events))
        # the seen keys in the order they first occur among the full states
        n_keys = int(np.prod([len(program.values[program.variables.index(v)]) for v in seen]))
        state_key = program.projected_index(seen) if n_keys * nc <= MAX_OCCUPANCY else None
        return EntropyLayout(
            nc, start, program.production_subset, program.production_slot,
            program.production_next, program.production_events, m.max_derivation_steps,
            state_key, n_keys,
        )


def _believed_values(values: np.ndarray, automata: np.ndarray) -> np.ndarray:
    """``values[..., automata[...]]``: per-automaton values (..., A) at indices (..., *)."""
    lead = values.shape[:-1]
    return take_rows(values, automata.reshape(lead + (-1,))).reshape(automata.shape)


def entropy_measures(
    program: Program,
    lay: EntropyLayout,
    raw: dict[str, np.ndarray],
    h_e: np.ndarray,
    r_e: np.ndarray,
    terms: bool = True,
) -> dict[str, np.ndarray]:
    """The series of the module docstring from raw snapshots of any leading shape.

    ``terms``: compute the entropies in the believed state and the command terms (:data:`TERMS`);
    False gives the occupancy only (the terms are not asked for: :func:`terms_asked`).

    Args:
        program: the compiled machine; ``lay`` its :meth:`EntropyLayout.of`.
        raw: the snapshot arrays (``tp`` production probabilities (..., A_top, K), ``believed``
            and ``true`` full states (...,), ``command`` issued (...,)).
        h_e: ``H(e|x)`` per bottom automaton, (..., A_bottom).
        r_e: ``R(e|x)`` per bottom automaton, (..., A_bottom).
    """
    out = _believed_terms(program, lay, raw, h_e, r_e) if terms else {}
    if lay.state_key is not None:
        key = lay.state_key[raw["true"]]
        out["state_command_occupancy"] = (
            (key[..., None, None] == np.arange(lay.keys)[:, None])
            & (raw["command"][..., None, None] == np.arange(lay.commands))
        )
    return out


def _believed_terms(program: Program, lay: EntropyLayout, raw: dict[str, np.ndarray],
                    h_e: np.ndarray, r_e: np.ndarray) -> dict[str, np.ndarray]:
    """:data:`TERMS`: ``H(e|x^)`` of every event, the command terms of (5.15) and
    ``H_b(R(c|x^))`` of the issued command (arguments as :func:`entropy_measures`)."""
    believed = raw["believed"]
    ea = np.moveaxis(program.event_automaton[:, believed], 0, -1)  # (..., E) in x^
    h_believed = _believed_values(h_e, ea)  # (..., E)
    r_believed = _believed_values(r_e, ea)
    # per production: its events' entropy sum and reliability product, its probability
    valid = lay.events >= 0
    ev = np.where(valid, lay.events, 0)
    h_pick, r_pick = h_believed, r_believed
    if h_believed.shape[-1] == 0:  # no events: every production derives the empty string
        h_pick = np.zeros(h_believed.shape[:-1] + (1,))
        r_pick = np.ones(r_believed.shape[:-1] + (1,))
    h_r = sum_last(np.where(valid, h_pick[..., ev], 0.0))  # (..., P)
    r_r = prod_last(np.where(valid, r_pick[..., ev], 1.0))
    automaton = program.subset_automaton[lay.premise][:, believed]  # (P, ...)
    automaton = np.moveaxis(automaton, 0, -1)  # (..., P)
    tp = raw["tp"]
    width = tp.shape[-1]
    flat = tp.reshape(tp.shape[:-2] + (-1,))
    p_r = take_rows(flat, automaton * width + lay.slot)
    p_r = np.where(automaton >= 0, p_r, 0.0)
    # every command's grammar at once: a command axis before the nonterminals / productions
    eq, mean, rel = H.derivation_terms(
        np.broadcast_to(lay.start, believed.shape + lay.start.shape),
        p_r[..., None, :], lay.premise, lay.following, h_r[..., None, :], r_r[..., None, :],
        lay.steps,
    )
    issued = raw["command"]
    issued_r = np.take_along_axis(rel, issued[..., None], axis=-1)[..., 0]
    return {
        "event_entropy_believed": h_believed,
        "command_task_equivocation": eq,
        "command_mean_task_entropy": mean,
        "command_reliability": rel,
        "issued_command_entropy": H.binary_entropy(issued_r),
    }


def entropy_series(program: Program, means: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Unconditional command and machine entropies per task run from the mean series.

    Returns (empty when the series were not recorded):
        ``state_entropy`` (n,): H(X); ``command_entropy`` (n, nc): (5.15);
        ``command_equivocation`` (n,): H(C|X); ``mean_command_entropy`` (n,): <H(c|X)>;
        ``machine_entropy`` (n,): Def. 5.3.14.  Without the occupancy only ``command_entropy``
        is given, without H(X) (the conditional part), and ``mean_command_entropy``.
    """
    if "command_task_equivocation" not in means:
        return {}
    conditional = means["command_task_equivocation"] + means["command_mean_task_entropy"]
    out = {"mean_command_entropy": means["issued_command_entropy"]}
    occupancy = means.get("state_command_occupancy")
    if occupancy is None:
        out["command_entropy"] = conditional
        return out
    px = occupancy.sum(axis=-1)  # (n, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        pc = np.where(px[..., None] > 0, occupancy / px[..., None], 0.0)
    hx = H.state_entropy(px) + 0.0  # no -0.0
    equivocation = H.command_equivocation(px, pc)
    out.update(
        state_entropy=hx,
        command_entropy=conditional + hx[:, None],
        command_equivocation=equivocation,
        machine_entropy=equivocation + out["mean_command_entropy"] + hx,
    )
    return out


#: series of :func:`entropy_series` kept with the means (and in the results JSON)
DERIVED = ("state_entropy", "command_entropy", "command_equivocation", "mean_command_entropy",
           "machine_entropy")


def terms_asked(series: Collection[str] | None) -> bool:
    """Whether a simulation asked for ``series`` (None: every series) records :data:`TERMS`:
    when one of them or of :data:`DERIVED` is asked for."""
    return series is None or any(name in series for name in (*TERMS, *DERIVED))


def task_entropy_of(program: Program, means: dict[str, np.ndarray],
                    events: tuple[str, ...]) -> np.ndarray:
    """The mean entropy of the fixed task ``events`` per task run, ``sum_{e in t} H(e|x^)``
    (5.13), from ``event_entropy_believed``."""
    index = {e.name: i for i, e in enumerate(program.machine.events)}
    h = means["event_entropy_believed"]
    return np.sum([h[:, index[e]] for e in events], axis=0) if events else np.zeros(len(h))


def entropy_json(program: Program, means: dict[str, np.ndarray],
                 fixed_task: dict | None) -> dict:
    """The ``entropy`` field of ``hgdl.results/1`` (see docs/simulate.md): bits, per task run."""
    m = program.machine
    out: dict = {
        "unit": "bit",
        "events": [{"event": e.name, "entropy": json_series(means["event_entropy_believed"][:, i])}
                   for i, e in enumerate(m.events)],
        "commands": [
            {
                "command": c.name,
                "task_equivocation": json_series(means["command_task_equivocation"][:, i]),
                "mean_task_entropy": json_series(means["command_mean_task_entropy"][:, i]),
                "reliability": json_series(means["command_reliability"][:, i]),
                "entropy": json_series(means["command_entropy"][:, i]),
            }
            for i, c in enumerate(m.commands)
        ],
        "machine": {k: json_series(means[k]) for k in DERIVED
                    if k in means and k != "command_entropy"},
    }
    if fixed_task is not None:
        out["fixed_task"] = {
            **fixed_task,
            "entropy": json_series(task_entropy_of(program, means, tuple(fixed_task["events"]))),
        }
    return out


def read_entropy_json(program: Program, doc: dict, its: int,
                      means: dict[str, np.ndarray]) -> dict | None:
    """Put the series of an ``entropy`` field back into ``means``; return its fixed task
    (``events`` and ``chosen``) or None.  Raises ValueError naming what does not fit."""
    m = program.machine
    n_c = len(m.commands)

    def series(value: object, where: str) -> np.ndarray:
        arr = np.asarray(value, dtype=float) if isinstance(value, list) else None
        if arr is None or arr.shape != (its,):
            raise ValueError(f"entropy.{where}: expected a series of {its} numbers")
        return arr

    events, commands = doc.get("events"), doc.get("commands")
    if not isinstance(events, list) or len(events) != len(m.events):
        raise ValueError("entropy.events does not match the machine")
    if not isinstance(commands, list) or len(commands) != n_c:
        raise ValueError("entropy.commands does not match the machine")
    means["event_entropy_believed"] = np.stack(
        [series(e.get("entropy") if isinstance(e, dict) else None, f"events[{i}]")
         for i, e in enumerate(events)], axis=-1)
    for key, name in (("task_equivocation", "command_task_equivocation"),
                      ("mean_task_entropy", "command_mean_task_entropy"),
                      ("reliability", "command_reliability"), ("entropy", "command_entropy")):
        means[name] = np.stack(
            [series(c.get(key) if isinstance(c, dict) else None, f"commands[{i}].{key}")
             for i, c in enumerate(commands)], axis=-1)
    machine = doc.get("machine")
    if isinstance(machine, dict):
        for k in DERIVED:
            if k in machine and k != "command_entropy":
                means[k] = series(machine[k], f"machine.{k}")
    fixed = doc.get("fixed_task")
    if isinstance(fixed, dict) and isinstance(fixed.get("events"), list):
        return {"events": [str(e) for e in fixed["events"]], "chosen": str(fixed.get("chosen"))}
    return None
