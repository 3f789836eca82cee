"""Two compiled block series side by side in one simulation (``hgdl.runtime.kernel.statistics``).

The block series of another build of the kernel (``LIBRARY``: a ``hlsa_kernel-*.so`` from the
kernel cache of another checkout, e.g. main's) and of this checkout's, each with its own kept
arrays, are fed the same live arrays of one simulation task run by task run, the two taking
turns at going first; their sums and gathered values are asserted equal at every block.  The
thread CPU time of each one's ``BlockSeries.row`` (the two C calls, numpy's logarithms and the
Python per task run) is printed for each of ``--repeat`` simulations (one group, in process),
with their ratio: measured in the same minutes on the same data, it hardly depends on the
machine's load.  Run::

    .venv/bin/python bench/bench_block_series.py LIBRARY [--machine markov7|inspection]
        [--iterations 600] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))


class _Pair:
    """The row API of two BlockSeries (``accumulation.RowSums``), timed, results compared."""

    def __init__(self, mine: Any, other: Any, spent: dict[str, float]) -> None:
        self.mine, self.other, self.spent = mine, other, spent
        self.shapes = mine.shapes

    def row_bytes(self, gather: tuple[str, ...]) -> int:
        return int(self.mine.row_bytes(gather))

    def begin(self, rows: int, gather: tuple[str, ...]) -> None:
        self.mine.begin(rows, gather)
        self.other.begin(rows, gather)

    def row(self, row: int, raw: dict[str, np.ndarray]) -> None:
        order = (("mine", self.mine), ("other", self.other))
        for name, block in order if row % 2 else order[::-1]:
            start = time.thread_time()
            block.row(row, raw)
            self.spent[name] += time.thread_time() - start

    def end(self, rows: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        sums, values = self.mine.end(rows)
        other_sums, other_values = self.other.end(rows)
        for name in sums:
            assert np.array_equal(sums[name], other_sums[name]), name
        for name in values:
            assert np.array_equal(values[name].view(np.int64),
                                  other_values[name].view(np.int64)), name
        return sums, values


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("library", type=Path, help="another build's hlsa_kernel-*.so")
    parser.add_argument("--machine", choices=("markov7", "inspection"), default="markov7")
    parser.add_argument("--iterations", type=int, default=600)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    import generated

    import hgdl
    from hgdl.runtime import kernel, lockstep
    from hgdl.runtime.kernel import statistics

    other_library = kernel._open("other", args.library)
    np.seterr(divide="ignore", invalid="ignore")  # an older build gives log2 zeros too
    spent = {"mine": 0.0, "other": 0.0}
    mine_of = statistics.block_series

    def paired(kern: Any, series: Any, runs: int) -> Any:
        mine = mine_of(kern, series, runs)
        if mine is None:
            return None
        other = statistics.BlockSeries(other_library, series, runs, kern)
        return _Pair(mine, other, spent)

    lockstep.block_series = paired  # type: ignore[assignment]
    if args.machine == "markov7":
        machine = hgdl.loads(generated.markov_machine(1000, args.iterations))
    else:
        machine = hgdl.load(ROOT / "examples" / "inspection.hgd")
    for _ in range(args.repeat):
        spent.update(mine=0.0, other=0.0)
        machine.simulate(runs=1000, iterations=args.iterations, jobs=1)
        print(f"{args.machine} 1000 x {args.iterations}: other {spent['other']:.3f} s, "
              f"this {spent['mine']:.3f} s, ratio {spent['other'] / spent['mine']:.2f}",
              flush=True)


if __name__ == "__main__":
    main()
