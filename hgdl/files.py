"""Atomic file writing (temp file in the same folder + os.replace): every file hgdl writes."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from hgdl.errors import HgdlUsageError

__all__ = ["atomic_path", "write_text_atomic", "save_figure_atomic"]


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` atomically.

    The temporary name keeps ``path``'s suffix (so writers that choose a format from it work).

    Raises:
        HgdlUsageError: the folder does not exist or is not writable.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix, dir=folder)
    except OSError as exc:
        raise HgdlUsageError(f"{path}: cannot write ({exc.strerror})") from exc
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except OSError as exc:
        raise HgdlUsageError(f"{path}: cannot write ({exc.strerror})") from exc
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def save_figure_atomic(
    figure: Any, path: str | Path, image_format: str | None = None, **kwargs: Any
) -> None:
    """``figure.savefig`` to ``path`` atomically; the format is ``image_format`` or the suffix."""
    save: Callable[..., Any] = figure.savefig
    fmt = image_format or Path(path).suffix.lstrip(".").lower() or None
    with atomic_path(path) as tmp:
        save(tmp, format=fmt, **kwargs)
