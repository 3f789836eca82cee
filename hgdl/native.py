"""An on-disk cache of shared libraries hgdl compiles from C: one rule for every native part.

hgdl compiles C in two places: the plant models' CasADi functions (:mod:`hgdl.plants.codegen`)
and the table-driven lockstep kernel (:mod:`hgdl.runtime.kernel`).  Both build through
:func:`library`:

* Cache directory: ``$HGDL_CACHE_DIR``, else ``~/.cache/hgdl``.
* Key: SHA-256 of the C source, the compiler, its flags and any extra part the caller names
  (e.g. the CasADi version); the library is ``<name>-<key>.so``.  Any change to the source
  changes the key; old entries are simply never loaded again.
* Flags: :data:`FLAGS`, ``-O2`` and no ``-march=native`` (results must not depend on the
  machine's instruction set) nor ``-ffast-math``; a caller adds its own (the kernel adds
  ``-ffp-contract=off``: no fused multiply-add, every operation rounded as numpy rounds it).
* Concurrency: each build happens in its own temporary directory inside the cache directory and
  the finished library is moved into place with ``os.replace`` (atomic on POSIX), so concurrent
  processes never see a half-written file.  A build holds the entry's lock (:func:`building`,
  ``.<entry>.lock`` beside it): a second process (another command, a worker process) that
  needs the same entry waits for it and loads what it built, instead of compiling it again, or
  when that build failed falls back at once (:func:`once`); the wait is bounded
  (:data:`WAIT_LIMIT_SECONDS`, then it builds without the lock).
* Leftovers of a killed build (SIGKILL, a crash: the build folder ``.build-*``, a caller's
  temporary name :func:`temporary_name`, a lock file) are removed by the next build in that folder
  (:func:`clear_stale`), once no process holds them and they are older than
  :data:`STALE_SECONDS`.
* A stale or broken entry (one that fails to load, or a truncated file: :func:`intact`) is
  deleted and rebuilt.
* A source's own headers (``#include "name.h"``, next to it) are inlined by :func:`source`, so
  the key covers them and the build needs no include path.
* The compiler is ``$CC``, else ``gcc``.  When it is missing or the build fails, :func:`library`
  returns None and the caller takes its slower path (same results); :func:`warn_once` says so
  with one :class:`~hgdl.errors.HgdlWarning` (a ``RuntimeWarning``) per process and name, and a
  reason common to every library (no compiler, no cache directory or one that cannot be
  written) is said once per process; the further libraries it left unbuilt are named in one
  more line by :func:`warn_others` (at the end of a command or worker process).

Only the standard library and :func:`hgdl.files.cache_folder` are imported here, and not
:mod:`pathlib` (with ``urllib.parse`` and
``ipaddress``, about 5 ms of every start): a cached library is found and opened with
:mod:`os.path` names (strings); :func:`cache_dir`, :func:`entry` and a build make ``Path``
objects.
"""

from __future__ import annotations

import contextlib
import os
import re
import warnings
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING, Any, TypeVar

from hgdl.errors import HgdlWarning
from hgdl.files import NO_HOME, cache_folder

if TYPE_CHECKING:
    from pathlib import Path

__all__ = ["FLAGS", "NO_HOME", "STALE_SECONDS", "WAIT_LIMIT_SECONDS", "WAIT_NOTICE_SECONDS",
           "Lock", "cache_dir", "cached", "compiler", "key", "entry", "build", "building",
           "clear_stale", "intact", "library", "once", "others", "source", "temporary_name",
           "warn_once", "warn_others"]

#: Compiler flags (part of the cache key).
FLAGS: tuple[str, ...] = ("-O2", "-fPIC", "-shared")

_WARNED: set[str] = set()

Loaded = TypeVar("Loaded")


#: a local header's ``#include "name"`` line; found by its text (a literal first, which the
#: regular expression engine searches for quickly: about 25 times faster over the kernel's 60 kB
#: than anchoring it at ``^``), the line's start checked by :func:`source`
_LOCAL_INCLUDE = re.compile(r'#include "([^"/]+)"[ \t]*$', re.M)


def source(path: str | os.PathLike[str]) -> str:
    """The C source of ``path`` with its local headers (``#include "name"``, a file next to it)
    inlined, recursively: the complete text a library is built and keyed from."""
    name = os.fspath(path)
    with open(name, encoding="utf-8") as file:
        text = file.read()
    folder = os.path.dirname(name)

    def inlined(found: re.Match[str]) -> str:
        if found.start() and text[found.start() - 1] != "\n":  # not at a line's start
            return found.group(0)
        return source(os.path.join(folder, found.group(1)))

    return _LOCAL_INCLUDE.sub(inlined, text)


