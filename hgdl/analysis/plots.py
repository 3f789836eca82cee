"""Figures in the style of the thesis (matplotlib imported here only, Agg backend)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hgdl.files import save_figure_atomic

__all__ = ["pyplot", "plot_probability_bounds"]


def pyplot() -> Any:
    """matplotlib.pyplot on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_probability_bounds(
    curves: Sequence[tuple[str, np.ndarray]], title: str, path: str | Path
) -> None:
    """Draw lower bounds of E[p_best(n)] (6.9) like Figs 6.1-6.2 and save them atomically.

    Args:
        curves: (legend label, values for n = 1..N) pairs.
        title: the figure title (e.g. the reliabilities).
        path: the image file; the format follows its suffix (png, svg, pdf).
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    for label, values in curves:
        n = np.arange(1, len(values) + 1)
        ax.plot(n, values, linewidth=1.4, label=label)
    ax.set_xlabel("n")
    ax.set_ylabel("LB of E[p_best(n)]")
    ax.set_title(title)
    ax.set_xlim(0, max(len(v) for _, v in curves))
    ax.set_ylim(0.0, 1.0)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    if len(curves) > 1 or curves[0][0]:
        ax.legend(frameon=False, fontsize="small")
    fig.tight_layout()
    try:
        save_figure_atomic(fig, path)
    finally:
        plt.close(fig)
