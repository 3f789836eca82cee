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
  processes never see a half-written file; at worst two of them build the same entry.
* A stale or broken entry (one that fails to load) is deleted and rebuilt.
* A source's own headers (``#include "name.h"``, next to it) are inlined by :func:`source`, so
  the key covers them and the build needs no include path.
* The compiler is ``$CC``, else ``gcc``.  When it is missing or the build fails, :func:`library`
  returns None and the caller takes its slower path (same results); :func:`warn_once` says so
  with one ``RuntimeWarning`` per process and name.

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
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, TypeVar

from hgdl.files import cache_folder

if TYPE_CHECKING:
    from pathlib import Path

__all__ = ["FLAGS", "cache_dir", "compiler", "key", "entry", "build", "library", "source",
           "warn_once"]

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
    """The cache directory: ``$HGDL_CACHE_DIR``, else ``~/.cache/hgdl``."""
    from pathlib import Path

    return Path(cache_folder())


def compiler() -> str:
    """The C compiler command: ``$CC``, else ``gcc``."""
    return os.environ.get("CC") or "gcc"


def key(source: str, cc: str, flags: tuple[str, ...] = FLAGS, extra: Iterable[str] = ()) -> str:
    """The cache key of ``source`` built by ``cc`` with ``flags`` (and ``extra`` parts)."""
    import hashlib  # (here: OpenSSL's library, which ``hgdl check`` never needs)

    digest = hashlib.sha256()
    for part in (source, cc, " ".join(flags), *extra):
        digest.update(part.encode())
        digest.update(b"\0")
    return digest.hexdigest()[:20]


def entry(
    name: str, source: str, flags: tuple[str, ...] = FLAGS, extra: Iterable[str] = ()
) -> Path:
    """Where the library of ``name`` built from ``source`` is (or would be) cached."""
    return cache_dir() / f"{name}-{key(source, compiler(), flags, extra)}.so"


def build(source: str, cc: str, target: str | os.PathLike[str],
          flags: tuple[str, ...] = FLAGS) -> None:
    """Compile ``source`` into ``target`` atomically; raises OSError or CalledProcessError."""
    import subprocess  # (here, with tempfile: a job whose libraries are cached never builds)
    import tempfile
    from pathlib import Path

    target = Path(target)

    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".build-", dir=target.parent) as work:
        c_file = Path(work) / "source.c"
        c_file.write_text(source)
        library_file = Path(work) / target.name
        subprocess.run(
            [cc, *flags, str(c_file), "-o", str(library_file), "-lm"],
            check=True,
            capture_output=True,
            text=True,
        )
        os.replace(library_file, target)


def warn_once(name: str, message: str) -> None:
    """One ``RuntimeWarning`` per process and ``name``."""
    if name in _WARNED:
        return
    _WARNED.add(name)
    warnings.warn(message, RuntimeWarning, stacklevel=3)


def library(
    name: str,
    source: str,
    load: Callable[[str, str], Loaded],
    broken: tuple[type[BaseException], ...],
    warn: Callable[[str], None],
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
            build); the caller words the warning (see :func:`warn_once`).
        flags: the compiler flags (part of the key).
        extra: further parts of the key.
        compile_missing: False: return None on a cold cache instead of building.

    Returns:
        (loaded, the file's name), or None when there is no compiler, the build fails, or the
        entry is missing and ``compile_missing`` is False.
    """
    cc = compiler()
    path = os.path.join(cache_folder(), f"{name}-{key(source, cc, flags, tuple(extra))}.so")
    if os.path.exists(path):
        try:
            return load(name, path), path
        except broken:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)  # broken or stale entry: rebuild it
    if not compile_missing:
        return None
    import shutil
    import subprocess

    if shutil.which(cc) is None:
        warn(f"no C compiler {cc!r}")
        return None
    try:
        build(source, cc, path, flags)
        return load(name, path), path
    except subprocess.CalledProcessError as exc:
        warn(f"{cc} failed: {exc.stderr.strip()[:200]}")
    except OSError as exc:
        warn(str(exc)[:200])
    except broken as exc:
        warn(str(exc)[:200])
    return None


def library_once(
    loaded: dict[str, object],
    name: str,
    source: str,
    load: Callable[[str, str], Loaded],
    broken: tuple[type[BaseException], ...],
    warn: Callable[[str], None],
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
