"""``hgdl verify FILE [PROPERTY]``: check the exported machine with Storm (stormpy).

Without stormpy it exits 2 and prints the line that installs it.  See docs/export.md.
"""

from __future__ import annotations

import argparse
import json
import sys

from hgdl.errors import EXIT_INVALID, EXIT_OK
from hgdl.files import name_text


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from hgdl.cli.export import add_common

    add_common(parser)
    parser.add_argument("property", nargs="?",
                        help="a PRISM property to check on the export instead of the report "
                        "(e.g. 'Pmax=? [ F \"success\" ]'; filter(avg, ..., \"begin_...\") for "
                        "one true state)")
    parser.add_argument("--policy", action="store_true",
                        help="check PROPERTY on the DTMC of hgdl analyze's optimal choices")
    parser.add_argument("--json", action="store_true", help="the report as JSON")


def run(args: argparse.Namespace) -> int:
    from hgdl import verify
    from hgdl.cli.export import load

    verify.stormpy()  # exit 2 with the install line before any work
    if args.policy and (args.learned or not args.property):
        from hgdl.errors import HgdlUsageError

        raise HgdlUsageError("--policy is for checking a PROPERTY without --learned")
    prep = load(args)
    if prep is None:
        return EXIT_INVALID
    if args.property:
        from hgdl.export.design import header_lines
        from hgdl.export.prism import render
        from hgdl.export.sources import optimal_policy

        policy = optimal_policy(prep.optimum) if args.policy else prep.policy
        model = render(prep.process, policy=policy, intervals=prep.intervals,
                       header=header_lines(prep, "prism"))
        [value] = verify.check(model.model, [("property", args.property)],
                               intervals=model.intervals, kind=model.kind)
        if args.json:
            print(json.dumps({"property": args.property, "value": value.value}))
        else:
            print(f"{value.value:.12g}")
        return EXIT_OK
    note = ""
    if prep.intervals is not None:
        reports, note = verify.interval_report(prep)
        title = f"the bounds the intervals allow ({prep.interval_note}); {note}"
    elif prep.policy is not None:
        reports = verify.learned_report(prep)
        title = f"the learned DTMC ({prep.policy.source})"
    else:
        reports = verify.design_report(prep)
        title = ("hgdl's optimum against Storm's global optimum; price = J of hgdl's policy "
                 "- the least J of any policy")
    if args.json:
        print(json.dumps({"file": name_text(args.file), "command": prep.process.command,
                          "scenario": prep.process.scenario, "what": title,
                          "states": [{"state": r.state, "occupancy": r.occupancy, **r.values}
                                     for r in reports]}, indent=1))
        return EXIT_OK
    print(f"{args.file}, command {prep.process.command}: {title}")
    columns = list(reports[0].values) if reports else []
    width = max([len("state")] + [len(r.state) for r in reports])
    print(f"  {'state':<{width}}  {'Pr{x}':>7}  " + "  ".join(f"{c:>16}" for c in columns))
    for r in reports:
        print(f"  {r.state:<{width}}  {r.occupancy:7.4f}  "
              + "  ".join(f"{r.values[c]:16.10f}" for c in columns))
    if len(reports) > 1:
        mean = {c: sum(r.occupancy * r.values[c] for r in reports) for c in columns}
        print(f"  {'Pr{x}-mean':<{width}}  {1:7.4f}  "
              + "  ".join(f"{mean[c]:16.10f}" for c in columns))
    if prep.intervals is None and prep.policy is None:
        for r in reports:
            if r.values["price"] > 1e-9:
                print(f"  {r.state}: the hierarchical decomposition costs "
                      f"{r.values['price']:.6g} in J over the best policy (which may depend on "
                      "earlier outcomes)")
    sys.stdout.flush()
    return EXIT_OK