def cache_dir() -> Path:
    """The cache directory: ``$HGDL_CACHE_DIR``, else ``~/.cache/hgdl``;
    :class:`~hgdl.files.NoCacheFolder` (an OSError) when neither is set (a user without a
    password entry and no ``HOME``)."""
    from pathlib import Path

    return Path(cache_folder())


def compiler() -> str:
    """The C compiler command: ``$CC``, else ``gcc``."""
    return os.environ.get("CC") or "gcc"


def sha256(data: bytes = b"") -> Any:
    """A SHA-256 hash object of ``data`` by CPython's own SHA-256: the same digest as
    ``hashlib.sha256``'s without loading OpenSSL's library (about 3 ms; ``_sha256``, ``_sha2``
    from Python 3.12, else ``hashlib``)."""
    try:
        from _sha256 import sha256 as made
    except ImportError:
        try:
            from _sha2 import sha256 as made  # type: ignore[import-not-found, no-redef]
        except ImportError:
            from hashlib import sha256 as made  # type: ignore[assignment]
    return made(data)


def key(source: str, cc: str, flags: tuple[str, ...] = FLAGS, extra: Iterable[str] = ()) -> str:
    """The cache key of ``source`` built by ``cc`` with ``flags`` (and ``extra`` parts)."""
    digest = sha256()
    for part in (source, cc, " ".join(flags), *extra):
        digest.update(part.encode())
        digest.update(b"\0")
    return digest.hexdigest()[:20]


def entry(
    name: str, source: str, flags: tuple[str, ...] = FLAGS, extra: Iterable[str] = ()
) -> Path:
    """Where the library of ``name`` built from ``source`` is (or would be) cached."""
    return cache_dir() / f"{name}-{key(source, compiler(), flags, extra)}.so"


#: the prefix of a build's temporary folder in the cache folder
BUILD_PREFIX = ".build-"
#: the file a build holds locked (``flock``) inside its folder while it works
_HELD = "held"
#: the suffix of :func:`temporary_name`'s names
_TEMPORARY_SUFFIX = ".tmp"
#: seconds after its last change past which a build folder that no process holds, a
#: :func:`temporary_name` file or a lock file no process holds is a killed build's leftover
#: (:func:`clear_stale`): a day, far longer than any build, and than a clock skew between the
#: machine and a file server
STALE_SECONDS = 86400.0


def temporary_name(target: str | os.PathLike[str]) -> str:
    """A name beside ``target`` for this process to write it under before renaming it into
    place (``.<name>.<pid>.tmp``); one that a killed process left is removed by
    :func:`clear_stale`."""
    folder, name = os.path.split(os.fspath(target))
    return os.path.join(folder, f".{name}.{os.getpid()}{_TEMPORARY_SUFFIX}")


#: seconds between two tries of a build lock another process holds
_POLL_SECONDS = 0.05
#: seconds of waiting for another process's build after which :func:`building` says so (once)
WAIT_NOTICE_SECONDS = 5.0
#: seconds of waiting for another process's build after which :func:`building` goes on without
#: the lock (a stopped or hanging builder never blocks hgdl: at worst two processes build the
#: same entry, each atomically)
WAIT_LIMIT_SECONDS = 120.0
#: the first words of what a failed build writes into its lock file (:meth:`Lock.fail`)
_FAILED = "failed: "

#: the descriptors :func:`_locked` holds in this process (closed in a forked child: a worker
#: forked while another thread holds an entry's lock must not keep it, nor wait on it)
_HELD_DESCRIPTORS: set[int] = set()


def _close_held() -> None:
    """Close, in a forked child, the lock descriptors its parent held (the parent keeps them)."""
    for descriptor in _HELD_DESCRIPTORS:
        with contextlib.suppress(OSError):
            os.close(descriptor)
    _HELD_DESCRIPTORS.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_held)


def _ours(descriptor: int, path: str) -> bool:
    """Whether ``path`` still names the file open as ``descriptor`` (not removed, not
    replaced by another process's new lock file)."""
    try:
        mine, there = os.fstat(descriptor), os.stat(path)
    except OSError:
        return False
    return (mine.st_dev, mine.st_ino) == (there.st_dev, there.st_ino)


