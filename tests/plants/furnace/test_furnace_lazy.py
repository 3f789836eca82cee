"""What the furnace's thesis job does not build or import: the world's estimators are built when
an algorithm first reads them (the same estimators), and the command imports no json, and, where
the compiled kernel draws its choice streams, no numpy.random."""

import ast
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from hgdl.plants.furnace import FurnaceWorld
from hgdl.plants.furnace.estimators import design_models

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
                 "--iterations", "20", "--quiet"])
assert code == 0 and "optimality" in out.getvalue(), code
print(sorted(sys.modules))
"""


def test_the_thesis_command_imports_no_json():
    """json is for --out and for a learner's state file (the machine's fingerprint is computed
    when first read)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", _COMMAND, str(ROOT / "examples" / "furnace.hgd")],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    loaded = set(ast.literal_eval(done.stdout.strip().splitlines()[-1]))
    assert "hgdl.runtime.lockstep" in loaded and "hgdl.plants.furnace.world" in loaded
    assert "json" not in loaded


def test_the_thesis_command_with_the_kernel_imports_no_random_generator():
    """The kernel draws the choice streams with its own PCG64 (hgdl.runtime.streams.ChoiceStreams),
    the world model makes no draw (no plant generator is made), the logarithm's probe draws
    none: numpy.random (and the secrets, hmac and OpenSSL it imports) is never imported."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), HGDL_KERNEL="1")
    done = subprocess.run([sys.executable, "-c", _COMMAND, str(ROOT / "examples" / "furnace.hgd")],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    loaded = set(ast.literal_eval(done.stdout.strip().splitlines()[-1]))
    assert "hgdl.runtime.kernel" in loaded and "hgdl.plants.furnace.world" in loaded
    assert not {m for m in loaded if m.startswith("numpy.random")}
    assert not loaded & {"secrets", "hmac", "_hashlib", "hgdl.runtime.seeded"}
