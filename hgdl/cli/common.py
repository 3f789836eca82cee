"""Helpers shared by the subcommands: loading a machine, checking output paths before work."""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING, TypeGuard

from hgdl.errors import HgdlError, HgdlUsageError, render_all

if TYPE_CHECKING:  # (pathlib is imported where an output is checked: not by every command)
    from pathlib import Path


def load_model(path: str):  # -> hgdl.model.MachineModel | None
    """Read and check ``path``: the frozen model, or None after printing every diagnostic with
    its line and caret - the one loader of every subcommand.

    The file is read once, for the analysis and for rendering.  Unreadable files raise
    :class:`HgdlUsageError` (exit 2).
    """
    from hgdl.model.bind import bind_text
    from hgdl.model.source import read_source

    text = read_source(path)
    try:
        return bind_text(text, filename=path)
    except HgdlError as err:
        if not err.diagnostics:
            raise
        print(render_all(err.diagnostics, {path: text}), file=sys.stderr)
        return None


def load_or_report(path: str, scenario: str | None = None):  # -> hgdl.Machine | None
    """:func:`load_model`, then the machine compiled for ``scenario`` (checked by name).

    The imports, the parse, the binding and the compilation run with the cyclic garbage
    collector paused (:mod:`hgdl.language.collector`), and what they leave is then moved out of
    its reach (``gc.freeze``): the modules, the model and the program live as long as the
    command, so a collection during the work after them (the simulation's) would only traverse
    them again.  Only the command itself freezes: a program that calls
    :func:`hgdl.cli.main.main` in its own process keeps its heap under the collector."""
    import gc

    from hgdl._startup import is_command_line
    from hgdl.language.collector import paused

    with paused():
        from hgdl.machine import Machine
        from hgdl.model.machine import resolve_scenario

        model = load_model(path)
        if model is None:
            return None
        resolve_scenario(model, scenario)
        machine = Machine(model, scenario)
        if is_command_line():  # (frozen before the collector resumes, which would first
            gc.freeze()  # traverse all of it: about 8 ms after the furnace's imports)
    return machine


def _named(path: str | None, what: str) -> TypeGuard[str]:
    """Whether an output ``path`` was given at all; an empty one is a usage error."""
    if path is None:
        return False
    if path == "":
        raise HgdlUsageError(f"{what}: empty path")
    return True


def _writable(path: str, what: str, *places: Path) -> None:
    """Raise a usage error unless every one of ``places`` (those of ``path``) is writable."""
    if not all(os.access(place, os.W_OK) for place in places):
        raise HgdlUsageError(f"{what} {path}: not writable")


def writable_file(path: str | None, what: str) -> None:
    """Raise a usage error unless ``path`` can be created or replaced (checked before any work)."""
    if not _named(path, what):
        return
    from pathlib import Path

    target = Path(os.path.realpath(path))
    if target.is_dir():
        raise HgdlUsageError(f"{what} {path}: is a directory")
    if target.exists() and not (target.is_file() or target.is_char_device()):
        raise HgdlUsageError(
            f"{what} {path}: not a regular file or character device (FIFOs, sockets and block "
            "devices are not written)"
        )
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise HgdlUsageError(f"{what} {path}: folder {folder} does not exist")
    _writable(path, what, folder, *([target] if target.exists() else []))


def writable_folder(path: str | None, what: str) -> None:
    """Create folder ``path`` if needed; raise a usage error if that is impossible."""
    if not _named(path, what):
        return
    from pathlib import Path

    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HgdlUsageError(f"{what} {path}: cannot create folder ({exc.strerror})") from exc
    _writable(path, what, folder)


def _whole(text: str, least: int, too_small: str) -> int:
    """argparse type: an integer >= ``least``; ``too_small`` words the refusal."""
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got '{text}'") from None
    if value < least:
        raise argparse.ArgumentTypeError(f"{too_small}, got {value}")
    return value


def positive(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _whole(text, 1, "must be at least 1")


def seed(text: str) -> int:
    """argparse type: a seed, a whole number >= 0."""
    return _whole(text, 0, "a seed is a whole number >= 0")


def seconds(text: str) -> float:
    """argparse type: a time limit, a positive finite number of seconds."""
    import argparse
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got '{text}'") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got '{text}'")
    return value


#: Image formats ``--plot`` and ``graph -o`` draw (by the file's suffix), all matplotlib's own.
IMAGE_FORMATS = ("png", "pdf", "svg", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")


def image_file(path: str | None, what: str, formats: tuple[str, ...] = IMAGE_FORMATS) -> None:
    """Raise a usage error unless ``path`` is writable and its suffix names a format we draw."""
    if path is None:
        return
    writable_file(path, what)
    from pathlib import Path

    suffix = Path(path).suffix.lstrip(".").lower()
    if not suffix:
        raise HgdlUsageError(
            f"{what} {path}: no suffix to choose the format from (one of {', '.join(formats)})"
        )
    if suffix not in formats:
        raise HgdlUsageError(
            f"{what} {path}: unknown format '.{suffix}' (known: {', '.join(formats)})"
        )


def _same(a: str, b: str) -> bool:
    try:
        if os.path.exists(a) and os.path.exists(b) and os.path.samefile(a, b):
            return True
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def outputs_over_inputs(inputs: list[str], outputs: list[tuple[str, str | None]]) -> None:
    """Refuse (usage error, before any work) an output that is one of the command's inputs.

    ``outputs`` pairs an option name with its path (None: not given).  The same file is found
    through symbolic and hard links (:func:`os.path.samefile`) and resolved paths; a folder output
    (``--csv DIR``) is refused when an input lies inside it under a name the command writes.
    """
    for option, out in outputs:
        if not out:
            continue
        for source in inputs:
            if _same(out, source):
                raise HgdlUsageError(
                    f"{option} {out}: is the input {source}; refusing to overwrite it"
                )


def csv_over_inputs(inputs: list[str], folder: str | None, names: tuple[str, ...]) -> None:
    """Refuse ``--csv DIR`` when a file it would replace is one of the inputs."""
    if not folder:
        return
    outputs_over_inputs(inputs, [("--csv", os.path.join(folder, n)) for n in names])


def simulate_or_report(machine, out: str | None, **options):  # -> Results
    """``machine.simulate(**options)`` as the command line runs it.

    Implementations, monitors and world models run in worker processes (``--jobs``, default
    every CPU when implementations run, else 1), even for ``--jobs 1``, so one that ends its
    process becomes an error naming it (:func:`~hgdl.runtime.workers.runs_foreign_code`: not for
    a world model of hgdl's own plants that only feeds command triggers).  A table-driven
    machine's groups run on threads of this process, by default up to every CPU with each group
    keeping 200 runs and enough of the C kernels' work per task run
    (:func:`~hgdl.runtime.workers.thread_jobs`).  When a worker fails, what the others
    completed is written to ``out`` (``"complete": false``) before the error is raised (exit 1).
    """
    from hgdl.runtime.workers import WorkerFailure, default_jobs, runs_foreign_code

    program = machine.program
    if options.get("jobs") is None:
        options["jobs"] = default_jobs(program)  # None: Machine.simulate's default
    foreign = runs_foreign_code(program)
    try:
        return machine.simulate(isolated=foreign, **options)
    except WorkerFailure as failure:
        if out and failure.results is not None and failure.results.iterations > 0:
            failure.results.to_json(out)
            r = failure.results
            print(f"hgdl: partial results ({r.runs} runs x {r.iterations} task runs) written to "
                  f"{out}", file=sys.stderr)
        raise
