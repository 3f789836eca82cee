"""What the furnace's thesis job does not build or import: the world's estimators are built when
an algorithm first reads them (the same estimators), and the command imports no json, and, where
the compiled kernel draws its choice streams, no numpy.random."""

import ast
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hgdl.plants.furnace import FurnaceWorld
from hgdl.plants.furnace.estimators import design_models
from hgdl.runtime import kernel

ROOT = Path(__file__).resolve().parents[3]
ESTIMATORS = {"energy": "theta", "flame": "gamma", "pollutant": "beta"}


def test_a_world_builds_each_estimator_from_the_design_models_when_first_read():
    world = FurnaceWorld(initial_covariance=2.5, forgetting=0.9, preheat_low=1260.0)
    world.begin_task({"fuel": "methane_n2"}, np.random.default_rng(1))
    world.features()
    assert not set(ESTIMATORS) & vars(world).keys()  # a table-driven task run built none
    models = design_models(1260.0, world.preheat_range[1])
    for name, field in ESTIMATORS.items():
        rls = getattr(world, name)
        start = getattr(models, field)
        np.testing.assert_array_equal(rls.theta, start[None, :])
        np.testing.assert_array_equal(rls.covariance, 2.5 * np.eye(start.size)[None])
        assert rls.forgetting == 0.9
        assert getattr(world, name) is rls  # built once, then kept
        rls.theta[0, 0] += 1.0  # the world's own copy, not the shared design model
        assert rls.theta[0, 0] != start[0]
    other = FurnaceWorld(initial_covariance=2.5, forgetting=0.9, preheat_low=1260.0)
    np.testing.assert_array_equal(other.energy.theta, models.theta[None, :])


_COMMAND = """
import contextlib, io, sys
from hgdl.cli.main import main
with contextlib.redirect_stdout(io.StringIO()) as out:
    code = main(["simulate", sys.argv[1], "--scenario", "thesis", "--runs", "3",
                 "--iterations", "20", "--quiet", *sys.argv[2:]])
assert code == 0 and "optimality" in out.getvalue(), code
print(sorted(sys.modules))
"""


def _loaded(*extra: str, kernel: str | None = None) -> tuple[set[str], str]:
    """The modules the thesis command (with ``extra`` arguments) imported, and its stderr."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    if kernel is not None:
        env["HGDL_KERNEL"] = kernel
    done = subprocess.run([sys.executable, "-c", _COMMAND, str(ROOT / "examples" / "furnace.hgd"),
                           *extra], capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    return set(ast.literal_eval(done.stdout.strip().splitlines()[-1])), done.stderr


def test_the_thesis_command_imports_no_json():
    """json is for --out and for a learner's state file (the machine's fingerprint is computed
    when first read)."""
    loaded, _ = _loaded()
    assert "hgdl.runtime.lockstep" in loaded and "hgdl.plants.furnace.world" in loaded
    assert "json" not in loaded


@pytest.mark.parametrize("out", [False, True])
def test_the_thesis_command_with_the_kernel_imports_no_random_generator(
        out: bool, tmp_path: Path) -> None:
    """The kernel draws the choice streams with its own PCG64 (hgdl.runtime.streams.ChoiceStreams),
    the world model makes no draw (no plant generator is made), the logarithm's probe draws
    none, the output file's temporary name is os.urandom's: numpy.random (and the secrets, hmac
    and OpenSSL it imports) is never imported, with or without --out."""
    if kernel.load(build=True) is None:
        pytest.skip("no C compiler: the numpy path draws the choice streams")
    probe = subprocess.run([sys.executable, "-c",
                            "import numpy, sys; print('numpy.random' in sys.modules)"],
                           capture_output=True, text=True, timeout=60)
    if probe.stdout.strip() == "True":
        pytest.skip("this numpy's own import imports numpy.random")
    extra = ("--out", str(tmp_path / "results.json")) if out else ()
    loaded, stderr = _loaded(*extra, kernel="1")
    assert "cannot compile" not in stderr
    assert "hgdl.runtime.kernel" in loaded and "hgdl.plants.furnace.world" in loaded
    assert not {m for m in loaded if m.startswith("numpy.random")}
    assert not loaded & {"secrets", "hmac", "_hashlib", "hgdl.runtime.seeded"}
    assert not out or (tmp_path / "results.json").is_file()


@pytest.mark.parametrize("reverse", [False, True])
def test_a_world_handed_another_generator_draws_its_owed_task_runs_from_the_last_one(
        reverse: bool) -> None:
    """begin_tasks with another generator for a world that owes draws (a new PlantStreams, or
    the same one with the worlds in another order) first makes the owed draws from the last
    generator: the same quantities as beginning every task run eagerly (begin_task)."""
    from hgdl.protocol import Batch
    from hgdl.runtime.streams import PlantStreams, plant_generators

    n, owed = 4, 3
    lazy = tuple(FurnaceWorld() for _ in range(n))
    eager = [FurnaceWorld() for _ in range(n)]
    states = tuple({"fuel": f} for f in ("methane", "methane_n2", "methane", "methane_n2"))
    first = PlantStreams(7, np.arange(n))
    second = first if reverse else PlantStreams(8, np.arange(n))
    for it in range(owed):
        FurnaceWorld.begin_tasks(Batch(np.arange(n), it, lazy, first, states))
    assert first._made is None and all(w._undrawn == owed for w in lazy)
    order = tuple(reversed(lazy)) if reverse else lazy
    FurnaceWorld.begin_tasks(Batch(np.arange(n), owed, order, second, states))
    assert all(w._undrawn == 1 for w in lazy)  # the owed draws made, the new run's owed
    old = plant_generators(7, np.arange(n))
    new = old if reverse else plant_generators(8, np.arange(n))
    for _ in range(owed):
        for j, w in enumerate(eager):
            w.begin_task(states[j], old[j])
    where = {id(w): i for i, w in enumerate(order)}
    # (the lazy worlds make the new task run's draws as they are read: world by world)
    for w, twin in zip(lazy, eager, strict=True):
        i = where[id(w)]
        twin.begin_task(states[i], new[i])
        assert (w.phase, w.demand, w.exchange) == (twin.phase, twin.demand, twin.exchange)
    assert lazy[0].phase != lazy[1].phase
