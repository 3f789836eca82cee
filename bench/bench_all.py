"""Every speed figure of hgdl side by side with its goal (and the pure-Python reference).

Rows (goals of the speed work; "before" is the figure measured before it, on this machine kind):

* furnace, thesis scenario, 50 x 500, whole process, with the compiled kernel
  (:mod:`hgdl.runtime.kernel`) and on the numpy path (``HGDL_KERNEL=0``), and the same
  without the second command and its trigger (the job as the goal was set) - and the pure-Python
  implementation of the same scheme (``bench/baseline_hlsa.py``) in the same run: goal 0.35 s
  and 3.5x, both as this environment runs Python ("source": ``PYTHONDONTWRITEBYTECODE``, hgdl's
  modules compiled at every start) and with bytecode cached ("pip, README": as pip installs
  hgdl, which is how the README has a user run it; the reference is timed in process); next
  to each, the floor measured in the same run and environment (``python -c "import numpy"``:
  the interpreter's start and numpy's import, which every job pays) and what hgdl adds above
  it (wall and CPU, lowest - highest of ``--repeat`` runs);
* inspection, 1000 x 500, in process (``Machine.simulate``'s default jobs: groups on threads,
  :mod:`hgdl.runtime.threads`; and one group), kernel and numpy path: goal 1 s; and the CPU time
  of recording its statistics (``Accumulator.record`` / ``flush``) within it;
* a generated 7-event machine over a 2-state Markov variable, 1000 x 600, whole process (the
  default jobs, and ``--jobs 1``; as this environment runs Python and with bytecode cached):
  goal 2 s and 150 MB;
* the on-line learner, one episode of a four-event task (``bench/bench_learner.py``): 50 us;
* the robot's main job, ``hgdl simulate examples/robot.hgd`` (warm cache), whole process and its
  worker processes: goal 10 s and 250 MB;
* ``hgdl check`` of every example, whole process: goal 0.25 s - as this environment runs Python
  (``PYTHONDONTWRITEBYTECODE`` is honoured: without cached bytecode hgdl's own modules are
  compiled at every start) and with bytecode cached (as for an installed hgdl);
* generated descriptions whose cost should follow what a machine uses (10 runs x 50 tasks): n
  binary state variables each seen by one event, ``S -> e0 S | e0`` with a small and a large
  bound (and with tasks of about 100 events, past the head of the uniforms' rows), many events
  and algorithms ("before": the previous round's figures, loaded machine); each under a
  timeout, with the memory ``hgdl check`` estimates for its arrays (``hgdl.model.cost``;
  "est. +N": on top of the interpreter's own).

Whole-process figures are medians of ``--repeat`` runs; memory is the peak of the summed resident
set sizes of the process tree (``bench/process_tree.py``).  The machine is shared: the load
average is printed before and after, and CPU time is shown next to wall time.  Run::

    .venv/bin/python bench/bench_all.py [--repeat 5] [--skip robot] [--timeout 60]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import generated  # noqa: E402
from process_tree import Measurement, checkout_env, measure  # noqa: E402

PYTHON = sys.executable
HGDL = [PYTHON, "-m", "hgdl.cli.main"]
EXAMPLES = sorted((ROOT / "examples").glob("*.hgd"))


@dataclass
class Row:
    """One line of the table."""

    job: str
    goal: str
    measured: str
    before: str
    met: bool | None  # None: no numeric goal


def _env(**changes: str | None) -> dict[str, str]:
    return checkout_env(ROOT, **changes)


@contextlib.contextmanager
def _bytecode_cached(*warm: list[str]) -> Iterator[dict[str, str]]:
    """This environment as an installed hgdl runs it: its modules' bytecode cached (pip compiles
    it) in a temporary ``PYTHONPYCACHEPREFIX``, written by one run of each ``warm`` command."""
    with tempfile.TemporaryDirectory(prefix="hgdl-pycache-") as pycache:
        cached = _env(PYTHONDONTWRITEBYTECODE=None, PYTHONPYCACHEPREFIX=pycache)
        for argv in warm:
            measure(argv, cwd=ROOT, env=cached)
        yield cached


def _measured(argv: list[str], repeat: int, env: dict[str, str] | None = None,
              timeout: float | None = None) -> list[Measurement]:
    """``repeat`` whole-process runs of ``argv``, each of which must succeed."""
    runs = [measure(argv, cwd=ROOT, env=env or _env(), timeout=timeout) for _ in range(repeat)]
    for run in runs:
        if run.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed ({run.returncode}): {run.stderr[-500:]}")
    return runs


def _whole(argv: list[str], repeat: int, env: dict[str, str] | None = None,
           timeout: float | None = None) -> tuple[float, float, float, list[Measurement]]:
    """Median wall [s], median CPU [s], largest peak [MiB] of ``repeat`` runs, and the runs."""
    runs = _measured(argv, repeat, env, timeout)
    return (statistics.median(r.wall for r in runs), statistics.median(r.cpu for r in runs),
            max(r.peak_mib for r in runs), runs)


def _times(fn: Callable[[], object], repeat: int) -> tuple[list[float], list[float]]:
    """The wall times [s] of ``repeat`` calls, and their CPU times [s] (the whole process:
    every thread)."""
    walls, cpus = [], []
    for _ in range(repeat):
        start, cpu = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return walls, cpus


def _median_time(fn: Callable[[], object], repeat: int) -> float:
    return statistics.median(_times(fn, repeat)[0])


def _warm_kernel() -> None:
    """Build the simulation kernel into the cache (once) so that no row pays the compiler."""
    subprocess.run([PYTHON, "-c", "from hgdl.runtime import kernel\n"
                    "assert kernel.load(build=True) is not None, 'no C compiler'"],
                   cwd=ROOT, env=_env(), check=True)


def one_command_furnace(work: Path) -> Path:
    """examples/furnace.hgd without its second command (events e5-e7, Remove Non Melted
    Materials and the ``commands`` block with its trigger): the furnace as the issue measured it,
    before the second command existed."""
    text = (ROOT / "examples" / "furnace.hgd").read_text()
    cut = text.index("# The second command of section 7.1.1")
    path = work / "furnace_one_command.hgd"
    path.write_text(text[:cut])
    return path


#: The floor of a whole-process job that uses numpy: the interpreter's start and numpy's import.
FLOOR = [PYTHON, "-c", "import numpy"]


def _above_floor(job: list[Measurement], floor: list[Measurement]) -> str:
    """The job's and the floor's wall and CPU (lowest - highest), and what the job adds above
    the floor (the difference of the lowest wall and of the lowest CPU times)."""
    def ranges(runs: list[Measurement]) -> str:
        walls, cpus = [r.wall for r in runs], [r.cpu for r in runs]
        return f"{_range(min(walls), max(walls))} (CPU {_range(min(cpus), max(cpus))})"

    added = min(r.wall for r in job) - min(r.wall for r in floor)
    added_cpu = min(r.cpu for r in job) - min(r.cpu for r in floor)
    return (f"job {ranges(job)}; floor (import numpy) {ranges(floor)}; hgdl adds {added:.2f} s"
            f" (CPU {added_cpu:.2f} s)")


def furnace(repeat: int, work: Path) -> list[Row]:
    """The furnace's thesis job, whole process: each row passes on the thesis job's own wall
    time (the one command's is shown beside it, as its own row in the source run)."""
    from baseline_hlsa import simulate_baseline

    import hgdl

    _warm_kernel()
    path = ROOT / "examples" / "furnace.hgd"
    argv = [*HGDL, "simulate", str(path), "--scenario", "thesis", "--quiet"]
    floor = _measured(FLOOR, repeat)
    wall, cpu, peak, runs = _whole(argv, repeat)
    wall_np, cpu_np, peak_np, _ = _whole(argv, repeat, env=_env(HGDL_KERNEL="0"))
    one = [*HGDL, "simulate", str(one_command_furnace(work)), "--scenario", "thesis", "--quiet"]
    wall_one, cpu_one, peak_one, _ = _whole(one, repeat)
    with _bytecode_cached(argv, FLOOR) as cached:
        floor_c = _measured(FLOOR, repeat, env=cached)
        wall_c, cpu_c, peak_c, runs_c = _whole(argv, repeat, env=cached)
        wall_one_c, cpu_one_c, _, _ = _whole(one, repeat, env=cached)
    model = hgdl.load(path, scenario="thesis").model
    reference = _median_time(lambda: simulate_baseline(model, 50, 500), max(1, repeat // 2))
    return [
        Row("furnace thesis 50 x 500, whole process (source)", "<= 0.35 s",
            f"{wall:.2f} s (CPU {cpu:.2f} s, {peak:.0f} MB)", "0.68 s", wall <= 0.35),
        Row("  its floor, and what hgdl adds above it", "-", _above_floor(runs, floor), "-",
            None),
        Row("  the same, numpy path (HGDL_KERNEL=0)", "-",
            f"{wall_np:.2f} s (CPU {cpu_np:.2f} s, {peak_np:.0f} MB)", "0.68 s", None),
        Row("  one command, no trigger (as in the issue)", "<= 0.35 s",
            f"{wall_one:.2f} s (CPU {cpu_one:.2f} s, {peak_one:.0f} MB)", "0.68 s",
            wall_one <= 0.35),
        Row("  the same two, bytecode cached (pip, README)", "<= 0.35 s",
            f"{wall_c:.2f} s (CPU {cpu_c:.2f} s, {peak_c:.0f} MB); one command {wall_one_c:.2f} s"
            f" (CPU {cpu_one_c:.2f} s)", "0.68 s", wall_c <= 0.35),
        Row("  its floor, and what hgdl adds, bytecode cached", "-",
            _above_floor(runs_c, floor_c), "-", None),
        Row("  pure-Python reference / hgdl, bytecode cached", ">= 3.5 x",
            f"{reference:.2f} s / {wall_c:.2f} s = {reference / wall_c:.1f} x; one "
            f"command {reference / wall_one_c:.1f} x", "- (1.9 x: the source run's)",
            reference / wall_c >= 3.5),
        Row("  the same / hgdl (source)", ">= 3.5 x",
            f"{reference:.2f} s / {wall:.2f} s = {reference / wall:.1f} x; one command "
            f"{reference / wall_one:.1f} x", "1.29 s, 1.9 x", reference / wall >= 3.5),
    ]


def _range(low: float, high: float) -> str:
    return f"{low:.2f} - {high:.2f} s"


def inspection(repeat: int) -> list[Row]:
    """inspection 1000 x 500 by ``Machine.simulate``'s defaults (on this machine's CPUs: groups
    on threads, hgdl.runtime.threads), with one group, and on the numpy path."""
    import hgdl

    _warm_kernel()
    machine = hgdl.load(ROOT / "examples" / "inspection.hgd")
    rows = []
    for label, jobs in (("inspection 1000 x 500, in process (default jobs)", None),
                        ("  the same, one group (jobs=1)", 1)):
        walls, cpus = _times(
            lambda jobs=jobs: machine.simulate(runs=1000, iterations=500, jobs=jobs), repeat)
        wall, high, cpu, cpu_high = min(walls), max(walls), min(cpus), max(cpus)
        goal = "<= 1 s" if jobs is None else "-"
        rows.append(Row(label, goal, f"{_range(wall, high)} (CPU {_range(cpu, cpu_high)})",
                        "3.75 s", wall <= 1.0 if jobs is None else None))
    before = os.environ.get("HGDL_KERNEL")
    os.environ["HGDL_KERNEL"] = "0"
    try:
        numpy_path = _median_time(lambda: machine.simulate(runs=1000, iterations=500), 1)
    finally:
        os.environ.pop("HGDL_KERNEL")
        if before is not None:
            os.environ["HGDL_KERNEL"] = before
    rows.append(Row("  the same, numpy path (HGDL_KERNEL=0)", "-", f"{numpy_path:.2f} s",
                    "3.75 s", None))
    return rows


def recording(repeat: int) -> list[Row]:
    """CPU time of recording the statistics (Accumulator.record and flush: the block buffers,
    every series, the exact sums) within inspection 1000 x 500, in process."""
    import hgdl
    from hgdl.runtime import accumulation

    machine = hgdl.load(ROOT / "examples" / "inspection.hgd")
    spent = [0.0]
    record, flush = accumulation.Accumulator.record, accumulation.Accumulator.flush

    def timed(method: Callable[..., None]) -> Callable[..., None]:
        def call(*args: object) -> None:
            start = time.process_time()
            method(*args)
            spent[0] += time.process_time() - start
        return call

    shares = []
    accumulation.Accumulator.record = timed(record)  # type: ignore[method-assign]
    accumulation.Accumulator.flush = timed(flush)  # type: ignore[method-assign]
    try:
        for _ in range(repeat):
            spent[0] = 0.0
            start = time.process_time()
            machine.simulate(runs=1000, iterations=500)
            shares.append((spent[0], time.process_time() - start))
    finally:
        accumulation.Accumulator.record, accumulation.Accumulator.flush = record, flush
    low, high = min(s for s, _ in shares), max(s for s, _ in shares)
    whole = statistics.median(t for _, t in shares)
    return [Row("  statistics recording in it (CPU)", "-",
                f"{low:.2f} - {high:.2f} s of {whole:.2f} s", "2.9 s of 6.5 s", None)]


def markov(repeat: int, work: Path) -> list[Row]:
    """The generated 7-event machine, whole process: the default jobs (groups on threads for a
    large table-driven job) and one group (``--jobs 1``), as this environment runs Python and
    with bytecode cached (as for an installed hgdl); wall and CPU as lowest - highest."""
    _warm_kernel()
    path = work / "markov7.hgd"
    path.write_text(generated.markov_machine(1000, 600))
    argv = [*HGDL, "simulate", str(path), "--quiet"]
    rows = []
    with _bytecode_cached(argv) as cached:
        for label, extra, env in (
                ("7 events, 2 Markov states, 1000 x 600, whole", [], None),
                ("  the same, one group (--jobs 1)", ["--jobs", "1"], None),
                ("  the same, bytecode cached (installed)", [], cached)):
            runs = _measured([*argv, *extra], repeat, env=env)
            walls, cpus = [r.wall for r in runs], [r.cpu for r in runs]
            peak = max(r.peak_mib for r in runs)
            wall = min(walls)
            goal = not extra
            rows.append(Row(label, "<= 2 s, <= 150 MB" if goal else "-",
                            f"{_range(wall, max(walls))} (CPU {_range(min(cpus), max(cpus))}), "
                            f"{peak:.0f} MB", "8.7 s, 308 MB",
                            wall <= 2.0 and peak <= 150 if goal else None))
    return rows


def learner() -> list[Row]:
    out = subprocess.run([PYTHON, str(ROOT / "bench" / "bench_learner.py")], cwd=ROOT,
                         env=_env(), capture_output=True, text=True, check=True).stdout
    rows = []
    for n, median in re.findall(r"(\d+)-event tasks .*? median\s+([\d.]+) us", out):
        goal = "<= 50 us" if n == "4" else "-"
        rows.append(Row(f"learner episode, {n}-event task (median)", goal, f"{median} us",
                        "173-215 us", float(median) <= 50 if n == "4" else None))
    return rows


def robot(repeat: int) -> list[Row]:
    # warm the compiled-code cache (builds e1's libraries once if they are missing: the
    # two-lane moves kernel the job runs and the CasADi chunks it falls back to)
    subprocess.run([PYTHON, "-c", "from hgdl.plants.robot.computed_torque import simulator, "
                    "moves_kernel\nsimulator(); simulator(1); moves_kernel()"],
                   cwd=ROOT, env=_env(), check=True)
    path = ROOT / "examples" / "robot.hgd"
    wall, cpu, peak, _ = _whole([*HGDL, "simulate", str(path), "--quiet"], repeat)
    return [Row("robot main job 50 x 150 (warm cache), whole", "<= 10 s, <= 250 MB",
                f"{wall:.1f} s (CPU {cpu:.1f} s), {peak:.0f} MB",
                "16-18 s quiet, 33 s loaded, 356 MB", wall <= 10.0 and peak <= 250)]


def check(repeat: int) -> list[Row]:
    rows = []
    with _bytecode_cached() as cached:
        for example in EXAMPLES:
            argv = [*HGDL, "check", str(example)]
            wall, cpu, _, _ = _whole(argv, repeat)
            measure(argv, cwd=ROOT, env=cached)  # writes the bytecode
            wall_cached, cpu_cached, _, _ = _whole(argv, repeat, env=cached)
            bytecode = " without bytecode" if os.environ.get("PYTHONDONTWRITEBYTECODE") else ""
            rows.append(Row(f"check {example.name}", "<= 0.25 s",
                            f"{wall:.3f} s (CPU {cpu:.3f}){bytecode}; "
                            f"cached {wall_cached:.3f} s (CPU {cpu_cached:.3f})",
                            "0.29 s (furnace)", min(wall, wall_cached) <= 0.25))
    return rows


def growth(work: Path, timeout: float, full: bool) -> list[Row]:
    cases: list[tuple[str, str, str]] = [
        ("8 binary variables, one per event", generated.state_variables(8), "-"),
        ("12 binary variables, one per event", generated.state_variables(12), "4.1 s, 331 MB"),
        ("S -> e0 S | e0, bound 10", generated.recursive(10), "0.27 s"),
        ("S -> e0 S | e0, bound 10000", generated.recursive(10000), "5.2 s, 338 MB"),
        ("S -> e0 S [0.99] | e0, bound 10000 (past the head)",
         generated.recursive(10000, stay=0.99), "-"),
        ("100 events x 20 algorithms", generated.wide(100, 20), "3.5 s, 104 MB"),
        ("1000 events, one production each", generated.many_events(1000), "12.7 s, 158 MB"),
    ]
    if full:
        cases += [
            ("16 binary variables, one per event", generated.state_variables(16),
             "MemoryError after 73 s, 7.6 GB"),
            ("20 binary variables, one per event", generated.state_variables(20),
             "no result in 300 s; 10ee06a: CPU 127 s, 5.9 GB (loaded)"),
            ("100 events x 200 algorithms", generated.wide(100, 200), "about 80 MB per run"),
            ("10000 events, one production each", generated.many_events(10000), "42 s, 1.4 GB"),
        ]
    from hgdl.model.bind import bind_text
    from hgdl.model.cost import estimate

    rows = []
    for k, (label, text, before) in enumerate(cases):
        path = work / f"growth{k}.hgd"
        path.write_text(text)
        estimated = estimate(bind_text(text)).bytes / 2**20  # what hgdl check warns from
        run = measure([*HGDL, "simulate", str(path), "--quiet"], cwd=ROOT, env=_env(),
                      timeout=timeout)
        if run.returncode == 0:
            result = (f"{run.wall:.2f} s (CPU {run.cpu:.2f} s), {run.peak_mib:.0f} MB "
                      f"(est. +{estimated:.0f})")
        elif run.wall >= timeout:
            result = (f"no result in {timeout:.0f} s (CPU {run.cpu:.1f} s, peak "
                      f"{run.peak_mib:.0f} MB, est. +{estimated:.0f})")
        else:
            last = (run.stderr.strip().splitlines() or ["?"])[-1][:60]
            result = f"exit {run.returncode} after {run.wall:.1f} s: {last}"
        rows.append(Row(f"10 x 50: {label}", "follows use", result, before, None))
        if label in _WRITTEN:  # the same with the results JSON written
            out = work / f"growth{k}.json"
            run = measure([*HGDL, "simulate", str(path), "--quiet", "--out", str(out)],
                          cwd=ROOT, env=_env(), timeout=timeout)
            size = out.stat().st_size / 1e6 if out.exists() else 0.0
            result = (f"{run.wall:.2f} s (CPU {run.cpu:.2f} s), {run.peak_mib:.0f} MB, "
                      f"{size:.0f} MB of JSON" if run.returncode == 0
                      else f"exit {run.returncode} after {run.wall:.1f} s")
            rows.append(Row(f"10 x 50: {label}, --out", "follows use", result,
                            _WRITTEN[label], None))
            out.unlink(missing_ok=True)
        if label in _CHECKED:  # hgdl check of the same description
            run = measure([*HGDL, "check", str(path)], cwd=ROOT, env=_env(), timeout=timeout)
            result = (f"{run.wall:.2f} s (CPU {run.cpu:.2f} s), {run.peak_mib:.0f} MB"
                      if run.returncode == 0 else f"exit {run.returncode} after {run.wall:.1f} s")
            rows.append(Row(f"check: {label}", "follows use", result, _CHECKED[label], None))
    return rows


#: the growth cases also run with ``--out``, and their CPU and peak before the JSON writer
#: (f8ec74e, quiet machine) and before the entries were written one at a time (10ee06a, load
#: 2 - 3; 100 x 200: 10ee06a, load about 8); 20 variables are not written (about 7 GB of JSON)
_WRITTEN = {
    "1000 events, one production each": "CPU 7.3 s, 262 MB; 10ee06a: CPU 2.9 s, 121 MB",
    "16 binary variables, one per event": "CPU 122 s, 4.4 GB; 10ee06a: CPU 59 s, 2.2 GB",
    "10000 events, one production each": "CPU 71 s, 2.0 GB",
    "100 events x 200 algorithms": "CPU 16.8 s, 514 MB",
}

#: the growth cases also checked (``hgdl check``), and their CPU and peak before (10ee06a,
#: load average about 8)
_CHECKED = {"10000 events, one production each": "CPU 8.7 s, 88 MB"}


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="whole-process repeats (median)")
    parser.add_argument("--robot-repeat", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=60.0,
                        help="seconds allowed to each generated description")
    parser.add_argument("--full", action="store_true",
                        help="also the large generated descriptions (16 variables, 10000 events)")
    parser.add_argument("--skip", nargs="*", default=[],
                        choices=["furnace", "inspection", "recording", "markov", "learner",
                                 "robot", "check", "growth"])
    args = parser.parse_args()
    print(f"hgdl speed figures, {os.cpu_count()} CPUs, {_load()} at the start")
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="hgdl-bench-") as tmp:
        work = Path(tmp)
        jobs: dict[str, Callable[[], list[Row]]] = {
            "furnace": lambda: furnace(args.repeat, work),
            "inspection": lambda: inspection(max(1, args.repeat // 2)),
            "recording": lambda: recording(max(1, args.repeat // 2)),
            "markov": lambda: markov(max(1, args.repeat // 2), work),
            "learner": learner,
            "robot": lambda: robot(args.robot_repeat),
            "check": lambda: check(args.repeat),
            "growth": lambda: growth(work, args.timeout, args.full),
        }
        for name, job in jobs.items():
            if name in args.skip:
                continue
            try:
                new = job()
            except Exception as exc:  # noqa: BLE001 - one failing row must not hide the others
                new = [Row(name, "-", f"failed: {str(exc)[-120:]}", "-", False)]
            for row in new:
                _print(row)
            rows += new
    met = sum(r.met is True for r in rows)
    graded = sum(r.met is not None for r in rows)
    print(f"{met} of {graded} goals met; {_load()} at the end")


_HEADER_PRINTED = [False]


def _print(row: Row) -> None:
    if not _HEADER_PRINTED[0]:
        print(f"{'job':48s} {'goal':20s} {'measured':52s} {'before':24s}")
        _HEADER_PRINTED[0] = True
    verdict = {True: "met", False: "NOT met", None: ""}[row.met]
    print(f"{row.job:48s} {row.goal:20s} {row.measured:52s} {row.before:24s} {verdict}",
          flush=True)


if __name__ == "__main__":
    main()
