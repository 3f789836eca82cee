"""``hgdl bounds``: the convergence bounds of chapter 6 (n_min, lower bound of E[p_best(n)]).

``hgdl bounds [--plb P] R1 R2 ...`` for one automaton with the given reliabilities, or
``hgdl bounds FILE`` for every event (and state) of a machine.  See ``docs/analysis.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import TextIO

import numpy as np

from hgdl.analysis.bounds import (
    AutomatonBounds,
    convergence_bounds,
    describe_reliabilities,
    machine_bounds,
    prior_checks,
    probability_lower_bound,
)
from hgdl.analysis.text import table
from hgdl.cli import common
from hgdl.errors import EXIT_INVALID, EXIT_OK, HgdlUsageError
from hgdl.files import name_text

#: The longest (6.9) curve computed: ten million updates, far beyond any figure of the thesis.
MAX_CURVE = 10_000_000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hgdl bounds``."""
    parser.add_argument(
        "inputs",
        nargs="+",
        metavar="R_or_FILE",
        help="two or more reliabilities in [0, 1], or one .hgd file",
    )
    parser.add_argument(
        "--plb", type=float, default=0.9, metavar="P",
        help="lower bound P_LB of Pr{best estimate is the largest}, in (0, 1) (default 0.9)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument(
        "--thesis-rounding", action="store_true",
        help="eps to 4 decimals and n_min to the nearest integer, as Tables 6.1-6.2",
    )
    parser.add_argument(
        "--curve", type=int, metavar="N",
        help="also the lower bound (6.9) of E[p_best(n)] for n = 1..N",
    )
    parser.add_argument("--plot", metavar="FILE.png", help="draw the (6.9) curve(s) to FILE")


def _numbers(inputs: list[str]) -> list[float] | None:
    """The inputs as floats, or None when they are one file name."""
    values = []
    for text in inputs:
        try:
            values.append(float(text))
        except ValueError:
            if len(inputs) == 1:
                return None
            raise HgdlUsageError(
                f"expected reliabilities (numbers) or one FILE, got {text!r}"
            ) from None
    return values


def run(args: argparse.Namespace) -> int:
    """Run ``hgdl bounds``; exit code 0, or 2 for bad options."""
    if args.curve is not None and args.curve < 1:
        raise HgdlUsageError(f"--curve needs N >= 1, got {args.curve}")
    if args.curve is not None and args.curve > MAX_CURVE:
        raise HgdlUsageError(f"--curve N is at most {MAX_CURVE:,} (got {args.curve:,})")
    values = _numbers(list(args.inputs))
    from hgdl.cli.common import image_file, outputs_over_inputs

    image_file(args.plot, "--plot")
    if values is None:
        outputs_over_inputs([args.inputs[0]], [("--plot", args.plot)])
    if args.curve is not None:
        from hgdl.runtime.memory import require

        actions = len(values) if values is not None else 16
        require(48.0 * args.curve * actions, f"--curve {args.curve}", "use a smaller N")
    n_curve = args.curve
    if args.plot and n_curve is None:
        n_curve = 1200  # the range of Figs 6.1-6.2
    if values is None:
        return _run_file(args, args.inputs[0], n_curve)
    bounds = convergence_bounds(values, args.plb, thesis_rounding=args.thesis_rounding)
    curve = None if n_curve is None else probability_lower_bound(values, n_curve)
    if args.plot:
        from hgdl.analysis.plots import plot_probability_bounds

        title = f"{describe_reliabilities(values)}, delta = {bounds.delta:g}"
        plot_probability_bounds([("", curve)], title, args.plot)  # type: ignore[list-item]
        print(f"hgdl: wrote {args.plot}", file=sys.stderr)
    if args.json:
        out = bounds.to_json()
        out["best"] = bounds.best + 1  # the action's number as the text prints it (from 1)
        out["reliabilities"] = values
        if args.curve is not None and curve is not None:
            out["curve"] = curve.tolist()
        json.dump(out, sys.stdout, indent=2)
        print()
        return EXIT_OK
    _print_one(values, bounds, sys.stdout)
    if args.curve is not None and curve is not None:
        _print_curve(curve, sys.stdout)
    return EXIT_OK


def _fmt_n(n: float, thesis: bool) -> str:
    return f"{int(n)}" if thesis else f"{n:.1f}"


def _print_one(values: list[float], bounds, out: TextIO) -> None:  # type: ignore[no-untyped-def]
    m = len(values)
    mode = "thesis rounding" if bounds.thesis_rounding else "exact"
    print(
        f"P_LB = {bounds.plb:g}, m = {m}, eps = {bounds.epsilon:.6g} ({mode}), "
        f"delta = {bounds.delta:.6g}",
        file=out,
    )
    print(f"{'action':>6}  {'R':>8}  {'n_i,min':>10}", file=out)
    for i, (r, n) in enumerate(zip(values, bounds.per_action, strict=True)):
        mark = "  best" if i == bounds.best else ""
        print(f"{i + 1:>6}  {r:>8.4g}  {n:>10.1f}{mark}", file=out)
    print(f"n_min = {_fmt_n(bounds.n_min, bounds.thesis_rounding)}", file=out)


