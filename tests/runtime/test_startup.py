"""What ``hgdl simulate`` of a table-driven machine imports, and the lazy scheme registry: the
modules a job does not use stay unimported (they are compiled at every start where bytecode is
not cached), and every name still reaches its class."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hgdl.schemes import registry
from hgdl.schemes.base import Scheme

ROOT = Path(__file__).resolve().parents[2]

#: modules the thesis scenario of the furnace has no use for
UNUSED = (
    "hgdl.analysis.bounds",
    "hgdl.analysis.graph",
    "hgdl.plants.furnace.optimizers",
    "hgdl.schemes.linear",
    "hgdl.schemes.pursuit",
    "hgdl.schemes.least_j",
    "hgdl.schemes.ucb",
    "hgdl.schemes.thompson",
    # no estimator, no change detector: steps 8-9 are the views alone (hgdl.runtime.views)
    "hgdl.runtime.estimation",
    "hgdl.theory.filtering",
    "hgdl.runtime.detection",
    "hgdl.runtime.estimation_report",
    "hgdl.runtime.threads",  # one group of runs
    "casadi",
    "scipy",
    "matplotlib",
    "numpy.ma",
)

_PROBE = """
import json, sys
import hgdl
machine = hgdl.load(sys.argv[1], scenario="thesis")
results = machine.simulate(runs=3, iterations=20, isolated=True, spread=False)
print(results.summary(), file=sys.stderr)
print(json.dumps(sorted(m for m in sys.modules if m.startswith(("hgdl", "casadi", "scipy",
                                                                 "matplotlib", "numpy.ma")))))
"""


def test_simulating_the_thesis_scenario_imports_nothing_it_does_not_use():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", _PROBE, str(ROOT / "examples" / "furnace.hgd")],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    loaded = set(json.loads(done.stdout))
    assert "optimality" in done.stderr  # the reports were made
    assert {"hgdl.analysis.optimum", "hgdl.analysis.optimality"} <= loaded
    assert not loaded.intersection(UNUSED)


_COMMAND = """
import contextlib, io, json, sys
from hgdl.cli.main import main
with contextlib.redirect_stdout(io.StringIO()) as out:
    code = main(["simulate", sys.argv[1], "--scenario", "thesis", "--runs", "3",
                 "--iterations", "20", "--quiet"])
