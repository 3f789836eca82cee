"""The sparse layout of the subset automata: whole-process time and peak memory of n binary
state variables (``generated.state_variables(n)``, 10 runs x 50 task runs: 2^n subset
automata, of which the simulation visits one), side by side with another checkout.

For each n (12, 16, 20 by default) and each checkout, ``hgdl simulate FILE --quiet`` is run
``--repeat`` times, alternating the checkouts (the machine is shared: A/B, not against figures
from the docs); printed are the median wall and CPU time and the largest peak of the summed
resident set sizes of the process tree (``bench/process_tree.py``), and whether the two
checkouts' outputs are the same but for the elapsed time.  Each checkout's kernel is built
first (``HGDL_KERNEL=1`` on a small machine), so that no run pays the compiler.  Run::

    .venv/bin/python bench/bench_subset_layout.py [--against /path/to/other/checkout]
        [--variables 12 16 20] [--repeat 5] [--timeout 600]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import generated  # noqa: E402
from process_tree import Measurement, checkout_env, measure  # noqa: E402

_ELAPSED = re.compile(r" \([0-9.]+ s\)")


def _run(root: Path, path: Path, timeout: float, kernel: str | None = None) -> Measurement:
    env = checkout_env(root, HGDL_KERNEL=kernel)
    run = measure([sys.executable, "-m", "hgdl.cli.main", "simulate", str(path), "--quiet"],
                  cwd=root, env=env, timeout=timeout)
    if run.returncode != 0:
        raise RuntimeError(f"{root}: {path.name} failed ({run.returncode}): {run.stderr[-300:]}")
    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, default=None,
                        help="another checkout of hgdl to run side by side")
    parser.add_argument("--variables", type=int, nargs="*", default=[12, 16, 20])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--timeout", type=float, default=600.0)
    args = parser.parse_args()
    roots = [ROOT] + ([args.against.resolve()] if args.against is not None else [])
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{os.cpu_count()} CPUs, load average {load} at the start")
    with tempfile.TemporaryDirectory(prefix="hgdl-subset-") as tmp:
        small = Path(tmp) / "small.hgd"
        small.write_text(generated.state_variables(4))
        for root in roots:  # the kernel of each checkout built once
            _run(root, small, args.timeout, kernel="1")
        print(f"{'n':>3s} {'checkout':40s} {'wall s':>8s} {'CPU s':>8s} {'peak MB':>9s}")
        for n in args.variables:
            path = Path(tmp) / f"variables{n}.hgd"
            path.write_text(generated.state_variables(n))
            runs: dict[Path, list[Measurement]] = {root: [] for root in roots}
            for _ in range(args.repeat):
                for root in roots:
                    runs[root].append(_run(root, path, args.timeout))
            for root, measured in runs.items():
                print(f"{n:3d} {str(root)[-40:]:40s} "
                      f"{statistics.median(r.wall for r in measured):8.2f} "
                      f"{statistics.median(r.cpu for r in measured):8.2f} "
                      f"{max(r.peak_mib for r in measured):9.0f}", flush=True)
            if len(roots) > 1:
                outputs = {_ELAPSED.sub("", runs[root][0].stdout, count=1) for root in roots}
                print(f"    outputs {'the same' if len(outputs) == 1 else 'DIFFER'}")
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"load average {load} at the end")


if __name__ == "__main__":
    main()
