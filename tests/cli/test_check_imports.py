"""`hgdl check` loads only the front end: no runtime, no plant simulation code."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _modules_after(code: str) -> list[str]:
    script = f"import sys\n{code}\nprint(' '.join(sorted(sys.modules)))\n"
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            cwd=REPO, timeout=60, check=True)
    return result.stdout.strip().splitlines()[-1].split()  # the last line: the modules


def test_importing_hgdl_does_not_load_the_runtime() -> None:
    modules = _modules_after("import hgdl")
    assert "hgdl" in modules
    assert not [m for m in modules if m.startswith("hgdl.runtime")]


def test_check_of_every_example_does_not_load_the_runtime() -> None:
    examples = sorted(str(p) for p in (REPO / "examples").glob("*.hgd"))
    assert len(examples) >= 4
    modules = _modules_after(
        "from hgdl.cli.main import main\n"
        f"assert main(['check', *{examples!r}]) == 0\n"
    )
    # nor the compiled parts (hgdl.native, the simulation kernel and ctypes that loads it)
    heavy = ("hgdl.runtime", "hgdl.machine", "hgdl.plants.codegen", "hgdl.native", "ctypes")
    loaded = [m for m in modules if m.startswith(heavy)]
    assert loaded == []


@pytest.mark.parametrize("example", sorted(p.name for p in (REPO / "examples").glob("*.hgd")))
def test_check_of_each_example_imports_no_numpy_no_plant_and_no_lark(example: str) -> None:
    """The plants' signatures are read from their source and a valid description is parsed
    from the cached tables: ``hgdl check`` imports none of numpy, the plant models, Lark,
    CasADi, python-control or matplotlib."""
    path = str(REPO / "examples" / example)
    # the check itself, not in the child process `hgdl check` forks for Python code
    modules = _modules_after(
        "from hgdl.cli.check import _check_text\n"
        f"assert _check_text({path!r}, open({path!r}).read(), False)[0] == 0\n"
    )
    heavy = ("numpy", "hgdl.plants", "lark", "casadi", "control", "matplotlib", "scipy")
    assert [m for m in modules if m.split(".")[0] in heavy or m.startswith(heavy)] == []


def test_the_lazy_names_are_the_runtime_ones() -> None:
    import hgdl
    from hgdl import machine as compiled

    assert hgdl.load is compiled.load
    assert hgdl.loads is compiled.loads
    assert hgdl.Machine is compiled.Machine
    from hgdl import Machine  # from-import goes through the module's __getattr__

    assert Machine is compiled.Machine


def test_check_of_a_table_driven_description_does_not_import_numpy() -> None:
    """A description without implementations or a scheme setting is checked without numpy."""
    example = str(REPO / "examples" / "four_algorithms.hgd")
    modules = _modules_after(
        "from hgdl.cli.main import main\n"
        f"assert main(['check', {example!r}]) == 0\n"
    )
    assert "numpy" not in modules


def test_check_of_the_plant_examples_needs_no_child_process() -> None:
    """Every path of furnace.hgd and robot.hgd is read from its source: nothing is imported,
    so nothing needs isolating in a forked child (a fresh process: the test process may have
    imported the plants)."""
    examples = [str(REPO / "examples" / name) for name in ("furnace.hgd", "robot.hgd")]
    _modules_after(
        "import os\n"
        "def no_fork():\n"
        "    raise AssertionError('forked')\n"
        "os.fork = no_fork\n"
        "from hgdl.cli import check\n"
        f"assert all(check.check_one(e, False) == 0 for e in {examples!r})\n"
    )


def test_check_of_every_example_skips_the_standard_library_it_does_not_use() -> None:
    """What only writing files, printing JSON or suggesting a name needs is imported there:
    a valid description's ``hgdl check`` (the command line, as a user runs it) loads none of it."""
    examples = sorted(str(p) for p in (REPO / "examples").glob("*.hgd"))
    modules = _modules_after(
        "import contextlib, io\n"
        "from hgdl.cli.main import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    assert main(['check', *{examples!r}]) == 0\n"
    )
    unused = {"json", "secrets", "hashlib", "random", "difflib", "pathlib"}
    assert sorted(unused.intersection(modules)) == []
