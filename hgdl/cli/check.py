"""``hgdl check FILE...``: validate machine descriptions and print a summary of each.

Exit codes: 0 when every file is valid; 1 when any is invalid (every problem printed on stderr
as ``FILE:LINE:COL: error: MESSAGE`` with the source line and a caret); 2 when a file cannot be
read (missing, a directory, too large, binary, not UTF-8).  ``--json`` prints one
``hgdl.check/1`` object per file and line on stdout.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from typing import Any

from hgdl.errors import (
    EXIT_INVALID,
    EXIT_OK,
    EXIT_USAGE,
    Diagnostic,
    HgdlError,
    HgdlUsageError,
    Span,
)
from hgdl.errors import render as render_diagnostic

SCHEMA = "hgdl.check/1"
#: Seconds importing a description's Python code may take in ``hgdl check`` (``--timeout``).
DEFAULT_TIMEOUT = 30.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hgdl check``."""
    parser.add_argument("files", nargs="+", metavar="FILE", help="machine descriptions (.hgd)")
    parser.add_argument("--json", action="store_true",
                        help=f"print one {SCHEMA} JSON object per file on stdout")
    parser.add_argument(
        "--timeout", type=float, default=DEFAULT_TIMEOUT, metavar="SECONDS",
        help="time limit for importing a description's implementations and world model, "
        f"which runs in a child process (default {DEFAULT_TIMEOUT:g}; 0: no limit)",
    )


def _report(file: str, valid: bool, diagnostics: list[Diagnostic],
            machine: dict[str, Any] | None) -> str:
    import json  # here: only --json prints JSON

    from hgdl.files import name_text

    out: dict[str, Any] = {
        "schema": SCHEMA,
        "file": name_text(file),
        "valid": valid,
        "diagnostics": [d.to_json() for d in diagnostics],
    }
    if machine is not None:
        out["machine"] = machine
    return json.dumps(out)


def check_one(file: str, as_json: bool, timeout: float | None = DEFAULT_TIMEOUT) -> int:
    """Check one file, print its summary or problems, and return its exit code.

    A description that names Python code (an ``implementation`` or a ``world``) is checked in a
    forked child process (:func:`_isolated`) as soon as some of that code must be imported
    (its signatures not read from the source: :mod:`hgdl.model.bind_static`): importing may
    print, sleep or end its process, and none of it may corrupt the report, hang or kill
    ``hgdl check``.
    """
    from hgdl.model.source import read_source

    try:
        text = read_source(file)
    except HgdlUsageError as err:
        print(f"hgdl check: {err}", file=sys.stderr)
        if as_json:
            print(_report(file, False, [Diagnostic(err.message)], None))
        return EXIT_USAGE
    if _names_python_code(text) and hasattr(os, "fork"):
        from hgdl.model.bind_static import ImportNeeded

        try:  # here, when every path is read from its source (nothing to isolate)
            code, out, err_text = _check_text(file, text, as_json, imports=False)
        except ImportNeeded:
            code, out, err_text = _isolated(file, text, as_json, timeout)
    else:
        code, out, err_text = _check_text(file, text, as_json)
    if err_text:
        print(err_text, file=sys.stderr)
    if out:
        print(out)
    return code


def _names_python_code(text: str) -> bool:
    """Whether the description may import Python code (a cheap, conservative test)."""
    return re.search(r"\b(implementation|world)\b", text) is not None


def _check_text(file: str, text: str, as_json: bool, imports: bool = True
                ) -> tuple[int, str, str]:
    """(exit code, stdout text, stderr text) of checking ``text``; without ``imports``,
    :class:`~hgdl.model.bind_static.ImportNeeded` where a path must be imported."""
    from hgdl.model.bind import bind_text
    from hgdl.model.summary import format_summary, machine_to_dict

    err: list[str] = []
    try:
        machine = bind_text(text, file, read_sources=True, imports=imports)
    except HgdlError as exc:
        err.extend(render_diagnostic(d, text) for d in exc.diagnostics)
        n = sum(d.severity == "error" for d in exc.diagnostics)
        err.append(f"{file}: {n} error{'s' if n != 1 else ''}")
        out = _report(file, False, list(exc.diagnostics), None) if as_json else ""
        return exc.exit_code, out, "\n".join(err)
    except RecursionError:  # pragma: no cover - guarded by the parser's depth limit
        return EXIT_INVALID, "", f"{file}: error: description nested too deeply"
    err.extend(render_diagnostic(d, text) for d in machine.warnings)
    if as_json:
        out = _report(file, True, list(machine.warnings), machine_to_dict(machine))
    else:
        out = format_summary(machine)
    return EXIT_OK, out, "\n".join(err)


def _isolated(
    file: str, text: str, as_json: bool, timeout: float | None
) -> tuple[int, str, str]:
    """:func:`_check_text` in a forked child whose standard output goes to stderr; its result
    comes back through a pipe.  A child that dies or overruns ``timeout`` is one error."""
    import json as json_module
    import select
    import signal
    import time

    read_end, write_end = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the child: whatever the imported code prints goes to stderr
        status = 0
        try:
            os.close(read_end)
            os.dup2(2, 1)
            sys.stdout = sys.stderr
            result = _check_text(file, text, as_json)
            data = json_module.dumps(result).encode("utf-8")
            view = memoryview(data)
            while view:
                view = view[os.write(write_end, view):]
        except BaseException:  # noqa: BLE001 - the parent reports a child that sent nothing
            status = 1
        finally:
            os._exit(status)
    os.close(write_end)
    chunks: list[bytes] = []
    deadline = None if timeout is None else time.monotonic() + timeout
    try:
        while True:
            wait = None if deadline is None else max(0.0, deadline - time.monotonic())
            ready, _, _ = select.select([read_end], [], [], wait)
            if not ready:
                os.kill(pid, signal.SIGKILL)
                return _failure(file, as_json, f"importing its Python code did not finish within "
                                f"{timeout:g} s (hgdl check --timeout)")
            chunk = os.read(read_end, 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
    except BaseException:
        os.kill(pid, signal.SIGKILL)
        raise
    finally:
        os.close(read_end)
        _, status = os.waitpid(pid, 0)
    if not chunks:
        if os.WIFSIGNALED(status):
            how = f"was killed by signal {signal.Signals(os.WTERMSIG(status)).name}"
        else:
            how = f"ended the process (exit code {os.waitstatus_to_exitcode(status)})"
        return _failure(file, as_json, f"importing its Python code {how}")
    code, out, err = json_module.loads(b"".join(chunks).decode("utf-8"))
    return int(code), str(out), str(err)


def _failure(file: str, as_json: bool, why: str) -> tuple[int, str, str]:
    diagnostic = Diagnostic(why, Span(file, 1, 1))
    out = _report(file, False, [diagnostic], None) if as_json else ""
    return EXIT_INVALID, out, f"{file}:1:1: error: {why}"


def run(args: argparse.Namespace) -> int:
    """Check every file; the exit code is the worst one (2 over 1 over 0)."""
    code = EXIT_OK
    if args.timeout < 0 or args.timeout != args.timeout:
        raise HgdlUsageError(f"--timeout must be >= 0 seconds, got {args.timeout}")
    limit = None if args.timeout == 0 or args.timeout == float("inf") else args.timeout
    try:
        for file in args.files:
            code = max(code, check_one(file, args.json, limit))
            sys.stdout.flush()
    except BrokenPipeError:  # the reader went away (``hgdl check --json f | head``)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return code
