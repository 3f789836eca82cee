"""The ``hgdl`` command ends without the interpreter's teardown (``hgdl._startup.end_command``):
its exit code, its buffered output and every exit handler are kept; a thread still running
gets the ordinary exit, which waits for it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

_ENDED = """
import atexit, sys
from hgdl._startup import end_command
atexit.register(lambda: open(sys.argv[1], "w").write("handler ran"))
sys.stdout.write("buffered, not flushed")
end_command(3)
print("not reached")
"""

_THREAD = """
import sys, threading, time
from hgdl._startup import end_command

def late():
    time.sleep(0.3)
    open(sys.argv[1], "w").write("thread finished")

threading.Thread(target=late).start()
end_command(0)
print("returned")
"""


def _run(code: str, tmp_path: Path) -> tuple[subprocess.CompletedProcess[str], str]:
    mark = tmp_path / "mark"
    done = subprocess.run([sys.executable, "-c", code, str(mark)], capture_output=True,
                          text=True, timeout=60, cwd=ROOT,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))
    return done, mark.read_text() if mark.exists() else ""


def test_the_code_the_output_and_the_exit_handlers_are_kept(tmp_path: Path) -> None:
    done, mark = _run(_ENDED, tmp_path)
    assert done.returncode == 3
    assert done.stdout == "buffered, not flushed"
    assert mark == "handler ran"


def test_a_running_thread_gets_the_ordinary_exit(tmp_path: Path) -> None:
    done, mark = _run(_THREAD, tmp_path)
    assert done.returncode == 0
    assert done.stdout == "returned\n"
    assert mark == "thread finished"


_COMMAND = """
import sys
sys.orig_argv = [sys.executable, "-m", "hgdl.cli.main"]  # as the command line starts it


class Teardown:
    def __del__(self):
        sys.stderr.write("teardown ran")


kept = Teardown()  # freed only by the interpreter's teardown
from hgdl.cli.main import main
sys.exit(main(["check", sys.argv[1]]))
"""


def test_the_command_line_ends_without_the_teardown(tmp_path: Path) -> None:
    """The command's outcome - report and exit code (0 for a good file, 1 for a description at
    fault) - and no teardown after it."""
    bad = tmp_path / "bad.hgd"
    bad.write_text("machine m {\n")
    for path, code in ((ROOT / "examples" / "furnace.hgd", 0), (bad, 1)):
        done = subprocess.run([sys.executable, "-c", _COMMAND, str(path)], capture_output=True,
                              text=True, timeout=60, cwd=tmp_path,
                              env=dict(os.environ, PYTHONPATH=str(ROOT)))
        assert done.returncode == code, done.stderr
        assert (done.stdout if code == 0 else done.stderr).strip()
        assert "teardown ran" not in done.stderr
