"""A Ctrl-C whose KeyboardInterrupt lands in a finalizer (where Python cannot let it propagate:
"Exception ignored in ...") is delivered again to the command's own code: the command stops
there, exits 130 with its one line, and no traceback of the hook that delivers it is printed
(docs/cli.md, exit code 130)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: a command whose Ctrl-C arrives inside a finalizer (deterministically: the finalizer raises
#: the signal itself), then runs Python code where the interrupt can propagate
SCRIPT = """
import _signal, sys
from hgdl.cli import main as cli

class Finalized:
    def __del__(self):
        _signal.raise_signal(_signal.SIGINT)  # the handler's KeyboardInterrupt is ignored here

def command(argv):
    Finalized()
    for _ in range({loops}):
        pass
    print("not stopped", flush=True)
    return 0

cli._main = command
print("exit", cli.main([]), flush=True)
"""


def run(loops: int) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", SCRIPT.format(loops=loops)], env=env,
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("loops", [0, 1, 1000])
def test_interrupt_lost_in_a_finalizer_is_delivered_again(loops: int) -> None:
    r = run(loops)
    assert r.stderr == "hgdl: interrupted\n", r.stderr  # no "Exception ignored", no traceback
    assert r.stdout == "exit 130\n", r.stdout  # stopped in the command's own code


def test_the_hook_leaves_other_unraisable_exceptions_to_the_previous_hook() -> None:
    script = SCRIPT.replace("_signal.raise_signal(_signal.SIGINT)", "raise ValueError('kept')")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", script.format(loops=1)], env=env,
                       capture_output=True, text=True, timeout=60)
    assert "Exception ignored in" in r.stderr and "ValueError: kept" in r.stderr, r.stderr
    assert r.stdout == "not stopped\nexit 0\n", r.stdout


@pytest.mark.parametrize("without", ["import ctypes", "CDLL(None)"])
def test_without_ctypes_the_command_runs_to_its_end_then_exits_130(without: str) -> None:
    """No ctypes (or no ``CDLL(None)``, which raises TypeError on Windows): the interrupt is not
    delivered again, and the command still exits 130, once it is done (docs/cli.md)."""
    lacking = ("sys.modules['ctypes'] = None\n" if without == "import ctypes" else
               "import ctypes\n"
               "def CDLL(name):\n    raise TypeError('no CDLL(None)')\n"
               "ctypes.CDLL = CDLL\n")
    script = "import sys\n" + lacking + SCRIPT.format(loops=1)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.stdout == "not stopped\nexit 130\n", r.stdout
    assert "Traceback" not in r.stderr and "TypeError" not in r.stderr, r.stderr