assert code == 0 and "optimality" in out.getvalue(), code
print(json.dumps(sorted(sys.modules)))
"""


def test_the_command_runs_the_thesis_scenario_here_without_the_modules_of_forking():
    """The furnace's world model only feeds the trigger there: no worker process, so neither
    multiprocessing nor the compiler's modules (the kernel's library is cached or not needed:
    under the automatic choice, 3 x 20 task runs are below kernel.BUILD_AT)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), HGDL_KERNEL="")
    done = subprocess.run([sys.executable, "-c", _COMMAND, str(ROOT / "examples" / "furnace.hgd")],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    loaded = set(json.loads(done.stdout))
    assert "hgdl.runtime.lockstep" in loaded
    assert not loaded.intersection({"multiprocessing", "multiprocessing.connection",
                                    "subprocess", "tempfile"})
    # nor pathlib (with urllib.parse and ipaddress): the kernel's library is found by name;
    # nor signal's enums (the command line uses the built-in _signal)
    assert not loaded.intersection({"pathlib", "urllib.parse", "ipaddress", "signal"})


_KERNEL_JOB = """
import contextlib, io, json, sys
from hgdl.cli.main import main
from hgdl.runtime import kernel
if kernel.load(True) is None:
    print(json.dumps(None))
    raise SystemExit(0)
with contextlib.redirect_stdout(io.StringIO()) as out:
    code = main(["simulate", sys.argv[1], "--scenario", "thesis", "--runs", "3",
                 "--iterations", "20", "--quiet", "--out", sys.argv[2]])
assert code == 0 and "optimality" in out.getvalue(), code
print(json.dumps(sorted(m for m in sys.modules if m.startswith("hgdl"))))
"""


def test_the_kernel_runs_the_thesis_scenario_without_the_numpy_path_and_the_estimators(tmp_path):
    """Where the compiled kernel does steps 4-7, the numpy path's rounds of step 5 are never
    imported; nor, with no estimator and no detector, the estimation and detection modules and
    their report (the results written too)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), HGDL_KERNEL="1")
    out = tmp_path / "results.json"
    furnace = str(ROOT / "examples" / "furnace.hgd")
    done = subprocess.run([sys.executable, "-c", _KERNEL_JOB, furnace, str(out)],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    loaded = json.loads(done.stdout.strip().splitlines()[-1])
    if loaded is None:
        pytest.skip("no C compiler for the simulation kernel")
    assert out.exists()  # (the kernel ran steps 4-7: the numpy path's rounds are not imported)
    unused = {"hgdl.runtime.rounds", "hgdl.runtime.estimation", "hgdl.runtime.detection",
              "hgdl.runtime.estimation_report", "hgdl.theory.filtering"}
    assert not unused.intersection(loaded)


@pytest.mark.parametrize("name", registry.names())
def test_every_registered_name_reaches_its_class(name: str):
    cls = registry.scheme_class(name)
    assert issubclass(cls, Scheme) and cls.name == name
    assert registry.scheme_class(name) is cls


def test_a_second_scheme_under_a_built_in_name_is_refused():
    class Impostor(registry.scheme_class("ucb1")):  # type: ignore[misc, valid-type]
        name = "thompson"

    with pytest.raises(ValueError, match="'thompson' is already registered"):
        registry.register(Impostor)
    assert registry.scheme_class("thompson").__name__ == "Thompson"


#: what the process knows of OpenBLAS after numpy's import: the variable, and its threads
_BLAS = """
import json, os, sys
sys.argv = [sys.argv[1]]  # the command line is 'hgdl ...'; any other name is a program
import hgdl
import numpy
tasks = len(os.listdir("/proc/self/task")) if os.path.isdir("/proc/self/task") else None
print(json.dumps([os.environ.get("OPENBLAS_NUM_THREADS"), tasks]))
"""


def _without_blas_threads() -> dict[str, str]:
    """This process's environment without a BLAS thread count (a library imported by another
    test, e.g. dask's distributed, may have set ``OMP_NUM_THREADS`` in it)."""
    from hgdl._startup import BLAS_THREAD_VARIABLES

    return {k: v for k, v in os.environ.items() if k not in BLAS_THREAD_VARIABLES}


def _blas(argv0: str, **given: str) -> tuple[str | None, int | None]:
    env = _without_blas_threads()
    env.update(PYTHONPATH=str(ROOT), **given)
    done = subprocess.run([sys.executable, "-c", _BLAS, argv0], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=60)
    assert done.returncode == 0, done.stderr
    variable, tasks = json.loads(done.stdout)
    return variable, tasks


def _openblas() -> bool:
    import numpy

    config = numpy.show_config(mode="dicts") or {}
    return "openblas" in str(config.get("Build Dependencies", {}).get("blas", {})).lower()


def test_the_command_runs_numpys_blas_on_its_own_thread():
    """``hgdl ...`` starts numpy without OpenBLAS's thread pool (hgdl._startup): one thread
    after numpy's import, whatever the cores."""
    variable, tasks = _blas("hgdl")
    assert variable == "1"
    if not (os.path.isdir("/proc/self/task") and (os.cpu_count() or 1) > 1 and _openblas()):
        pytest.skip("one thread is all there would be: no /proc, one core, or no OpenBLAS")
    assert tasks == 1


def test_a_given_blas_thread_count_and_a_program_importing_hgdl_are_left_alone():
    assert _blas("hgdl", OPENBLAS_NUM_THREADS="3")[0] == "3"
    assert _blas("hgdl", OMP_NUM_THREADS="2")[0] is None  # OpenBLAS reads that one too
    assert _blas("hgdl", GOTO_NUM_THREADS="2")[0] is None
    assert _blas("hgdl", OPENBLAS_NUM_THREADS="")[0] == "1"  # empty: OpenBLAS's unset
    assert _blas("my_program")[0] is None


def test_a_users_program_named_hgdl_is_not_the_command(tmp_path) -> None:
    """A program of the user's named ``hgdl`` that imports hgdl keeps its collector, its BLAS
    threads and its Ctrl-C; the console script (which imports hgdl.cli.main) is the command."""

    body = ("import gc, json, os, signal\n{first}\nimport hgdl\n"
            "print(json.dumps([gc.isenabled(), os.environ.get('OPENBLAS_NUM_THREADS'),"
            " signal.getsignal(signal.SIGINT) is signal.default_int_handler]))\n")
    env = _without_blas_threads()
    env["PYTHONPATH"] = str(ROOT)
    seen = []
    for first in ("", "import hgdl.cli.main  # the console script's import"):
        script = tmp_path / ("user" if not first else "console") / "hgdl"
        script.parent.mkdir()
        script.write_text(body.format(first=first))
        done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                              env=env, timeout=60)
        assert done.returncode == 0, done.stderr
        seen.append(json.loads(done.stdout))
    assert seen[0] == [True, None, True]  # the user's program: all left alone
    enabled, variable, default_sigint = seen[1]
    assert variable == "1" and not default_sigint  # the command's start
    assert not enabled  # (paused until hgdl.cli.main.main runs, which this script never calls)
