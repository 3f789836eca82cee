"""hgdl: learning intelligent machines as hierarchical stochastic automata (Lima 1994)."""

from __future__ import annotations

__version__ = "0.1.0"

from hgdl.environment.protocol import Batch, Run, batched
from hgdl.errors import HgdlError

__all__ = [
    # implementation protocol
    "Batch",
    "Run",
    "batched",
    # errors
    "HgdlError",
    "__version__",
]
