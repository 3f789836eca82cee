"""The ``hgdl`` command line: a thin layer over the public API, one module per subcommand.

Each subcommand module ``hgdl.cli.<name>`` defines ``add_arguments(parser)`` and
``run(args) -> int``; it is imported only when that subcommand runs, so ``hgdl check`` never pays
for python-control, CasADi or matplotlib.  Exit codes: see :mod:`hgdl.errors`.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import os
import sys
from collections.abc import Iterator, Sequence
from typing import Any

from hgdl.errors import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, HgdlError, HgdlWarning

#: subcommand -> one-line help
SUBCOMMANDS: dict[str, str] = {
    "check": "validate machine descriptions and print a summary",
    "simulate": "run a machine against its environment over many sample functions",
    "analyze": "optimal tasks and algorithms, entropies, Monte Carlo reliabilities",
    "bounds": "convergence bounds of chapter 6 (n_min, lower bound of E[p_best(n)])",
    "compare": "simulate several machine designs with the same seeds, side by side",
    "graph": "draw a machine: command, grammar, events, algorithms",
    "export": "the machine as a PRISM model, a BehaviorTree.CPP tree or a py_trees script",
    "verify": "check the exported machine with the Storm model checker (stormpy)",
    "lsp": "language server for editors (LSP over stdio; needs the 'lsp' extra)",
    "sweep": "simulate a grid of design settings x scenarios x seeds (local or dask)",
    "plot": "redraw the figures of saved simulation results (hgdl simulate --out)",
}


def _columns() -> int:
    """``shutil.get_terminal_size().columns`` without importing shutil (with bz2, lzma and zlib:
    about 0.7 % of a small simulation's instructions): ``$COLUMNS``, else the width of the
    terminal on stdout, else 80."""
    try:
        columns = int(os.environ["COLUMNS"])
    except (KeyError, ValueError):
        columns = 0
    if columns <= 0:
        try:
            columns = os.get_terminal_size(sys.__stdout__.fileno()).columns  # type: ignore[union-attr]
        except (AttributeError, ValueError, OSError):
            columns = 0
    return columns or 80


class _Formatter(argparse.HelpFormatter):
    """argparse's help formatter, as wide as argparse makes it (the terminal's width less 2);
    argparse builds one for every argument added, to check its metavar."""

    def __init__(self, prog: str, indent_increment: int = 2, max_help_position: int = 24,
                 width: int | None = None) -> None:
        super().__init__(prog, indent_increment, max_help_position,
                         _columns() - 2 if width is None else width)


class _Parser(argparse.ArgumentParser):
    """argparse that exits 2 with one clear line (no usage dump) on bad options."""

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(**kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _available() -> dict[str, str]:
    out = {}
    for name, text in SUBCOMMANDS.items():
        if importlib.util.find_spec(f"hgdl.cli.{name}") is not None:
            out[name] = text
    return out


def build_parser(only: str | None = None, alone: bool = False) -> argparse.ArgumentParser:
    """The argument parser; with ``only``, import just that subcommand's module, and with
    ``alone`` too, leave the other subcommands out (for a command line that names ``only``
    first: no help or error of it lists them; an ``argparse.ArgumentParser`` a subcommand
    costs about a millisecond of start-up)."""
    parser = _Parser(
        prog="hgdl",
        description="Learning intelligent machines as hierarchical "
        "stochastic automata (Lima 1994).",
    )
    from hgdl import __version__

    parser.add_argument("--version", action="version", version=f"hgdl {__version__}")
    sub = parser.add_subparsers(dest="subcommand", metavar="COMMAND", parser_class=_Parser)
    if alone and only is not None and importlib.util.find_spec(f"hgdl.cli.{only}") is not None:
        commands = {only: SUBCOMMANDS[only]}
    else:
        commands = _available()
    for name, text in commands.items():
        p = sub.add_parser(name, help=text, description=text)
        if only is None or only == name:
            importlib.import_module(f"hgdl.cli.{name}").add_arguments(p)
    return parser


class _Interrupt:
    """Ctrl-C while a command runs: the first raises KeyboardInterrupt (the command reports what
    it can and exits 130); later ones, and any once the exit code is decided, change nothing
    (the command is already on its way out).

    A KeyboardInterrupt raised where Python cannot let it propagate (a weakref callback or a
    finalizer, reported as "Exception ignored in ...") is delivered again instead of being lost:
    :meth:`unraisable` raises SIGINT once more (:func:`_signal_later`), so that the handler runs
    at the next Python code outside the hook; where that is impossible (no ctypes, or no
    ``CDLL(None)`` as on Windows) the command is not stopped there: it runs to its end, then
    exits 130.
    """

    arrived = False
    decided = False
    previous_hook: Any = None

    @classmethod
    def handler(cls, signum: int, frame: object) -> None:
        if cls.arrived or cls.decided:
            return
        cls.arrived = True
        raise KeyboardInterrupt

    @classmethod
    def unraisable(cls, info: Any) -> None:
        if isinstance(info.exc_value, KeyboardInterrupt) and cls.arrived and not cls.decided:
            again = _signal_later()
            if again is not None:  # not delivered: raised again where it can propagate
                cls.arrived = False
                del again  # SIGINT raised now; this frame checks for signals no more
            return
        cls.previous_hook(info)


def _signal_later() -> object | None:
    """An object whose finalizer raises SIGINT without running the signal's handler (C's
    ``raise`` through ctypes); None where ctypes is missing.

    The handler must not run inside :meth:`_Interrupt.unraisable`: a KeyboardInterrupt raised
    there cannot propagate either (CPython reports it as "Exception ignored in
    sys.unraisablehook" with a traceback, and it is lost again).  Every way Python itself has of
    raising a signal (``signal.raise_signal``, ``os.kill``, ``signal.pthread_kill``) runs the
    handlers before it returns, and any call from the hook's own code is followed by a check
    for pending signals in the hook's frame.  Dropping the last reference to this object
    (``del``, which makes no such check) runs its finalizer, which is C code calling C code:
    the signal is only marked pending, and its handler runs at the next check, in the code the
    hook returns to (or in a later hook, when that is a finalizer again).
    """
    import _signal

    try:
        import ctypes
        import functools

        deliver = functools.partial(getattr(ctypes.CDLL(None), "raise"), _signal.SIGINT)
    except (ImportError, OSError, AttributeError, TypeError):  # (TypeError: no CDLL(None))
        return None
    finalized = type("_SignalLater", (), {"__slots__": (), "__del__": staticmethod(deliver)})
    return finalized()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hgdl`` console script.

    Whatever happens, one line on stderr and a documented exit code: a closed or full standard
    output is exit 2 (the output cannot be written), Ctrl-C at any moment is 130 - also when the
    KeyboardInterrupt it raised was turned into another error by the code it landed in.

    The built-in ``_signal`` is used, as by :mod:`hgdl._startup`: ``signal`` makes enums of
    the signals and handlers at its import (about 1 ms), which no command needs.
    """
    import _signal as signal

    from hgdl._startup import end_command, forget_unhandled_interrupt, is_command_line

    command_line = is_command_line()
    before = signal.getsignal(signal.SIGINT)
    _Interrupt.arrived = _Interrupt.decided = False
    _Interrupt.previous_hook = sys.unraisablehook
    try:
        try:
            if before != signal.SIG_IGN:  # from here on: KeyboardInterrupt
                sys.unraisablehook = _Interrupt.unraisable
                signal.signal(signal.SIGINT, _Interrupt.handler)
            code = _guarded(argv)
        finally:
            _Interrupt.decided = True
    except KeyboardInterrupt:  # landed while _guarded was reporting another outcome
        _say("hgdl: interrupted")
        code = EXIT_INTERRUPTED
    if _Interrupt.arrived and code != EXIT_INTERRUPTED:  # swallowed or converted on its way
        _say("hgdl: interrupted")
        code = EXIT_INTERRUPTED
    # the exit code is decided: Ctrl-C during the interpreter's shutdown changes nothing
    signal.signal(signal.SIGINT, signal.SIG_IGN if command_line else before)
    sys.unraisablehook = _Interrupt.previous_hook
    if command_line:
        forget_unhandled_interrupt()
        end_command(code)
    return code


def _guarded(argv: Sequence[str] | None) -> int:
    """:func:`_main` with every way out turned into one line and an exit code."""
    try:
        code = _main(argv)
        if sys.stdout is not None and not sys.stdout.closed:  # `hgdl lsp` closes it on exit
            sys.stdout.flush()
        return code
    except KeyboardInterrupt:
        _say("hgdl: interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `hgdl simulate ... | head`: the reader left, nothing to report
        _silence_stdout()
        return EXIT_OK
    except OSError as exc:  # standard output full or failing (`hgdl check f > /dev/full`)
        if _interrupted(exc):
            _say("hgdl: interrupted")
            return EXIT_INTERRUPTED
        _silence_stdout()
        _say(f"hgdl: cannot write to standard output ({exc.strerror or exc})")
        return EXIT_USAGE
    except Exception as exc:  # an import that Ctrl-C broke (C extensions turn it into others)
        if not (_interrupted(exc) or _Interrupt.arrived):
            raise
        _say("hgdl: interrupted")
        return EXIT_INTERRUPTED


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` was caused by a KeyboardInterrupt (anywhere in its chain)."""
    seen: set[int] = set()
    cur: BaseException | None = exc
    while cur is not None and id(cur) not in seen:
        if isinstance(cur, KeyboardInterrupt):
            return True
        seen.add(id(cur))
        cur = cur.__cause__ or cur.__context__
    return False


def _say(line: str) -> None:
    if sys.stderr is not None:
        with contextlib.suppress(OSError):
            print(line, file=sys.stderr)


def _silence_stdout() -> None:
    """Point standard output at /dev/null, so the interpreter's last flush cannot fail."""
    import io

    try:  # only the process's own standard output (not a capture, e.g. under pytest)
        if sys.stdout is None or sys.stdout.fileno() != 1:
            return
    except (OSError, ValueError, io.UnsupportedOperation):
        return
    with contextlib.suppress(OSError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), 1)


def _escape_what_the_locale_cannot_encode() -> None:
    """Installed under every locale, it acts only where the locale cannot encode a character
    (``LC_ALL=C`` with ``PYTHONUTF8=0``: ASCII): a description's non-ASCII text is printed as
    ``\\xfc`` escapes (as standard error did), and a file name's undecodable bytes as those
    bytes, on standard output (instead of failing with UnicodeEncodeError) and standard error.
    Under a UTF-8 locale every character encodes and the handler is never called."""
    import codecs

    codecs.register_error("hgdl.escape", _escape)
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            with contextlib.suppress(ValueError, OSError):
                reconfigure(errors="hgdl.escape")


@contextlib.contextmanager
def _hgdl_warnings_on_one_line() -> Iterator[None]:
    """hgdl's own warnings (:class:`~hgdl.errors.HgdlWarning`: ``hgdl: cannot compile ...``)
    printed as their one line, without the ``FILE:LINE: RuntimeWarning:`` prefix and source
    line of hgdl's code that says it; on leaving, one line per reason that left further compiled
    parts on their slower paths (:func:`hgdl.native.others`), and the previous
    ``warnings.formatwarning`` back (a program calling :func:`main` more than once gets no pile
    of wrappers)."""
    import warnings

    shown = warnings.formatwarning

    def formatwarning(message: Warning | str, category: type[Warning], filename: str,
                      lineno: int, line: str | None = None) -> str:
        if issubclass(category, HgdlWarning):
            return f"{message}\n"
        return shown(message, category, filename, lineno, line)

    warnings.formatwarning = formatwarning
    try:
        yield
    finally:
        native = sys.modules.get("hgdl.native")  # not imported: nothing was compiled
        if native is not None:  # the further parts a reason already said left slower
            native.warn_others()
        warnings.formatwarning = shown


class _Dropping:
    """Standard error that drops what it cannot write (``2>/dev/full``, a closed pipe): a
    diagnostic is lost, the command's work and exit code stand (a failing ``hgdl: wrote FILE``
    made ``simulate --out`` exit 2 blaming standard output)."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return int(self._stream.write(text))
        except OSError:
            return len(text)

    def flush(self) -> None:
        with contextlib.suppress(OSError):
            self._stream.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@contextlib.contextmanager
def _stderr_dropping_what_it_cannot_write() -> Iterator[None]:
    """``sys.stderr`` as :class:`_Dropping` while the command runs, the stream itself back
    after."""
    stream = sys.stderr
    sys.stderr = _Dropping(stream)  # type: ignore[assignment]
    try:
        yield
    finally:
        if isinstance(sys.stderr, _Dropping):
            sys.stderr = stream


def _escape(error: UnicodeError) -> tuple[bytes, int]:
    """The ``hgdl.escape`` encoding error handler: ``surrogateescape`` for a file name's bytes
    (lone surrogates U+DC80 - U+DCFF), ``backslashreplace`` for any other character."""
    if not isinstance(error, UnicodeEncodeError):
        raise error
    out = bytearray()
    for char in error.object[error.start:error.end]:
        code = ord(char)
        if 0xDC80 <= code <= 0xDCFF:
            out.append(code - 0xDC00)
        else:
            out += char.encode("ascii", "backslashreplace")
    return bytes(out), error.end


def _stderr_to_devnull_if_closed() -> None:
    """Started with standard error closed (``2>&-``): point it at /dev/null, so that messages are
    dropped (the exit code still tells), ``print(..., file=sys.stderr)`` does not fall back to
    standard output, and no file hgdl opens later becomes descriptor 2 for C code to write to."""
    if sys.stderr is not None:
        return
    try:
        os.fstat(2)
    except OSError:
        with contextlib.suppress(OSError):
            fd = os.open(os.devnull, os.O_WRONLY)  # the lowest free descriptor: maybe 2 itself
            if fd != 2:
                os.dup2(fd, 2)  # inheritable, as dup2 makes it
                os.close(fd)
            else:  # opened non-inheritable (PEP 446): children would start with it closed
                os.set_inheritable(2, True)
    with contextlib.suppress(OSError):  # descriptor 2 itself, no other one (that could be 0 or 1)
        sys.stderr = open(2, "w", encoding="utf-8", closefd=False)  # noqa: SIM115 - for the process


def _main(argv: Sequence[str] | None) -> int:
    _stderr_to_devnull_if_closed()
    args_list = list(sys.argv[1:] if argv is None else argv)
    if sys.stdout is None:  # started with standard output closed (`hgdl check f >&-`)
        _say("hgdl: standard output is closed")
        return EXIT_USAGE
    _escape_what_the_locale_cannot_encode()
    with _stderr_dropping_what_it_cannot_write(), _hgdl_warnings_on_one_line():
        return _command(args_list)


def _command(args_list: list[str]) -> int:
    """The subcommand of ``args_list`` parsed and run; an HgdlError is its one line."""
    chosen = next((a for a in args_list if not a.startswith("-")), None)
    try:
        # the subcommand first (`hgdl check f`): its parser alone; else every one, for help
        # and messages that list them (`hgdl -h check`, `hgdl --bogus check`)
        parser = build_parser(chosen if chosen in SUBCOMMANDS else None,
                              alone=bool(args_list) and args_list[0] == chosen)
        args = parser.parse_args(args_list)
        if not args.subcommand:
            parser.print_help(sys.stderr)
            return EXIT_USAGE
        module = importlib.import_module(f"hgdl.cli.{args.subcommand}")
        from hgdl._startup import resume_collector

        resume_collector()  # the start's objects frozen, the collector back for the work
        return int(module.run(args))
    except HgdlError as err:
        _say(f"hgdl: {err}")
        return err.exit_code
    except SystemExit as exc:  # argparse
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    except MemoryError:
        _say("hgdl: out of memory (use fewer runs or iterations)")
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
