"""Reading a machine description: the text of a ``.hgd`` file, or one precise usage error."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path

__all__ = ["MAX_FILE_BYTES", "read_source"]

#: Files larger than this many bytes are not read.
MAX_FILE_BYTES = 5_000_000


def read_source(path: str | Path) -> str:
    """The text of a ``.hgd`` file; every reason it cannot be read is an :class:`HgdlUsageError`.

    Rejected: a missing path, a directory, a FIFO or device, a file larger than
    :data:`MAX_FILE_BYTES`, binary data (NUL bytes) and text that is not UTF-8.
    """
    from hgdl.files import read_text_bounded

    return read_text_bounded(path, MAX_FILE_BYTES, "machine description")
