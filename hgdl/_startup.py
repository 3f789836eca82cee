"""Ctrl-C while the ``hgdl`` command is still starting (importing): exit 130 with one line.

Imported first by ``hgdl/__init__.py``.  Only when this process *is* the command line
(``hgdl ...``, ``python -m hgdl.cli.main ...`` or ``python -m hgdl ...``), SIGINT is answered by
"hgdl: interrupted" and exit code 130 until :func:`hgdl.cli.main.main` takes over (a program that
merely imports hgdl is never affected).  The built-in ``_signal`` module is used, not ``signal``:
importing ``signal`` imports ``enum``, long enough for a Ctrl-C to land in it.

When the command's work is done, :func:`end_command` ends the process without the interpreter's
teardown.
"""

from __future__ import annotations

import _signal
import os
import sys


def is_command_line() -> bool:
    """Whether this process was started as the ``hgdl`` command."""
    argv = list(getattr(sys, "orig_argv", []))
    if "-m" in argv and argv[argv.index("-m") + 1 : argv.index("-m") + 2] in (
        ["hgdl.cli.main"],
        ["hgdl"],
    ):
        return True
    return bool(sys.argv) and os.path.basename(sys.argv[0]) == "hgdl"


def forget_unhandled_interrupt() -> None:
    """Clear CPython's note of a KeyboardInterrupt that left an evaluation of source text.

    CPython records, for every ``exec``/``eval`` of a string (``dataclasses`` and ``typing``
    build methods that way while modules are imported), whether a KeyboardInterrupt escaped it,
    and clears the record only when the next such evaluation starts - never when the exception
    is caught further up.  A ``python -m`` process whose record is set ends, after the
    interpreter's shutdown, by sending itself SIGINT: exit -2 instead of the code hgdl decided.
    Evaluating a constant starts a new evaluation and so clears the record.
    """
    eval("None")


def end_command(code: int) -> None:
    """End the ``hgdl`` command with exit ``code`` once its outcome is decided.

    The exit handlers run (``atexit``: multiprocessing's, the finalizers of temporary files)
    and the standard streams are flushed, then the process exits at once: the interpreter's
    teardown, which frees every module and object one by one (30-100 ms after a simulation,
    about 30 ms after ``hgdl check``), is skipped.  With another thread still running, the
    ordinary exit is left to wait for it (this returns).
    """
    import atexit
    import contextlib
    import threading

    if threading.active_count() > 1:
        return
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        if stream is not None and not stream.closed:
            with contextlib.suppress(OSError, ValueError):  # the outcome is decided
                stream.flush()
    os._exit(code)


def _interrupted(signum: int, frame: object) -> None:
    os.write(2, b"hgdl: interrupted\n")
    os._exit(130)


if is_command_line() and _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    _signal.signal(_signal.SIGINT, _interrupted)