def _take(path: str, wait: bool, create: bool,
          waiting: Callable[[], object] | None) -> tuple[int | None, str]:
    """The descriptor of ``path`` holding its exclusive ``flock`` (None: not had), and the text
    the file held when this process had it (read before the check that it is still the file at
    ``path``: the outcome its previous holder wrote, :meth:`Lock.fail`).  Never waits without
    end: ``LOCK_NB`` tries :data:`_POLL_SECONDS` apart, ``waiting()`` after
    :data:`WAIT_NOTICE_SECONDS`, None after :data:`WAIT_LIMIT_SECONDS`."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - POSIX only
        return None, ""
    import time

    begun = time.monotonic()
    said = False
    while True:
        try:  # read-only: flock needs no write access (another user's 0644 lock file)
            descriptor = os.open(path, os.O_RDONLY | os.O_CLOEXEC | (os.O_CREAT if create else 0),
                                 0o644)
        except OSError:  # no file can be created there, or it is missing and not to be
            return None, ""
        try:
            while True:
                try:
                    fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:  # held elsewhere
                    waited = time.monotonic() - begun
                    if not wait or waited >= WAIT_LIMIT_SECONDS:
                        os.close(descriptor)
                        return None, ""
                    if waiting is not None and not said and waited >= WAIT_NOTICE_SECONDS:
                        said = True
                        waiting()
                    time.sleep(_POLL_SECONDS)
                except OSError:  # a file system without locks
                    os.close(descriptor)
                    return None, ""
            text = os.pread(descriptor, 400, 0).decode("utf-8", "replace")
        except BaseException:  # Ctrl-C while waiting
            os.close(descriptor)
            raise
        if _ours(descriptor, path):
            _HELD_DESCRIPTORS.add(descriptor)
            return descriptor, text
        os.close(descriptor)  # removed or replaced while this process waited on it
        if text.startswith(_FAILED):
            return None, text  # (its holder's build failed: nothing to lock for)


def _release(descriptor: int | None) -> None:
    """End :func:`_take`'s lock (a descriptor a forked child's :func:`_close_held` already
    closed is left alone)."""
    if descriptor is not None and descriptor in _HELD_DESCRIPTORS:
        _HELD_DESCRIPTORS.discard(descriptor)
        os.close(descriptor)


@contextlib.contextmanager
def _locked(path: str, wait: bool = True, create: bool = True) -> Iterator[bool]:
    """Hold an exclusive ``flock`` of the file ``path`` (created when missing, if ``create``)
    for the block; yields whether it is held: False when it is held elsewhere and ``wait`` is
    False (or still after :data:`WAIT_LIMIT_SECONDS`), or it cannot be had at all (no file can
    be created there, or it is missing and not to be created, a file system without locks, no
    :mod:`fcntl`).  The lock ends with the block, or with the process however it ends."""
    descriptor, _ = _take(path, wait, create, None)
    try:
        yield descriptor is not None
    finally:
        _release(descriptor)


class Lock:
    """The build lock of one cache entry as :func:`building` had it: ``held`` (False: the block
    runs without one), ``failed`` (the reason the previous holder's build failed, which it
    wrote into the lock file, :meth:`fail`; None when it did not fail)."""

    def __init__(self, path: str | None, held: bool, failed: str | None) -> None:
        self.path, self.held, self.failed = path, held, failed

    def fail(self, reason: str) -> None:
        """Write into the lock file, still this process's, that its build failed and why: a
        process waiting on it then falls back at once instead of building it again."""
        if not self.held or self.path is None:
            return
        with contextlib.suppress(OSError):
            descriptor = os.open(self.path, os.O_WRONLY | os.O_TRUNC | os.O_CLOEXEC)
            try:
                os.write(descriptor, (_FAILED + reason.replace("\n", " ")[:300]).encode())
            finally:
                os.close(descriptor)


@contextlib.contextmanager
def building(target: str | os.PathLike[str] | None) -> Iterator[Lock]:
    """The build lock of the cache entry ``target`` (``.<name>.lock`` beside it, ``flock``)
    held for the block, waiting while another process (or thread) holds it: whoever builds an
    entry holds it, and the others, once they have it, find the entry built and load it, or
    find that its build failed (:attr:`Lock.failed`) and fall back without building it again.
    Waiting says so after :data:`WAIT_NOTICE_SECONDS` (``hgdl: waiting for another process
    building <name>``, once per process and entry) and ends after :data:`WAIT_LIMIT_SECONDS`,
    the block then running without the lock.  Where no lock can be had (``target`` None, a
    cache that cannot be written, a file system without locks) the block runs without one: at
    worst two processes build the same entry, each atomically.

    The lock file is removed as the block ends, while it is still held and still the file at
    its name; a process that had a file no longer there (removed or replaced while it waited)
    takes the one now there, so one process at most holds an entry's lock."""
    if target is None:
        yield Lock(None, False, None)
        return
    folder, name = os.path.split(os.fspath(target))
    lock = os.path.join(folder, f".{name}.lock")
    with contextlib.suppress(OSError):
        os.makedirs(folder, exist_ok=True)

    def waiting() -> None:
        warn_once(f"waiting:{name}", f"hgdl: waiting for another process building {name}")

    descriptor, text = _take(lock, True, True, waiting)
    failed = text[len(_FAILED):] if text.startswith(_FAILED) else None
    try:
        yield Lock(lock, descriptor is not None, failed)
    finally:
        if descriptor is not None and _ours(descriptor, lock):
            with contextlib.suppress(OSError):
                os.unlink(lock)
        _release(descriptor)


