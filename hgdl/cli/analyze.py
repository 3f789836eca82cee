"""``hgdl analyze FILE``: the exact optimum of a machine, with entropies (docs/analysis.md).

For table-driven algorithms everything is exact (:func:`hgdl.analysis.optimum.optimum`).
Implemented algorithms need reliability estimates: ``--samples N`` runs each of them at least N
times inside whole tasks (:mod:`hgdl.analysis.estimation`) and analyzes the machine with those
estimates; ``--write-priors FILE`` also writes them as initial estimates (6.10).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TextIO

from hgdl.analysis.estimation import Estimate, as_reliabilities
from hgdl.analysis.optimum import Optimum, ReliabilityUnknownError, optimum
from hgdl.analysis.text import table
from hgdl.cli import common
from hgdl.cli.common import outputs_over_inputs, seed, writable_file
from hgdl.errors import EXIT_INVALID, EXIT_OK, HgdlUsageError
from hgdl.files import name_text
from hgdl.model.machine import MachineModel, StateKey


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hgdl analyze``."""
    parser.add_argument("file", metavar="FILE", help="a .hgd machine description")
    parser.add_argument("--scenario", metavar="NAME", help="apply this scenario of the file")
    parser.add_argument("--json", action="store_true", help="print everything as JSON")
    parser.add_argument(
        "--samples", type=int, metavar="N",
        help="estimate implemented algorithms' reliabilities from at least N runs of each, "
             "in every state, inside whole tasks",
    )
    parser.add_argument("--seed", type=seed, help="seed of the estimation (default: the file's)")
    parser.add_argument(
        "--write-priors", metavar="FILE",
        help="write the estimates as priors R^(0) with confidence W = trials (needs --samples)",
    )


def _progress(stream: TextIO) -> Callable[[int, int], None]:
    """A one-line progress report on ``stream`` (a terminal), at most ten times a second."""
    started = time.monotonic()
    last = [0.0]

    def show(done: int, total: int) -> None:
        now = time.monotonic()
        if now - last[0] < 0.1 and done < total:
            return
        last[0] = now
        stream.write(f"\restimating reliabilities: {done}/{total} trials, "
                     f"{now - started:.1f} s ")
        stream.flush()

    return show


def _write_priors(path: str, machine: MachineModel, samples: int, seed: int,
                  estimates: Mapping[tuple[str, str, StateKey], Estimate]) -> None:
    """The estimates as what the language accepts: one ``prior R confidence W`` per algorithm.

    R^(0) is the estimate pooled over the states the algorithm was tried in (successes over
    trials); W, the number of observations it counts as (6.10), is the smallest per-state number
    of trials, so no state's automaton starts more certain than its own evidence.  Where the
    per-state estimates differ beyond their 95 % intervals a note says the prior pools them.
    The per-state estimates are kept in ``estimates``.
    """
    from hgdl.files import write_text_atomic

    pooled: dict[tuple[str, str], list[Estimate]] = {}
    for e in estimates.values():
        if e.trials:
            pooled.setdefault((e.event, e.algorithm), []).append(e)
    priors = []
    for (event, algorithm), rows in pooled.items():
        successes = sum(r.successes for r in rows)
        trials = sum(r.trials for r in rows)
        prior = successes / trials
        confidence = min(r.trials for r in rows)
        apart = max(r.interval[0] for r in rows) > min(r.interval[1] for r in rows)
        priors.append({
            "event": event, "algorithm": algorithm, "prior": prior, "confidence": confidence,
            "text": f"prior {prior:.4f} confidence {confidence}",
            "state_dependent": apart,
        })
        if apart:
            per = ", ".join(f"{r.state or '-'} {r.reliability:.3f}" for r in rows)
            print(f"note: {event}.{algorithm} depends on the state ({per}); its prior pools them",
                  file=sys.stderr)
    doc = {"schema": "hgdl.priors/1", "machine": machine.name, "file": name_text(machine.file),
           "samples": samples, "seed": seed, "priors": priors,
           "estimates": [e.to_json() for e in estimates.values()]}
    write_text_atomic(path, json.dumps(doc, indent=2) + "\n")


