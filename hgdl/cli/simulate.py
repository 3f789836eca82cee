"""``hgdl simulate FILE``: the execution algorithm over many sample functions (thesis 5.7)."""

from __future__ import annotations

import argparse
import sys

from hgdl.cli.common import (
    csv_over_inputs,
    image_file,
    load_or_report,
    outputs_over_inputs,
    positive,
    seconds,
    seed,
    simulate_or_report,
    writable_file,
    writable_folder,
)
from hgdl.errors import EXIT_INTERRUPTED, EXIT_INVALID, EXIT_OK, HgdlUsageError

#: The files ``--csv DIR`` writes.
CSV_NAMES = ("productions.csv", "algorithms.csv", "events.csv", "tasks.csv")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="machine description (.hgd)")
    parser.add_argument("--runs", type=positive, help="sample functions (default: from the file)")
    parser.add_argument(
        "--iterations", type=positive, help="task runs per sample function (default: from the file)"
    )
    parser.add_argument("--seed", type=seed, help="random seed (default: from the file)")
    parser.add_argument("--scenario", help="named scenario of the file to apply")
    parser.add_argument("--scheme", metavar="NAME[:KEY=VALUE,...]",
                        help="learning scheme of both stages, overriding the file's, with its "
                        "parameters (e.g. ucb1:c=2)")
    parser.add_argument("--command", help="command to issue at every task run (default: the "
                        "file's commands block, else its first command)")
    parser.add_argument(
        "--entropy-task",
        metavar="EVENTS",
        help="the fixed task whose entropy is reported and drawn, e.g. 'e3 e4 e1 e2' "
        "(default: the optimal task, else the most frequent at the end)",
    )
    parser.add_argument("--out", metavar="FILE.json", help="write the hgdl.results/1 JSON")
    parser.add_argument("--csv", metavar="DIR", help="write the series as CSV files into DIR")
    parser.add_argument("--plot", metavar="FILE.png", help="draw figures in the thesis's style")
    parser.add_argument(
        "--jobs",
        type=positive,
        default=None,
        help="groups to split the runs into, on threads of this process for a table-driven "
        "machine, else in worker processes; results are identical whatever it is (default: "
        "every CPU when plant models run; for a table-driven machine the C kernels simulate, "
        "up to every CPU with each group keeping 200 runs and 10,000 of the kernels' work per "
        "task run (its runs x the learning arrays' entries + 8), if 2 or more and the spread "
        "for --out/--csv/--plot fits in 128 MB; else 1)",
    )
    parser.add_argument(
        "--timeout",
        type=seconds,
        metavar="SECONDS",
        help="time limit of every call into an implementation or world model; one that "
        "overruns it stops the simulation with an error (default: no limit)",
    )
    parser.add_argument(
        "--sample-runs",
        type=int,
        default=0,
        metavar="N",
        help="keep the whole series of runs 0..N-1 in the results (default 0)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    writable_file(args.out, "--out")
    image_file(args.plot, "--plot")
    outputs_over_inputs([args.file], [("--out", args.out), ("--plot", args.plot)])
    csv_over_inputs([args.file], args.csv, CSV_NAMES)
    writable_folder(args.csv, "--csv")
    if args.sample_runs < 0:
        raise HgdlUsageError(f"--sample-runs must be at least 0 (got {args.sample_runs})")
    machine = load_or_report(args.file, args.scenario)
    if machine is None:
        return EXIT_INVALID
    if args.scheme is not None:
        from hgdl.runtime.override import scheme_choice, with_scheme

        machine.program = with_scheme(machine.program, scheme_choice(args.scheme))
    bar = None
    if not args.quiet:
        from hgdl.cli.progress import ProgressBar

        bar = ProgressBar(machine.name)
    try:
        results = simulate_or_report(
            machine,
            args.out,
            runs=args.runs,
            iterations=args.iterations,
            seed=args.seed,
            jobs=args.jobs,
            command=args.command,
            progress=bar.update if bar else None,
            timeout=args.timeout,
            samples=args.sample_runs,
            entropy_task=args.entropy_task,
            # the spread over runs is read only by what is written (the summary does not)
            spread=bool(args.out or args.csv or args.plot),
            series=None if args.out or args.csv or args.plot else (),  # no terms: not printed
        )
    finally:
        if bar is not None:
            bar.close()
    written: list[str] = []
    if args.out:
        results.to_json(args.out)
        written.append(str(args.out))
    if args.csv:
        written.extend(str(p) for p in results.to_csv(args.csv))
    if args.plot and results.iterations > 0:
        results.plot(args.plot)
        written.append(str(args.plot))
    print(results.summary())
    if written:
        print(f"hgdl: wrote {', '.join(written)}", file=sys.stderr)
    if not results.completed:
        print(
            f"hgdl: interrupted after {results.iterations} of {results.requested_iterations} "
            "task runs" + (f"; partial results written to {args.out}" if args.out else ""),
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    return EXIT_OK
