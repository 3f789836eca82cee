"""One error root for hgdl, split by pipeline stage, and the rendering of diagnostics.

Every error hgdl raises for bad input is an :class:`HgdlError`.  An error that concerns a file
carries a :class:`Span`; ``str(error)`` is ``file:line:col: message`` (gcc style) and
:func:`render` adds the source line with a caret under the column.  Rendering is separate from
raising, as in Lark's ``get_context``.

Exit codes used by the command line (documented in ``docs/cli.md``):

* ``0`` success;
* ``1`` the machine description, one of its implementations or a state file is at fault;
* ``2`` usage errors and paths that cannot be read or written;
* ``130`` interrupted (Ctrl-C).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import field

from hgdl.records import frozen, ordered, record

EXIT_OK = 0
EXIT_INVALID = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


@ordered
class Span:
    """A place in a source file: 1-based line and column of the start (and optionally the end)."""

    file: str
    line: int
    column: int
    end_line: int | None = None
    end_column: int | None = None

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


@frozen
class Diagnostic:
    """One problem found in a file.  ``severity`` is ``"error"`` or ``"warning"``."""

    message: str
    span: Span | None = None
    severity: str = "error"

    def __str__(self) -> str:
        where = f"{self.span}: " if self.span is not None else ""
        return f"{where}{self.severity}: {self.message}"

    def to_json(self) -> dict[str, object]:
        """The ``hgdl.check/1`` diagnostic object."""
        return {
            "severity": self.severity,
            "line": self.span.line if self.span else 1,
            "column": self.span.column if self.span else 1,
            "message": self.message,
        }


class HgdlError(Exception):
    """Root of every error hgdl raises for bad input.

    Carries zero or more :class:`Diagnostic` objects; ``str(err)`` lists them gcc-style.
    """

    exit_code: int = EXIT_INVALID

    def __init__(
        self,
        message: str | None = None,
        span: Span | None = None,
        diagnostics: Sequence[Diagnostic] | None = None,
    ) -> None:
        diags: list[Diagnostic] = list(diagnostics or ())
        if message is not None:
            diags.insert(0, Diagnostic(message, span))
        self.diagnostics: tuple[Diagnostic, ...] = tuple(diags)
        super().__init__(str(self))

    @property
    def message(self) -> str:
        return self.diagnostics[0].message if self.diagnostics else ""

    @property
    def span(self) -> Span | None:
        return self.diagnostics[0].span if self.diagnostics else None

    def __str__(self) -> str:
        return "\n".join(
            (f"{d.span}: {d.message}" if d.span else d.message) for d in self.diagnostics
        )


class HgdlSyntaxError(HgdlError):
    """The text is not a well-formed ``.hgd`` description (the parse stage)."""


class HgdlSemanticError(HgdlError):
    """The description is well formed but inconsistent (the analyze stage)."""


class HgdlRuntimeError(HgdlError):
    """A failure while a machine runs: a failing implementation, a misused learner, a bad state."""


class HgdlUsageError(HgdlError):
    """A wrong option or a path that cannot be read or written (exit code 2)."""

    exit_code = EXIT_USAGE


class HgdlWarning(RuntimeWarning):
    """A warning of hgdl's own that is one complete line (``hgdl: cannot compile ...; simulating
    with numpy``): the command line prints it as that line alone, without the ``FILE:LINE:
    RuntimeWarning:`` prefix and the source line of the code that issued it."""


@record
class SourceCache:
    """Source texts by file name, so diagnostics can be rendered with their line."""

    texts: dict[str, str] = field(default_factory=dict)

    def add(self, file: str, text: str) -> None:
        self.texts[file] = text

    def line(self, file: str, line: int) -> str | None:
        text = self.texts.get(file)
        if text is None:
            return None
        lines = text.splitlines()
        if 1 <= line <= len(lines):
            return lines[line - 1]
        return None


def render(diagnostic: Diagnostic, source: str | None = None) -> str:
    """Render a diagnostic as ``FILE:LINE:COL: severity: MESSAGE``, the source line and a caret.

    ``source`` is the whole text of the file the diagnostic points into (or ``None``).
    """
    head = str(diagnostic)
    span = diagnostic.span
    if span is None or source is None:
        return head
    lines = source.splitlines()
    if not 1 <= span.line <= len(lines):
        return head
    text = lines[span.line - 1].rstrip("\n").expandtabs(1)
    if len(text) > 200:  # keep enormous lines readable
        start = max(0, span.column - 80)
        text = text[start : start + 160]
        caret_col = span.column - start
    else:
        caret_col = span.column
    caret = " " * max(caret_col - 1, 0) + "^"
    return f"{head}\n    {text}\n    {caret}"


def render_all(diagnostics: Iterable[Diagnostic], sources: SourceCache | dict[str, str]) -> str:
    """Render many diagnostics, each against its own file's text."""
    texts = sources.texts if isinstance(sources, SourceCache) else sources
    out = []
    for d in diagnostics:
        out.append(render(d, texts.get(d.span.file) if d.span else None))
    return "\n".join(out)