def run(args: argparse.Namespace) -> int:
    """Run ``hgdl analyze``; exit code 0, 1 (bad file) or 2 (usage)."""
    if args.samples is not None and args.samples < 1:
        raise HgdlUsageError(f"--samples needs N >= 1, got {args.samples}")
    if args.write_priors and args.samples is None:
        raise HgdlUsageError("--write-priors needs --samples")
    writable_file(args.write_priors, "--write-priors")
    outputs_over_inputs([args.file], [("--write-priors", args.write_priors)])
    machine = common.load_model(args.file)
    if machine is None:
        return EXIT_INVALID
    estimates: dict[tuple[str, str, StateKey], Estimate] = {}
    if args.samples is not None:
        from hgdl.analysis.estimation import estimate_reliabilities

        seed = machine.simulation.seed if args.seed is None else args.seed
        show = _progress(sys.stderr) if sys.stderr.isatty() else None
        estimates = estimate_reliabilities(
            machine, args.samples, scenario=args.scenario, seed=seed, progress=show
        )
        if show is not None:
            sys.stderr.write("\n")
        if args.write_priors:
            _write_priors(args.write_priors, machine, args.samples, seed, estimates)
    try:
        result = optimum(
            machine, scenario=args.scenario, reliabilities=as_reliabilities(estimates)
        )
    except ReliabilityUnknownError as err:
        hint = (
            "implemented algorithms need --samples N"
            if args.samples is None
            else "they were never reached by the sampled tasks"
        )
        raise HgdlUsageError(f"{args.file}: {err.message.split(';')[0]}; {hint}") from err
    from hgdl.analysis.sensor_value import sensor_value

    values = sensor_value(machine, result, args.scenario, as_reliabilities(estimates))
    if args.json:
        doc = result.to_json()
        doc["estimates"] = [e.to_json() for e in estimates.values()]
        if values:
            doc["value_of_sensor"] = [v.to_json() for v in values]
        json.dump(doc, sys.stdout, indent=2)
        print()
    else:
        if estimates:
            _print_estimates(estimates, args.samples, sys.stdout)
        print_optimum(result, sys.stdout)
        _print_sensor_value(values, sys.stdout)
    return EXIT_OK


def _print_sensor_value(values: Sequence[Any], out: TextIO) -> None:
    """The optimum under the file's sensors next to perfect information (docs/state.md)."""
    if not values:
        return
    print(file=out)
    print("value of the sensor: expected J at the optimum, each automaton selected by the "
          "estimated state", file=out)
    rows = [["command", "sensors", "J sensor", "J perfect", "J blind", "value", "of at most"]]
    for v in values:
        rows.append([v.command, ", ".join(v.sensors), _f(v.sensor), _f(v.perfect), _f(v.blind),
                     _f(v.blind - v.sensor), _f(v.blind - v.perfect)])
    _table(rows, out)
    for note in dict.fromkeys(n for v in values for n in v.notes):
        print(f"  note: {note}", file=out)


def _print_estimates(
    estimates: Mapping[tuple[str, str, StateKey], Estimate], samples: int, out: TextIO
) -> None:
    print(f"Monte Carlo reliabilities of implemented algorithms (>= {samples} trials each, "
          "inside whole tasks at the initial probabilities)", file=out)
    rows = [["event", "state", "algorithm", "R", "95 % interval", "std. error", "trials"]]
    for e in estimates.values():
        low, high = e.interval
        rows.append([e.event, e.state or "-", e.algorithm,
                     "-" if not e.trials else _f(e.reliability),
                     "-" if not e.trials else f"[{_f(low)}, {_f(high)}]",
                     "-" if not e.trials else _f(e.standard_error), str(e.trials)])
    _table(rows, out)
    print(file=out)


# --------------------------------------------------------------------------- text output


def _f(x: float) -> str:
    return f"{x:.4f}"


def _table(
    rows: Sequence[Sequence[str]], out: TextIO, indent: str = "  ", left: int = 3
) -> None:
    print(table(rows, left=left, indent=indent), file=out)


