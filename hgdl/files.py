"""Every file hgdl writes and every file it reads back (descriptions, results, state files).

**Writing** (:func:`atomic_path`): the data go to a temporary file in the target's folder, are
flushed to the disk (``fsync``), renamed over the target (``os.replace``) and the folder is
synced, so after a crash or power loss the target holds either its old or its new content,
never a truncated one.  The target is the *real* file: a symbolic link is followed (the link
stays a link).  A replaced file keeps its permission mode; a new one gets the mode ``open()``
would give it (0666 less the umask, applied by the kernel when the temporary file is created,
so the process-wide umask is never changed).  A character device (``/dev/null``, a terminal,
``/dev/full``) is written through directly, without a temporary file; a FIFO, socket, block
device or folder is refused.

**Reading** (:func:`read_bytes_bounded`, :func:`read_text_bounded`, :func:`read_json_bounded`):
only regular files, at most a given number of bytes, opened without blocking, so a FIFO,
``/dev/zero`` or ``/dev/urandom`` is a clear error instead of a hang or an unbounded read.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

from hgdl.errors import HgdlError, HgdlUsageError

if TYPE_CHECKING:  # pathlib is imported where a file is written: reading needs none of it
    from pathlib import Path


__all__ = [
    "NO_HOME",
    "NoCacheFolder",
    "cache_folder",
    "name_text",
    "text_name",
    "atomic_path",
    "write_text_atomic",
    "save_figure_atomic",
    "read_bytes_bounded",
    "read_text_bounded",
    "read_json_bounded",
    "MAX_RESULTS_BYTES",
    "MAX_STATE_BYTES",
]


#: Why there is no cache folder when neither ``$HGDL_CACHE_DIR`` nor a home directory is set.
NO_HOME = "no cache directory (no home directory); set HGDL_CACHE_DIR"


class NoCacheFolder(HgdlUsageError, OSError):
    """There is no cache folder (:data:`NO_HOME`).  An OSError, as every cache failure that a
    caller passes by (it then runs without the cache); and a usage error, so that one escaping
    is reported as itself, exit 2 (never as the failing standard output that the command line
    makes of other OSErrors)."""


def cache_folder() -> str:
    """The folder of hgdl's caches (compiled libraries, :mod:`hgdl.native`; parse tables,
    :mod:`hgdl.language.tables`), as a name: ``$HGDL_CACHE_DIR``, else ``~/.cache/hgdl``;
    :class:`NoCacheFolder` (an OSError) when neither is set (a user without a password entry
    and no ``HOME``)."""
    configured = os.environ.get("HGDL_CACHE_DIR")
    if configured:
        return configured
    home = os.path.expanduser("~")
    if home.startswith("~"):
        raise NoCacheFolder(NO_HOME)
    return os.path.join(home, ".cache", "hgdl")


def name_text(name: str) -> str:
    """A file name as the text that documents hold (the ``"file"`` of results, priors, bounds,
    check and sweep documents), the same under every locale: the name's own bytes
    (:func:`os.fsencode`) read as UTF-8, a byte that is not UTF-8 as U+FFFD.  (Python holds a
    name that the locale cannot decode, e.g. ``é`` under ``LC_ALL=C``, as lone surrogates,
    which are not text.)"""
    return os.fsencode(name).decode("utf-8", "replace")


def text_name(text: str) -> str:
    """The file name that :func:`name_text` gave ``text`` for, in this process's locale."""
    return os.fsdecode(text.encode("utf-8"))


#: The largest results file (``hgdl.results/1``) read back.
MAX_RESULTS_BYTES = 1 << 30
#: The largest learner state file read back.
MAX_STATE_BYTES = 256 << 20


def _cannot(path: str | Path, exc: OSError) -> HgdlUsageError:
    return HgdlUsageError(f"{path}: cannot write ({exc.strerror or exc})")


def _kind(mode: int) -> str | None:
    """What a non-regular file is, for messages (None for a regular file)."""
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISCHR(mode):
        return "a character device"
    return "not a regular file"


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as exc:  # some file systems cannot sync a folder; the data are synced
        if exc.errno not in (errno.EINVAL, errno.ENOTSUP, errno.EBADF):
            raise
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a path to write; on success its content replaces ``path`` atomically.

    The temporary name keeps ``path``'s suffix (so writers that choose a format from it work).
    For a character device the device itself is yielded (written through).

    Raises:
        HgdlUsageError: the folder does not exist or is not writable, the target is a folder,
            FIFO, socket or block device, or writing failed (e.g. a full file system).
    """
    from pathlib import Path

    given = str(path)
    if given == "":
        raise HgdlUsageError("cannot write to an empty path")
    target = Path(os.path.realpath(given))
    try:
        st: os.stat_result | None = os.stat(target)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise _cannot(given, exc) from exc
    if st is not None and not stat.S_ISREG(st.st_mode):
        if stat.S_ISCHR(st.st_mode):
            try:
                yield target
            except OSError as exc:
                raise _cannot(given, exc) from exc
            return
        raise HgdlUsageError(f"{given}: cannot write: it is {_kind(st.st_mode)}")
    folder = target.parent
    # (os.urandom, not secrets.token_hex: the same bytes without importing hashlib, hmac,
    # random and OpenSSL's library)
    tmp = folder / f".{target.name}.{os.urandom(4).hex()}.tmp{target.suffix}"
    try:
        # created with 0666: the kernel applies the umask, giving the mode open() would give
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    except OSError as exc:
        raise _cannot(given, exc) from exc
    try:
        yield tmp
        if st is not None:
            os.chmod(tmp, stat.S_IMODE(st.st_mode))
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, target)
        _fsync_folder(folder)
    except OSError as exc:
        raise _cannot(given, exc) from exc
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_path`).  A file name
    that is not valid in the locale's encoding and is quoted in ``text`` (Python holds its bytes
    as lone surrogates) is written back as those very bytes."""
    data = text.encode("utf-8", "surrogateescape")
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
        f.flush()


