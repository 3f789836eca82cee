"""Plain-text tables for the analysis commands."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["table"]


def table(
    rows: Sequence[Sequence[str]], left: int = 3, indent: str = "  ", align: str | None = None
) -> str:
    """Aligned columns: a header row, a rule, then the rows.

    Args:
        rows: the header first; every row has the same number of cells.
        left: how many leading columns are left-aligned (the rest are right-aligned).
        indent: prefix of every line.
        align: one letter per column, ``l`` or ``r``; overrides ``left``.

    Returns:
        The lines joined with newlines (no trailing newline).
    """
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    align = align or "l" * left + "r" * (len(widths) - left)
    lines = []
    for k, r in enumerate(rows):
        cells = [
            c.ljust(w) if align[i] == "l" else c.rjust(w)
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        ]
        lines.append((indent + "  ".join(cells)).rstrip())
        if k == 0:
            lines.append(indent + "  ".join("-" * w for w in widths))
    return "\n".join(lines)