Found = TypeVar("Found")


def once(target: str | os.PathLike[str] | None, find: Callable[[], Found | None],
         make: Callable[[Lock], Found | None],
         failed: Callable[[str], Found | None]) -> Found | None:
    """The one rule of a cache entry built by one process at a time: ``find()`` it; else take
    its build lock (:func:`building`), ``find()`` it again (built by the process this one
    waited for), and ``make(lock)`` it, which calls ``lock.fail(reason)`` when the build fails;
    when the previous holder's build failed, ``failed(reason)`` instead of building again."""
    found = find()
    if found is not None:
        return found
    with building(target) as lock:
        found = find()
        if found is not None:
            return found
        if lock.failed is not None:
            return failed(lock.failed)
        return make(lock)


def clear_stale(folder: str | os.PathLike[str], *, now: float | None = None) -> list[str]:
    """Remove from the cache ``folder`` what killed builds left, once unchanged for
    :data:`STALE_SECONDS` (a file's age from the later of its ``st_mtime`` and ``st_ctime``: a
    hard link keeps the first and renews the second): build folders (:data:`BUILD_PREFIX`)
    whose held file no process holds (their build's process is gone) or that have none,
    :func:`temporary_name` files, and entries' lock files (``.<entry>.lock``) that no process
    holds; the names this call removed.  Ages are judged at ``now`` (``time.time()`` by
    default).  Of two processes clearing at once, the one holding a folder's lock removes it; a
    folder whose lock cannot be tried (no file locks there, no permission) is left alone.  Never
    raises: a leftover that cannot be removed stays."""
    import shutil
    import time

    if now is None:
        now = time.time()
    removed: list[str] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for item in entries:
        name = item.name
        if not name.startswith("."):
            continue
        try:
            status = item.stat(follow_symlinks=False)
            is_dir = item.is_dir(follow_symlinks=False)
            changed = status.st_mtime if is_dir else max(status.st_mtime, status.st_ctime)
            if now - changed < STALE_SECONDS:
                continue
            if name.startswith(BUILD_PREFIX) and is_dir:
                held = os.path.join(item.path, _HELD)
                try:
                    os.lstat(held)
                except FileNotFoundError:  # killed before it locked (or an older hgdl's)
                    shutil.rmtree(item.path)
                else:  # (not created again if its build ends meanwhile)
                    with _locked(held, wait=False, create=False) as free:
                        if not free:  # a live build's, or not to be tried
                            continue
                        shutil.rmtree(item.path)  # no process holds it: its build was killed
            elif name.endswith(_TEMPORARY_SUFFIX) and item.is_file(follow_symlinks=False):
                os.unlink(item.path)
            elif name.endswith(".so.lock") and item.is_file(follow_symlinks=False):
                with _locked(item.path, wait=False, create=False) as free:
                    if not free:  # a build holds it (or no locks here)
                        continue
                    os.unlink(item.path)  # (still the file at its name: :func:`_take`)
            else:
                continue
        except OSError:  # removed meanwhile by another process, or not to be removed
            continue
        removed.append(name)
    return removed


