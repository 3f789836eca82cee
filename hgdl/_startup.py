"""Ctrl-C while the ``hgdl`` command is still starting (importing): exit 130 with one line.

Imported first by ``hgdl/__init__.py``.  Only when this process *is* the command line
(``hgdl ...``, ``python -m hgdl.cli.main ...`` or ``python -m hgdl ...``), SIGINT is answered by
"hgdl: interrupted" and exit code 130 until :func:`hgdl.cli.main.main` takes over (a program that
merely imports hgdl is never affected).  The built-in ``_signal`` module is used, not ``signal``:
importing ``signal`` imports ``enum``, long enough for a Ctrl-C to land in it.

When the command's work is done, :func:`end_command` ends the process without the interpreter's
teardown.

The command's start (its imports, the argument parser) runs with the cyclic garbage collector
paused (:func:`pause_collector`): what it allocates lives as long as the command, and the
collections that would traverse it again and again on the way (25 in ``hgdl simulate``, about
6 ms of CPU) find next to nothing to free (a few hundred objects of the modules' own cycles,
which are then kept); :func:`resume_collector` moves it out of the collector's reach
(``gc.freeze``) before the subcommand runs.

The command also runs numpy's BLAS on the calling thread (:func:`single_threaded_blas`): hgdl
spreads its own work over the cores (worker processes, groups of runs on threads), and the
matrices of its models are small, so OpenBLAS's thread pool only costs the command its start and
the spinning of its idle threads.
"""

from __future__ import annotations

import _signal
import gc
import os
import sys


def is_command_line() -> bool:
    """Whether this process was started as the ``hgdl`` command (not a program of the user's
    that happens to be named ``hgdl``: see :func:`_is_the_console_script`)."""
    argv = list(getattr(sys, "orig_argv", []))
    if "-m" in argv and argv[argv.index("-m") + 1 : argv.index("-m") + 2] in (
        ["hgdl.cli.main"],
        ["hgdl"],
    ):
        return True
    if not (sys.argv and os.path.basename(sys.argv[0]) == "hgdl"):
        return False
    if not _SCRIPT:
        _SCRIPT.append(_is_the_console_script(sys.argv[0]))
    return _SCRIPT[0]


_SCRIPT: list[bool] = []  # [whether sys.argv[0], named hgdl, is the console script]


def _is_the_console_script(path: str) -> bool:
    """Whether the script ``path`` is the ``hgdl`` command that pip (or another installer)
    writes, which imports :mod:`hgdl.cli.main`; a user's program named ``hgdl`` that does not
    is left as any program importing hgdl (its collector, BLAS and Ctrl-C untouched).  A name
    that is no readable file (``python -c`` with ``sys.argv[0]`` set) is taken for the command."""
    try:
        with open(path, "rb") as script:
            head = script.read(4096)
    except OSError:
        return True
    return b"hgdl.cli" in head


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


#: the environment variable OpenBLAS (the BLAS of numpy's pip wheels) reads its thread count
#: from first
BLAS_THREADS = "OPENBLAS_NUM_THREADS"
#: every variable OpenBLAS takes a thread count from (in this order): one given, none is set
BLAS_THREAD_VARIABLES = (BLAS_THREADS, "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def single_threaded_blas() -> None:
    """Have numpy's OpenBLAS run on the calling thread, unless a thread count was given (in
    any of :data:`BLAS_THREAD_VARIABLES`, non-empty).

    Only before numpy is imported (OpenBLAS reads the variable once, when numpy loads it). The
    variable stays in the environment: the command's worker processes (forked, they share the
    OpenBLAS already loaded) and every program a user's implementation starts inherit it.  A
    numpy built on another BLAS (MKL, Accelerate) is not affected.  OpenBLAS starts one thread per
    further core at numpy's import, and an idle one spins for a while before it sleeps: in the
    furnace's thesis scenario (``hgdl simulate examples/furnace.hgd --scenario thesis``, no
    product of matrices beyond a few dozen elements) it took about a sixth of the process's CPU
    samples (``perf record``) and a core that the command's own thread competes for on a busy
    machine.  Below OpenBLAS's own thresholds for splitting a product, one thread computes the
    same bits as several; above them the sums no longer depend on the number of cores.
    """
    if "numpy" not in sys.modules and not any(os.environ.get(name)
                                               for name in BLAS_THREAD_VARIABLES):
        os.environ[BLAS_THREADS] = "1"


_COLLECTOR = {"paused": False}  # whether pause_collector disabled the collector


def pause_collector() -> None:
    """Disable the cyclic garbage collector for the command's start (module docstring)."""
    if gc.isenabled():
        gc.disable()
        _COLLECTOR["paused"] = True


def resume_collector() -> None:
    """Freeze what the start left (``gc.freeze``: it lives as long as the command) and enable
    the collector again, if :func:`pause_collector` disabled it; else nothing."""
    if _COLLECTOR["paused"]:
        _COLLECTOR["paused"] = False
        gc.freeze()  # (first: enabled with a full youngest generation, it would collect it)
        gc.enable()


def _interrupted(signum: int, frame: object) -> None:
    os.write(2, b"hgdl: interrupted\n")
    os._exit(130)


if is_command_line():
    pause_collector()
    single_threaded_blas()
    if _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
        _signal.signal(_signal.SIGINT, _interrupted)