def save_figure_atomic(
    figure: Any, path: str | Path, image_format: str | None = None, **kwargs: Any
) -> None:
    """``figure.savefig`` to ``path`` atomically; the format is ``image_format`` or the suffix."""
    from pathlib import Path

    save: Callable[..., Any] = figure.savefig
    fmt = image_format or Path(path).suffix.lstrip(".").lower() or None
    with atomic_path(path) as tmp:
        save(tmp, format=fmt, **kwargs)


# ------------------------------------------------------------------ reading
def read_bytes_bounded(path: str | Path, limit: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    Raises:
        HgdlUsageError: missing, a folder, a FIFO, a device or a socket, larger than ``limit``,
            or unreadable.
    """
    name = str(path)
    try:
        fd = os.open(name, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise HgdlUsageError(f"{name}: no such file") from None
    except IsADirectoryError:
        raise HgdlUsageError(f"{name}: is a directory, not a {what}") from None
    except OSError as exc:
        raise HgdlUsageError(f"{name}: cannot read: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        kind = _kind(st.st_mode)
        if kind is not None:
            raise HgdlUsageError(f"{name}: is {kind}, not a {what}")
        if st.st_size > limit:
            raise HgdlUsageError(
                f"{name}: file too large ({st.st_size} bytes; the limit for a {what} is {limit})"
            )
        chunks = []
        left = limit + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
    except OSError as exc:
        raise HgdlUsageError(f"{name}: cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > limit:
        raise HgdlUsageError(f"{name}: file too large (the limit for a {what} is {limit} bytes)")
    return data


def decode_text(data: bytes, name: str, what: str, error: type[HgdlError] = HgdlUsageError) -> str:
    """UTF-8 text of ``data`` (a leading BOM dropped); NUL bytes or bad UTF-8 raise ``error``."""
    if b"\x00" in data:
        raise error(f"{name}: binary file (contains NUL bytes), not a {what}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise error(f"{name}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x} at "
                    f"offset {exc.start}), not a {what}") from None
    return text.removeprefix("\ufeff")


def read_text_bounded(path: str | Path, limit: int, what: str = "file") -> str:
    """UTF-8 text of a regular file of at most ``limit`` bytes; every failure a usage error."""
    return decode_text(read_bytes_bounded(path, limit, what), str(path), what)


def read_json_bounded(
    path: str | Path, limit: int, what: str, error: type[HgdlError] = HgdlError
) -> Any:
    """The JSON value of a regular file of at most ``limit`` bytes.

    A file that cannot be read raises :class:`HgdlUsageError` (exit 2); one whose content is not
    UTF-8 JSON (binary, truncated, corrupt) raises ``error`` (default exit 1: the file is at
    fault), located ``FILE:LINE:COL`` where the parser stopped.
    """
    import json

    name = str(path)
    text = decode_text(read_bytes_bounded(path, limit, what), name, what, error)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(
            f"{name}:{exc.lineno}:{exc.colno}: not a {what}: corrupt or truncated JSON ({exc.msg})"
        ) from None
    except RecursionError:
        raise error(f"{name}: not a {what}: JSON nested too deeply") from None


def write_set_atomic(folder: str | Path, texts: dict[str, str]) -> list[Path]:
    """Write several files into ``folder`` as one set: all are written (and synced) into a
    temporary folder inside it first, then renamed into place, so a failing write (a full file
    system) leaves the previous set untouched.  Returns the written paths."""
    from pathlib import Path

    target = Path(os.path.realpath(str(folder)))
    try:
        target.mkdir(parents=True, exist_ok=True)
        staging = target / f".hgdl-set.{os.urandom(4).hex()}"
        staging.mkdir()
    except OSError as exc:
        raise _cannot(folder, exc) from exc
    written = []
    try:
        for name, text in texts.items():
            final = target / name
            if final.exists() and not final.is_file():
                raise HgdlUsageError(f"{final}: cannot write: it is not a regular file")
            path = staging / name
            with open(path, "wb") as f:
                f.write(text.encode("utf-8"))
                f.flush()
                os.fsync(f.fileno())
            if final.exists():
                os.chmod(path, stat.S_IMODE(final.stat().st_mode))
        for name in texts:
            os.replace(staging / name, target / name)
            written.append(target / name)
        _fsync_folder(target)
    except OSError as exc:
        raise _cannot(Path(folder) / name, exc) from exc
    finally:
        for leftover in staging.glob("*"):
            with contextlib.suppress(OSError):
                leftover.unlink()
        with contextlib.suppress(OSError):
            staging.rmdir()
    return [Path(folder) / p.name for p in written]