def build(source: str, cc: str, target: str | os.PathLike[str],
          flags: tuple[str, ...] = FLAGS) -> None:
    """Compile ``source`` into ``target`` atomically; raises OSError or CalledProcessError.
    The folder's stale leftovers are cleared first (:func:`clear_stale`); the build's own
    folder is held locked while it works."""
    import subprocess  # (here, with tempfile: a job whose libraries are cached never builds)
    import tempfile
    from pathlib import Path

    target = Path(target)

    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        clear_stale(target.parent)
        scratch = tempfile.TemporaryDirectory(prefix=BUILD_PREFIX, dir=target.parent)
    except OSError as exc:  # a read-only cache, a file where the folder should be
        why = ("not a directory" if isinstance(exc, FileExistsError | NotADirectoryError)
               else exc.strerror or str(exc))
        raise OSError(f"cannot write the cache directory {target.parent}: {why}") from exc
    with scratch as work, _locked(os.path.join(work, _HELD)):
        c_file = Path(work) / "source.c"
        c_file.write_text(source, encoding="utf-8")
        library_file = Path(work) / target.name
        subprocess.run(
            [cc, *flags, str(c_file), "-o", str(library_file), "-lm"],
            check=True,
            capture_output=True,
            text=True,
        )
        os.replace(library_file, target)


#: Per ELF class (1: 32-bit, 2: 64-bit): the header's fields after ``e_ident``, and the format
#: and offsets of a program header's ``p_type``, ``p_offset`` and ``p_filesz``.
_ELF = {1: ("HHIIIIIHHHHHH", "I", 4, 16), 2: ("HHIQQQIHHHHHH", "Q", 8, 32)}


def intact(path: str | os.PathLike[str]) -> bool:
    """False for a shared library cut short: an ELF file whose program segments or section
    table reach beyond its end (loading one maps pages past the end of the file, and the first
    touch of them kills the process with SIGBUS instead of raising).  A file that is not ELF
    (another system's format) is left to the loader.  Raises OSError when the file cannot be
    read (no permission, removed meanwhile): that says nothing of its content."""
    import struct

    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            head = f.read(64)
            if head[:4] != b"\x7fELF":
                return True
            layout = _ELF.get(head[4]) if len(head) == 64 else None
            order = {1: "<", 2: ">"}.get(head[5]) if len(head) == 64 else None
            if layout is None or order is None:
                return False
            header, word, at_offset, at_size = layout
            fields = struct.unpack_from(order + header, head, 16)
            ph_off, sh_off = fields[4], fields[5]
            ph_size, ph_count, sh_size, sh_count = fields[8], fields[9], fields[10], fields[11]
            if ph_off + ph_size * ph_count > size or sh_off + sh_size * sh_count > size:
                return False
            f.seek(ph_off)
            table = f.read(ph_size * ph_count)
            for i in range(ph_count):
                base = i * ph_size
                p_type = struct.unpack_from(order + "I", table, base)[0]
                p_offset = struct.unpack_from(order + word, table, base + at_offset)[0]
                p_filesz = struct.unpack_from(order + word, table, base + at_size)[0]
                if p_type != 0 and p_offset + p_filesz > size:
                    return False
    except struct.error:
        return False
    return True


def warn_once(name: str, message: str) -> bool:
    """One :class:`~hgdl.errors.HgdlWarning` (a ``RuntimeWarning``) per process and ``name``;
    whether it warned (False: ``name`` already had its warning)."""
    if name in _WARNED:
        return False
    _WARNED.add(name)
    warnings.warn(message, HgdlWarning, stacklevel=3)
    return True


def library(
    name: str,
    source: str,
    load: Callable[[str, str], Loaded],
    broken: tuple[type[BaseException], ...],
    warn: Callable[[str], bool],
    flags: tuple[str, ...] = FLAGS,
    extra: Iterable[str] = (),
    compile_missing: bool = True,
) -> tuple[Loaded, str] | None:
    """The loaded library of ``source`` (and its path), built once and cached on disk.

    Args:
        name: the library's name (the entry's prefix; passed to ``load``).
        source: the complete C source.
        load: opens a library file, ``load(name, path)`` (the file's name, a string); raises
            one of ``broken`` on a file
            that is not a loadable library.
        broken: the exceptions ``load`` raises on a broken entry (which is then rebuilt).
        warn: called with the reason when the library cannot be had (no compiler, a failed
            build); the caller words the warning (see :func:`warn_once`) and returns whether
            it warned.  A reason that already warned for another library is not said again:
            ``name`` joins that reason's :func:`others`.
        flags: the compiler flags (part of the key).
        extra: further parts of the key.
        compile_missing: False: return None on a cold cache instead of building.

    Returns:
        (loaded, the file's name), or None when there is no compiler, the build fails, or the
        entry is missing and ``compile_missing`` is False.
    """
    say = _once_per_cause(name, warn)
    cc = compiler()
    try:
        path = os.path.join(cache_folder(), f"{name}-{key(source, cc, flags, tuple(extra))}.so")
    except OSError as exc:  # no cache directory: nowhere to build nor find it
        if compile_missing:
            say(str(exc))
        return None

    def find() -> tuple[Loaded, str] | None:
        loaded = cached(name, path, load, broken)
        return None if loaded is None else (loaded, path)

    found = find()
    if found is not None or not compile_missing:
        return found
    import shutil
    import subprocess

    if shutil.which(cc) is None:
        say(f"no C compiler {cc!r}")
        return None

    def make(lock: Lock) -> tuple[Loaded, str] | None:
        try:
            build(source, cc, path, flags)
            return load(name, path), path
        except subprocess.CalledProcessError as exc:
            reason = f"{cc} failed: {exc.stderr.strip()[:200]}"
        except OSError as exc:
            reason = str(exc)[:200]
        except broken as exc:
            reason = str(exc)[:200]
        lock.fail(reason)
        say(reason)
        return None

    def failed(reason: str) -> None:
        say(reason)  # (the builder's reason: this process's one warning, as its own build's)

    return once(path, find, make, failed)


