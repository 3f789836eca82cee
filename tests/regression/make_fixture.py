"""The regression fixture: hgdl's outputs at fixed seeds, recorded so refactorings keep them exact.

Run ``python tests/regression/make_fixture.py`` to (re)write ``tests/regression/fixtures/``;
``tests/regression/test_regression.py`` regenerates every case and compares it with the stored
one bit for bit (floats with ``==``).  Recorded: the results JSON (``hgdl.results/1``, elapsed
time removed) of every example and scenario - table-driven ones at 20 runs x 200 iterations, the
plant models at 2 x 10 - with one and two processes for one table-driven and one plant example,
plus a digest of the exact (unrounded) mean series; the learner's snapshot and state after
scripted episodes, and a restored learner's continuation from a stored ``hgdl.learner/1`` file;
``hgdl analyze --json`` and ``hgdl bounds --json`` of the examples.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = Path(__file__).resolve().parent / "fixtures"
EXAMPLES = ROOT / "examples"

#: (file, scenario, runs, iterations, jobs)
TABLE = ("four_algorithms", "inspection")
PLANT = ("furnace", "robot")
PLANT_TABLE_SCENARIOS = {("furnace", "thesis"), ("furnace", "thesis_tracked"),
                         ("furnace", "thesis_belief"),
                         ("furnace", "thesis_analyser"), ("furnace", "thesis_detected")}


def _scenarios(name: str) -> list[str | None]:
    import hgdl

    model = hgdl.load(EXAMPLES / f"{name}.hgd").model
    return [None] + [s.name for s in model.scenarios]


def simulation_cases() -> list[tuple[str, str | None, int, int, int]]:
    """Every example and scenario, with run sizes; jobs 2 for one table and one plant example."""
    cases: list[tuple[str, str | None, int, int, int]] = []
    for name in TABLE + PLANT:
        for scen in _scenarios(name):
            table = name in TABLE or (name, scen) in PLANT_TABLE_SCENARIOS
            runs, its = (20, 200) if table else (2, 10)
            cases.append((name, scen, runs, its, 1))
    cases.append(("inspection", None, 20, 200, 2))
    cases.append(("furnace", None, 2, 10, 2))
    return cases


def _case_name(name: str, scen: str | None, runs: int, its: int, jobs: int) -> str:
    return f"simulate-{name}-{scen or 'default'}-{runs}x{its}-j{jobs}"


def _digest(array: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(array, dtype=np.float64).tobytes()).hexdigest()


def simulate_case(name: str, scen: str | None, runs: int, its: int, jobs: int) -> dict[str, Any]:
    import hgdl

    machine = hgdl.load(EXAMPLES / f"{name}.hgd", scenario=scen)
    results = machine.simulate(runs=runs, iterations=its, jobs=jobs)
    doc = results.to_dict()
    doc.pop("elapsed_seconds", None)
    # outputs added after the fixture was stored (regret; tests/runtime/test_regret.py checks
    # them): left out, so that every output that existed is still compared bit for bit
    doc.pop("regret", None)
    added = {"task_true_cost_function", "true_state_occupancy"}
    doc["exact_means"] = {
        k: _digest(v) for k, v in sorted(results.means.items()) if k not in added
    }
    return doc


def learner_case(name: str, scen: str | None, episodes: int, seed: int) -> dict[str, Any]:
    """Scripted episodes: every step executed as the file defines it (tables)."""
    import hgdl

    machine = hgdl.load(EXAMPLES / f"{name}.hgd", scenario=scen)
    learner = machine.learner(seed=seed)
    tasks = []
    for k in range(episodes):
        state = None
        if machine.program.variables and k % 3 == 2:
            var = machine.program.variables[0]
            state = {var: machine.program.values[0][-1]}
        episode = learner.start(state=state)
        verdicts = [step.execute() for step in episode]
        y = episode.finish()
        tasks.append({"task": list(episode.task), "verdicts": verdicts, "y": y})
    state = learner.to_state()
    state.pop("fingerprint", None)
    state.pop("schemes", None)  # recorded since the scheme interface; its own tests check it
    return {"tasks": tasks, "snapshot": learner.snapshot(), "state": state}


def restore_case() -> dict[str, Any]:
    """A learner restored from a stored hgdl.learner/1 file continues exactly."""
    import hgdl

    machine = hgdl.load(EXAMPLES / "inspection.hgd")
    stored = FIXTURES / "learner-inspection-state.json"
    if not stored.exists():  # written once, by the code of the time, and kept as it is
        learner = machine.learner(seed=5)
        for _ in range(30):
            ep = learner.start()
            for step in ep:
                step.execute()
            ep.finish()
        learner.save(stored)
    learner = machine.restore(stored)
    for _ in range(20):
        ep = learner.start()
        for step in ep:
            step.execute()
        ep.finish()
    return {"snapshot": learner.snapshot()}


def cli_json(argv: list[str]) -> Any:
    from hgdl.cli.main import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    if code != 0:
        raise RuntimeError(f"hgdl {' '.join(argv)} exited {code}")
    return json.loads(out.getvalue())


def cases() -> dict[str, Callable[[], Any]]:
    """Every recorded case by name."""
    out: dict[str, Callable[[], Any]] = {}
    for c in simulation_cases():
        out[_case_name(*c)] = lambda c=c: simulate_case(*c)
    out["learner-four_algorithms-both"] = lambda: learner_case("four_algorithms", "both", 60, 3)
    out["learner-inspection"] = lambda: learner_case("inspection", None, 60, 1)
    out["learner-furnace-thesis"] = lambda: learner_case("furnace", "thesis", 40, 2)
    out["learner-inspection-restored"] = restore_case
    for name in TABLE + PLANT:
        for scen in _scenarios(name):
            table = name in TABLE or (name, scen) in PLANT_TABLE_SCENARIOS
            argv = ["analyze", str(EXAMPLES / f"{name}.hgd"), "--json"]
            if scen:
                argv += ["--scenario", scen]
            if not table:  # implemented algorithms: Monte Carlo reliabilities, few samples
                argv += ["--samples", "2", "--seed", "3"]
            out[f"analyze-{name}-{scen or 'default'}"] = lambda argv=argv: cli_json(argv)
        out[f"bounds-{name}"] = lambda name=name: cli_json(
            ["bounds", str(EXAMPLES / f"{name}.hgd"), "--json", "--curve", "20"]
        )
    out["bounds-numbers"] = lambda: cli_json(["bounds", "0.8", "0.85", "0.9", "--json"])
    return out


def same(a: Any, b: Any, where: str = "") -> str | None:
    """Where ``a`` and ``b`` first differ (None if identical; floats with ==, NaN equals NaN)."""
    if isinstance(a, float) and isinstance(b, float):
        if a == b or (math.isnan(a) and math.isnan(b)):
            return None
        return f"{where}: {a!r} != {b!r}"
    if type(a) is not type(b):
        return f"{where}: {type(a).__name__} {a!r} != {type(b).__name__} {b!r}"
    if isinstance(a, dict):
        if set(a) != set(b):  # the order of keys carries no meaning
            return f"{where}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            d = same(a[k], b[k], f"{where}/{k}")
            if d:
                return d
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{where}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            d = same(x, y, f"{where}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{where}: {a!r} != {b!r}"


def normalize(value: Any) -> Any:
    """The value as it reads back from compact JSON (tuples -> lists, int keys -> str), with
    paths inside the repository made relative to it (the fixture holds in any checkout)."""
    text = json.dumps(value, separators=(",", ":")).replace(json.dumps(str(ROOT))[1:-1] + "/", "")
    return json.loads(text)


def main() -> None:
    FIXTURES.mkdir(parents=True, exist_ok=True)
    only = set(sys.argv[1:])
    for name, make in cases().items():
        if only and name not in only:
            continue
        value = normalize(make())
        (FIXTURES / f"{name}.json").write_text(json.dumps(value, separators=(",", ":")) + "\n")
        print("wrote", name)


if __name__ == "__main__":
    main()
