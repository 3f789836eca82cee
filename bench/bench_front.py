"""CPU time of the front end and the analysis before the runs, per event, as descriptions grow.

For generated descriptions of ``N`` events of 2 algorithms, one production each
(``generated.many_events``), and ``E`` events x ``A`` algorithms in one task
(``generated.wide``), each size in a fresh process: the parse (:func:`hgdl.language.
parse_document`), the binding (:func:`hgdl.model.bind.bind`), the program's build
(:class:`hgdl.machine.Machine`) and the exact optimum (:func:`hgdl.analysis.optimum.optimum`),
with the process's peak resident memory.  Linear growth shows as a constant time per event.
The machine may be shared: CPU time (user + system) is printed, with the load average.
Run from the repository root::

    .venv/bin/python bench/bench_front.py [--sizes 1000,3000,10000,100x200]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

import generated  # noqa: E402
from process_tree import checkout_env  # noqa: E402


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def one(size: str) -> dict[str, float]:
    """The stages' CPU seconds for one size (``"1000"`` or ``"100x200"``), in this process."""
    import numpy  # noqa: F401 - imported before the clock starts, as the simulation does

    from hgdl.analysis.optimum import optimum
    from hgdl.language import parse_document
    from hgdl.machine import Machine
    from hgdl.model.bind import bind

    if "x" in size:
        events, algorithms = (int(k) for k in size.split("x"))
        text = generated.wide(events, algorithms)
    else:
        text = generated.many_events(int(size))
    optimum(bind(parse_document(generated.many_events(3))))  # every module and cache loaded
    out: dict[str, float] = {}
    start = _cpu()
    document = parse_document(text, "generated.hgd")
    out["parse"] = _cpu() - start
    start = _cpu()
    model = bind(document, source=text)
    out["bind"] = _cpu() - start
    start = _cpu()
    Machine(model)
    out["program"] = _cpu() - start
    start = _cpu()
    optimum(model)
    out["optimum"] = _cpu() - start
    out["peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1000,3000,10000,100x200")
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one(args.one)))
        return
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for size in args.sizes.split(","):
        result = subprocess.run([sys.executable, __file__, "--one", size], capture_output=True,
                                text=True, cwd=REPO, env=checkout_env(REPO), check=True)
        row = json.loads(result.stdout.strip().splitlines()[-1])
        events = int(size.split("x")[0])
        stages = "  ".join(f"{k} {row[k]:.2f} s ({row[k] / events * 1e6:.0f} us/event)"
                           for k in ("parse", "bind", "program", "optimum"))
        print(f"{size:>8} events: {stages}  peak {row['peak_mib']:.0f} MB")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