def cached(name: str, path: str, load: Callable[[str, str], Loaded],
           broken: tuple[type[BaseException], ...]) -> Loaded | None:
    """``load(name, path)`` of a cache entry, or None when it is missing or cannot be read (a
    cache folder or an entry without read permission: left in place); an entry that is broken
    (``load`` raises one of ``broken``), truncated (:func:`intact`) or stale is deleted, where
    the cache allows it."""
    try:
        os.stat(path)
    except OSError:  # missing, or the folder cannot be searched
        return None
    try:
        whole = intact(path)
    except OSError:  # unreadable (a 0600 entry of another user) or removed meanwhile: missing
        return None
    try:
        if whole:
            return load(name, path)
    except broken:
        pass
    # rebuilt by the caller; in a read-only cache the build that follows says why it cannot be
    with contextlib.suppress(OSError):
        os.unlink(path)
    return None


#: per reason that warned: the libraries it also left unbuilt after the first (see :func:`others`)
_OTHERS: dict[str, list[str]] = {}


def _once_per_cause(name: str, warn: Callable[[str], bool]) -> Callable[[str], None]:
    """``warn`` silent for a reason that already gave a warning in this process (no compiler,
    a cache directory that cannot be written: one warning, not one per library); ``name`` is
    then remembered among that reason's :func:`others`."""

    def once(reason: str) -> None:
        cause = f"cause:{reason}"
        if cause in _WARNED:
            affected = _OTHERS.setdefault(reason, [])
            if name not in affected:
                affected.append(name)
            return
        if warn(reason):  # it warned (a caller may stay silent for some reasons)
            _WARNED.add(cause)

    return once


def others() -> list[str]:
    """One line per reason that left more than one library unbuilt, naming those after the
    one its warning named (``hgdl: also without C for the same reason (no C compiler 'gcc'):
    e1, e2_accommodate (same results, slower)``); each said once: the list is emptied."""
    lines = [f"hgdl: also without C for the same reason ({reason}): {', '.join(names)} "
             "(same results, slower)" for reason, names in _OTHERS.items()
             if names and f"cause:{reason}" in _WARNED]  # (the warning it follows stands)
    _OTHERS.clear()
    return lines


def warn_others() -> None:
    """Each line of :func:`others` as an :class:`~hgdl.errors.HgdlWarning` (at the end of a
    command, and of a worker process)."""
    for line in others():
        warnings.warn(line, HgdlWarning, stacklevel=2)


def library_once(
    loaded: dict[str, object],
    name: str,
    source: str,
    load: Callable[[str, str], Loaded],
    broken: tuple[type[BaseException], ...],
    warn: Callable[[str], bool],
    build: bool,
    flags: tuple[str, ...] = FLAGS,
    extra: Iterable[str] = (),
) -> Loaded | None:
    """:func:`library`'s loaded object remembered for the process in ``loaded``: loaded once,
    and a failed build (``build`` True) tried and warned about once; None where it is not
    cached and ``build`` is False, or cannot be built."""
    if "library" in loaded:
        return loaded["library"]  # type: ignore[return-value]
    if build and "failed" in loaded:
        return None
    found = library(name, source, load, broken, warn, flags=flags, extra=extra,
                    compile_missing=build)
    if found is not None:
        loaded["library"] = found[0]
        return found[0]
    if build:
        loaded["failed"] = True
    return None
