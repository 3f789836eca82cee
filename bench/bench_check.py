"""Whole-process time of ``hgdl check`` for every example: wall and CPU, median of several runs.

Goal: at most 0.25 s, Python start-up included (docs/performance.md).  Each example is measured
as this environment runs Python (``PYTHONDONTWRITEBYTECODE`` honoured: without cached bytecode
hgdl's own modules are compiled at every start) and with bytecode cached (in a temporary
``PYTHONPYCACHEPREFIX``, as for an installed hgdl).  The first run of each writes hgdl's caches
(bytecode, the parser tables) and is not counted.  CPU is user + system time of the child (the
machine may be shared: the load average is printed).  Run from the repository root::

    .venv/bin/python bench/bench_check.py [--repeat 11] [FILE ...]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

from process_tree import checkout_env  # noqa: E402


def _env(**changes: str | None) -> dict[str, str]:
    return checkout_env(REPO, **changes)


def _once(argv: list[str], env: dict[str, str]) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    result = subprocess.run(argv, capture_output=True, cwd=REPO, env=env)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if result.returncode != 0:
        sys.exit(f"{' '.join(argv)} failed:\n{result.stderr.decode()}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def measure(file: Path, repeat: int, env: dict[str, str]) -> tuple[float, float, float]:
    """Median wall, median CPU and minimum wall [s] of ``repeat`` runs of ``hgdl check FILE``."""
    argv = [sys.executable, "-m", "hgdl.cli.main", "check", str(file)]
    _once(argv, env)  # writes the caches
    runs = [_once(argv, env) for _ in range(repeat)]
    return (statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs),
            min(r[0] for r in runs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="*", type=Path,
                        default=sorted((REPO / "examples").glob("*.hgd")))
    parser.add_argument("--repeat", type=int, default=11)
    args = parser.parse_args()
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    bare = min(_once([sys.executable, "-c", "pass"], _env())[0] for _ in range(5))
    print(f"bare interpreter start-up: {bare * 1e3:.0f} ms")
    with tempfile.TemporaryDirectory(prefix="hgdl-pycache-") as pycache:
        modes = {"as run here" + (" (no bytecode)" if os.environ.get("PYTHONDONTWRITEBYTECODE")
                                  else ""): _env(),
                 "bytecode cached": _env(PYTHONDONTWRITEBYTECODE=None,
                                         PYTHONPYCACHEPREFIX=pycache)}
        for file in args.files:
            name = file.relative_to(REPO) if file.is_relative_to(REPO) else file
            for mode, env in modes.items():
                wall, cpu, fastest = measure(file, args.repeat, env)
                print(f"hgdl check {name} [{mode}]: wall median {wall * 1e3:.0f} ms "
                      f"(min {fastest * 1e3:.0f}), CPU median {cpu * 1e3:.0f} ms "
                      f"over {args.repeat} runs (goal <= 250 ms)")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
