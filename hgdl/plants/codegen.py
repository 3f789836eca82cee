"""An on-disk cache of CasADi functions compiled to C, shared by hgdl's plant models.

:func:`compiled` turns a CasADi ``Function`` into generated C (``casadi.CodeGenerator``), builds it
once with the C compiler and ``-O2`` (never ``-march=native``, so results are the same on every
machine of a kind), and loads it with ``casadi.external``.  Later calls, in this or any other
process, load the cached shared library directly.

The cache (directory, key, atomic build, broken entries, compiler, the one warning) is hgdl's
one rule for compiled C, :mod:`hgdl.native`; here the key also holds the CasADi version, and when
no library can be had the interpreted CasADi function is returned instead (slower, same results)
with a ``RuntimeWarning``, once per process and function name.

CasADi is imported only inside these functions.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hgdl import native
from hgdl.native import FLAGS, cache_dir, compiler

__all__ = [
    "FLAGS",
    "cache_dir",
    "compiler",
    "library_path",
    "compiled",
    "recipe_path",
    "compiled_recipe",
]


def _source(function: Any) -> str:
    import casadi

    generator = casadi.CodeGenerator(f"{function.name()}.c", {"with_header": False})
    generator.add(function)
    return str(generator.dump())


def _key(source: str, cc: str) -> str:
    import casadi

    return native.key(source, cc, FLAGS, (casadi.CasadiMeta.version(),))


def library_path(function: Any) -> Path:
    """Where the compiled library of ``function`` is (or would be) cached."""
    return cache_dir() / f"{function.name()}-{_key(_source(function), compiler())}.so"


def _warn_once(name: str, reason: str) -> None:
    native.warn_once(
        f"casadi:{name}",
        f"hgdl: cannot compile the CasADi function {name!r} to C ({reason}); "
        "running it interpreted (same results, slower)",
    )


def _load(name: str, path: Path) -> Any:
    import casadi

    return casadi.external(name, str(path))


def compiled(function: Any) -> Any:
    """The compiled (generated C) version of a CasADi ``Function``, cached on disk.

    Args:
        function: a ``casadi.Function`` (SX or MX) that code generation supports.

    Returns:
        a ``casadi.Function`` with the same name, inputs and outputs: the loaded shared library,
        or ``function`` itself (interpreted, with a one-time ``RuntimeWarning``) when no C
        compiler is available or the build fails.
    """
    return _compiled(function)[0]


def _compiled(function: Any) -> tuple[Any, Path | None]:
    """:func:`compiled`, and the cached library's path (None for the interpreted fallback)."""
    import casadi

    name = function.name()
    found = native.library(
        name, _source(function), _load, (RuntimeError,), lambda why: _warn_once(name, why),
        extra=(casadi.CasadiMeta.version(),),
    )
    return (function, None) if found is None else found


def recipe_path(name: str, recipe: bytes) -> Path:
    """Where :func:`compiled_recipe` keeps the library of ``name`` built from ``recipe``."""
    return cache_dir() / f"{name}-r{_key(recipe.decode('latin-1'), compiler())}.so"


def compiled_recipe(name: str, recipe: bytes, build: Callable[[], Any]) -> Any:
    """:func:`compiled` of ``build()``, found on a warm cache without calling ``build``.

    Building a large CasADi graph and generating its C source costs far more than loading the
    library (about 0.5 - 1 s for e1's simulator, in every process).  ``recipe`` stands for
    everything the function depends on (e.g. the bytes of the modules that build it): an entry
    ``<name>-r<key>.so``, key = SHA-256 of the recipe, the compiler, its flags and the CasADi
    version, is a second name (a hard link, or a copy) of the library :func:`compiled` built,
    so a recipe that no longer describes the function can only cost a rebuild, never a wrong
    library: any change to the recipe's bytes changes the key.

    Args:
        name: the function's name (``build().name()``), used to load the library.
        recipe: bytes that determine the function completely.
        build: returns the ``casadi.Function``; called only on a cold cache.

    Returns:
        as :func:`compiled`.
    """
    alias = recipe_path(name, recipe)
    if alias.exists():
        try:
            return _load(name, alias)
        except RuntimeError:
            alias.unlink(missing_ok=True)  # broken or stale entry: rebuild it
    function = build()
    if function.name() != name:
        raise ValueError(f"compiled_recipe: built {function.name()!r}, expected {name!r}")
    result, library = _compiled(function)
    if library is not None:
        _alias(library, alias)
    return result


def _alias(library: Path, alias: Path) -> None:
    """Make ``alias`` a second name of ``library`` atomically (hard link, else a copy)."""
    temporary = alias.with_name(f".{alias.name}.{os.getpid()}.tmp")
    try:
        temporary.unlink(missing_ok=True)
        try:
            os.link(library, temporary)
        except OSError:
            shutil.copyfile(library, temporary)
        os.replace(temporary, alias)
    except OSError:  # the cache stays usable through the source-keyed entry
        temporary.unlink(missing_ok=True)