def print_optimum(result: Optimum, out: TextIO) -> None:
    """The optimum as readable tables."""
    scen = result.scenario or "none"
    print(f"{result.machine}: exact optimum (scenario: {scen})", file=out)
    if any(k is not None for k in result.state_probabilities):
        occ = ", ".join(f"{k}: {v:.3f}" for k, v in result.state_probabilities.items())
        print(f"state occupancy Pr{{x}} (fraction of task runs): {occ}", file=out)
    else:
        print("one environment state", file=out)

    print("\nBottom stage: algorithms per event and state, J = 1 - R + C (5.19)", file=out)
    rows = [["event", "state", "algorithm", "R", "C", "J", "p(0)", "optimal"]]
    for e in result.events:
        for i, a in enumerate(e.algorithms):
            rows.append([
                e.event if i == 0 else "", (e.state or "-") if i == 0 else "", a.algorithm,
                _f(a.reliability), _f(a.cost), _f(a.cost_function), f"{a.initial_probability:.3f}",
                "*" if a.optimal_probability > 0 else "",
            ])
    _table(rows, out)

    print("\nTop stage: productions per subset and state, J = 1 - R + C (5.23), "
          "at the optimal algorithms", file=out)
    rows = [["subset", "state", "production", "R", "C", "J", "p(0)", "optimal"]]
    for s in result.subsets:
        for i, p in enumerate(s.productions):
            body = " ".join(p.events + ((p.next,) if p.next else ())) or "(empty)"
            name = f"{s.command}/{s.premise}" + (" [direct]" if s.reinforcement == "direct" else "")
            rows.append([
                name if i == 0 else "", (s.state or "-") if i == 0 else "",
                f"{p.id}: {s.premise} -> {body}", _f(p.reliability), _f(p.cost),
                _f(p.cost_function), f"{p.initial_probability:.3f}",
                "*" if p.optimal_probability > 0 else "",
            ])
    _table(rows, out)

    print("\nTasks per command and state (R = product, C = sum over the task's events)", file=out)
    for c in result.commands:
        where = f" [{c.state}]" if c.state else ""
        opt = c.optimal_task
        if opt is None:
            print(f"  {c.command}{where}: no task has positive probability at the optimum",
                  file=out)
        else:
            print(f"  {c.command}{where}: optimal task {' '.join(opt.events) or '(empty)'} "
                  f"(productions {' '.join(map(str, opt.productions))}): "
                  f"R = {_f(opt.reliability)}, C = {_f(opt.cost)}, J = {_f(opt.cost_function)}",
                  file=out)
        least = c.least_cost_task
        if least is not None and opt is not None and least.productions != opt.productions:
            print(f"    (least J among all tasks: {' '.join(least.events) or '(empty)'}, "
                  f"J = {_f(least.cost_function)}; the HLSA chooses productions by their own J)",
                  file=out)
        rows = [["task", "productions", "R", "C", "J", "p(0)", "p(opt)"]]
        for t in c.tasks:
            rows.append([
                " ".join(t.events) or "(empty)", " ".join(map(str, t.productions)),
                _f(t.reliability), _f(t.cost), _f(t.cost_function),
                f"{t.initial_probability:.4f}", f"{t.optimal_probability:.4f}",
            ])
        _table(rows, out, indent="    ", left=2)
        if c.truncated:
            print(f"    (more tasks than listed: they cover initial probability "
                  f"{c.initial_mass:.4f})", file=out)

    print("\nEntropies in bits (Defs 5.3.11-5.3.14): at the initial / optimal probabilities",
          file=out)
    rows = [["of", "state", "initial", "optimal"]]
    for e in result.events:
        rows.append([f"event {e.event}", e.state or "-", _f(e.entropy_initial),
                     _f(e.entropy_optimal)])
    for s in result.subsets:
        for p in s.productions:
            rows.append([f"production {p.id}", s.state or "-", _f(p.entropy_initial),
                         _f(p.entropy_optimal)])
    for name, (t0, t1) in result.command_entropy.items():
        rows.append([f"command {name}", "H(T|X)", _f(t0.equivocation), _f(t1.equivocation)])
        rows.append(["", "<H(t|X)>", _f(t0.mean), _f(t1.mean)])
        rows.append(["", "H(X)", _f(t0.environment), _f(t1.environment)])
        rows.append(["", "H(c) (5.15)", _f(t0.total), _f(t1.total)])
    m0, m1 = result.machine_entropy
    rows.append(["machine", "H(C|X)", _f(m0.equivocation), _f(m1.equivocation)])
    rows.append(["", "<H(c|X)>", _f(m0.mean), _f(m1.mean)])
    rows.append(["", "H(X)", _f(m0.environment), _f(m1.environment)])
    rows.append(["", "H(IM)", _f(m0.total), _f(m1.total)])
    _table(rows, out, left=2)
    print_unconditional(result.unconditional_entropy, out)
    for note in result.notes:
        print(f"note: {note}", file=out)


def print_unconditional(found: Mapping[str, Any], out: TextIO) -> None:
    """The unconditional entropies (section 5.3: "defined from the unconditional
    reliabilities"), over the environment's occupancy Pr{x}."""
    if not found:
        return
    print("\nUnconditional entropies in bits: event H(e) = H(A|X) + <H(a|X)> + H(X) "
          "(Def. 5.3.11);\nproduction and task: the sum over their events (5.13); directly "
          "reinforced production:\nH_b(sum_x Pr{x} R(r|x)) (5.14), at the optimum", file=out)
    rows = [["of", "initial", "optimal"]]

    def cell(x: float | None) -> str:
        return "-" if x is None else _f(x)

    for name, (h0, h1) in found["events"].items():
        rows.append([f"event {name}", cell(h0), cell(h1)])
    for pid, (h0, h1) in found["productions"].items():
        rows.append([f"production {pid}", cell(h0), cell(h1)])
    for command, tasks in found["tasks"].items():
        for events, (h0, h1) in tasks.items():
            rows.append([f"task {events or '(empty)'} ({command})", cell(h0), cell(h1)])
    _table(rows, out, left=1)