def _print_curve(curve: np.ndarray, out: TextIO) -> None:
    print(f"{'n':>6}  LB of E[p_best(n)]", file=out)
    for n, v in enumerate(curve, start=1):
        print(f"{n:>6}  {v:.6f}", file=out)


def _run_file(args: argparse.Namespace, path: str, n_curve: int | None) -> int:
    machine = common.load_model(path)
    if machine is None:
        return EXIT_INVALID
    rows = machine_bounds(
        machine, args.plb, thesis_rounding=args.thesis_rounding, curve=n_curve
    )
    from hgdl.analysis.scheme_scope import other_schemes, scope_note

    others = other_schemes(machine)  # the bounds do not apply to other schemes' automata
    rows = [r for r in rows if (r.kind, r.name) not in others]
    note = scope_note(others) if others else None
    if args.plot:
        from hgdl.analysis.plots import plot_probability_bounds

        curves = [(_row_name(r), r.curve) for r in rows if r.curve is not None]
        if not curves:
            raise HgdlUsageError(f"{path}: no event has bounds to plot")
        plot_probability_bounds(curves, f"{machine.name}: P_LB = {args.plb:g}", args.plot)
        print(f"hgdl: wrote {args.plot}", file=sys.stderr)
    if args.json:
        out = {
            "machine": machine.name,
            "file": name_text(machine.file),
            "plb": args.plb,
            "thesis_rounding": args.thesis_rounding,
            "events": [_row_json(r, args.curve is not None) for r in rows if r.kind == "event"],
            "subsets": [
                _row_json(r, args.curve is not None) for r in rows if r.kind == "subset"
            ],
            "priors": [c.to_json() for c in prior_checks(machine)],
        }
        if note is not None:
            out["note"] = note
            out["other_schemes"] = [
                {"kind": k, "automaton": n, "scheme": v} for (k, n), v in sorted(others.items())
            ]
        json.dump(out, sys.stdout, indent=2)
        print()
        return EXIT_OK
    _print_rows(machine.name, args.plb, rows, args.thesis_rounding, sys.stdout)
    if note is not None:
        print(note, file=sys.stdout)
    _print_priors(machine, sys.stdout)
    if args.curve is not None:
        for r in rows:
            if r.curve is not None:
                print(f"\n{_row_name(r)}", file=sys.stdout)
                _print_curve(r.curve, sys.stdout)
    return EXIT_OK


def _row_name(row: AutomatonBounds) -> str:
    return row.name if row.state is None else f"{row.name} [{row.state}]"


def _row_json(row: AutomatonBounds, with_curve: bool) -> dict[str, object]:
    out = row.to_json()
    if not with_curve:
        out.pop("curve", None)
    return out


def _print_rows(
    name: str, plb: float, rows: list[AutomatonBounds], thesis: bool, out: TextIO
) -> None:
    print(f"{name}: convergence bounds of chapter 6, P_LB = {plb:g} "
          "(actions ranked by J = 1 - R + C)", file=out)
    cells = [["automaton", "state", "action", "R", "C", "J", "n_i,min", "", "n_min", ""]]
    for r in rows:
        head = f"{r.kind} {r.name}"
        for i, (a, v, c) in enumerate(zip(r.actions, r.reliabilities, r.costs, strict=True)):
            first = i == 0
            b = r.bounds
            cells.append([
                head if first else "",
                (r.state or "-") if first else "",
                a if r.kind == "event" else f"production {a}",
                "?" if v is None else f"{v:.4f}",
                f"{c:.4f}",
                "?" if v is None else f"{1 - v + c:.4f}",
                "" if b is None else f"{b.per_action[i]:.1f}",
                "best" if b is not None and b.best == i else "",
                (_fmt_n(b.n_min, thesis) if b is not None else "-") if first else "",
                _note(r) if first else "",
            ])
    print(table(cells, align="lllrrrrlrl"), file=out)


def _note(row: AutomatonBounds) -> str:
    if row.bounds is None:
        return row.note or ""
    return "R from priors" if "prior" in row.sources else ""


def _print_priors(machine, out: TextIO) -> None:  # type: ignore[no-untyped-def]
    checks = prior_checks(machine)
    known = [c for c in checks if c.reliability is not None]
    if not checks:
        return
    print("\nInitial estimates (6.10): W below w2_inf = 2 R(1-R) / (R - R^(0))^2 speeds "
          "convergence up", file=out)
    if known:
        cells = [["event", "state", "algorithm", "R", "R^(0)", "W", "w2_inf", "effect"]]
        for c in known:
            assert c.w2_inf is not None
            w2 = "inf" if c.w2_inf == float("inf") else f"{c.w2_inf:.1f}"
            cells.append([
                c.event, c.state or "-", c.algorithm, f"{c.reliability:.4f}",
                f"{c.prior:.4f}", f"{c.confidence:g}", w2, c.verdict,
            ])
        print(table(cells, align="lllrrrrl"), file=out)
    if len(known) < len(checks):
        print(f"  ({len(checks) - len(known)} prior(s) of algorithms without a known true "
              "reliability: they need Monte Carlo estimates)", file=out)
