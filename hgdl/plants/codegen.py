"""An on-disk cache of CasADi functions compiled to C, shared by hgdl's plant models.

:func:`compiled` turns a CasADi ``Function`` into generated C (``casadi.CodeGenerator``), builds it
once with the C compiler and ``-O2`` (never ``-march=native``, so results are the same on every
machine of a kind), and loads it with ``casadi.external``.  Later calls, in this or any other
process, load the cached shared library directly.

The cache (directory, key, atomic build, broken entries, compiler, the one warning) is hgdl's
one rule for compiled C, :mod:`hgdl.native`; here the key also holds the CasADi version, and when
no library can be had the interpreted CasADi function is returned instead (slower, same results)
with a ``RuntimeWarning``, once per process and function name.

:func:`lane_source` writes an SX function's instructions out as C on vector lanes (several runs
per call, the same operations as CasADi's scalar code lane by lane); :func:`source_library`
builds and caches such C source the same way, for a caller that loads it with ``ctypes``.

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
    "LANES",
    "WIDE_TARGETS",
    "lane_type",
    "lane_attribute",
    "lane_source",
    "lane_prelude",
    "source_library",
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


#: Runs evaluated together by :func:`lane_source` code by default: one SSE2 register of doubles,
#: which every x86-64 processor has (no ``-march``).
LANES = 2

#: The wider lane counts :func:`lane_source` can target, each with the instruction set its
#: functions are compiled for (GCC ``target`` attribute) and the CPU feature the caller must find
#: at run time (``__builtin_cpu_supports``) before calling them.  Only ``+ - * /`` and moves use
#: the wider registers; none of these sets is given FMA, so no operation is contracted and every
#: lane performs the very IEEE operations of the two-lane code.
WIDE_TARGETS: dict[int, str] = {4: "avx", 8: "avx512f"}

_BINARY = {"OP_ADD": "+", "OP_SUB": "-", "OP_MUL": "*", "OP_DIV": "/"}


def lane_type(lanes: int = LANES) -> str:
    """The C type of :data:`LANES`-wide (or ``lanes``-wide) vectors of doubles."""
    return "lanes" if lanes == LANES else f"lanes{lanes}"


def lane_attribute(lanes: int = LANES) -> str:
    """The function attribute that compiles ``lanes``-wide code (empty for :data:`LANES`)."""
    if lanes == LANES:
        return ""
    return f'__attribute__((target("{WIDE_TARGETS[lanes]}"))) '


def lane_source(function: Any, name: str, lanes: int = LANES) -> str:
    """C of an SX ``function`` evaluated for ``lanes`` runs at once (one per vector lane).

    The SX algorithm's instructions (``Function.instruction_*``) are written out one by one as
    in CasADi's own code generation, on GCC vector types (``double`` x ``lanes``) instead of
    ``double``: each lane performs the very IEEE operation of the scalar code (no
    reassociation, no contraction: ``+ - * /`` elementwise; ``sin`` and ``cos`` lane by lane
    through libm; ``!x`` and ``x ? y : 0`` as lane masks, which give the scalar code's bits:
    ``+0.`` or ``y``, ``1.`` or ``+0.``), so a run's result does not depend on the runs in the
    other lanes, on the lane it is in or on the width.  Emits ``static void name(const T* const*
    arg, T* const* res)``, T = :func:`lane_type`, where ``arg[i][k]`` is the k-th nonzero of
    input i for every run; widths other than :data:`LANES` carry :func:`lane_attribute`.  The
    source needs :func:`lane_prelude` before it.

    Raises:
        ValueError: the function uses an operation this emitter does not know.
    """
    import casadi

    vector = lane_type(lanes)
    mask = f"{vector}_mask"
    ops = {getattr(casadi, op): op for op in dir(casadi) if op.startswith("OP_")}
    lines = [f"static {lane_attribute(lanes)}void {name}(const {vector}* const* arg, "
             f"{vector}* const* res) {{"]
    width = int(function.sz_w())
    lines += [f"  {vector} w{i};" for i in range(width)]
    zero = f"({vector}){{{', '.join(['0.'] * lanes)}}}"
    one = f"({vector}){{{', '.join(['1.'] * lanes)}}}"
    for k in range(function.n_instructions()):
        op = ops.get(function.instruction_id(k), str(function.instruction_id(k)))
        inputs = list(function.instruction_input(k))
        outputs = list(function.instruction_output(k))
        if op == "OP_INPUT":
            lines.append(f"  w{outputs[0]} = arg[{inputs[0]}][{inputs[1]}];")
        elif op == "OP_OUTPUT":
            lines.append(f"  res[{outputs[0]}][{outputs[1]}] = w{inputs[0]};")
        elif op == "OP_CONST":
            value = float(function.instruction_constant(k))
            lines.append(f"  w{outputs[0]} = ({vector}){{{', '.join([repr(value)] * lanes)}}};")
        elif op in _BINARY:
            a, b = inputs
            lines.append(f"  w{outputs[0]} = w{a} {_BINARY[op]} w{b};")
        elif op == "OP_NEG":
            lines.append(f"  w{outputs[0]} = -w{inputs[0]};")
        elif op == "OP_SQ":
            lines.append(f"  w{outputs[0]} = w{inputs[0]} * w{inputs[0]};")
        elif op == "OP_TWICE":
            lines.append(f"  w{outputs[0]} = 2. * w{inputs[0]};")
        elif op == "OP_INV":
            lines.append(f"  w{outputs[0]} = 1. / w{inputs[0]};")
        elif op in ("OP_SIN", "OP_COS"):
            call = "sin" if op == "OP_SIN" else "cos"
            a = inputs[0]
            each = ", ".join(f"{call}(w{a}[{j}])" for j in range(lanes))
            lines.append(f"  w{outputs[0]} = ({vector}){{{each}}};")
        elif op == "OP_NOT":  # !x: 1. where x == 0 (NaN is not), else +0.
            a = inputs[0]
            lines.append(f"  w{outputs[0]} = ({vector})((w{a} == {zero}) & ({mask}){one});")
        elif op == "OP_IF_ELSE_ZERO":  # c ? a : 0.: a where c != 0 (NaN is), else +0.
            c, a = inputs
            lines.append(f"  w{outputs[0]} = ({vector})((w{c} != {zero}) & ({mask})w{a});")
        else:
            raise ValueError(f"lane_source: {function.name()} uses {op}, not supported")
    lines.append("}")
    return "\n".join(lines) + "\n"


def lane_prelude(widths: tuple[int, ...] = (LANES,)) -> str:
    """The declarations :func:`lane_source` code of the given widths needs: the vector of
    doubles :func:`lane_type` and its integer mask type ``<type>_mask`` (GCC vector extensions)."""
    lines = ["#include <math.h>"]
    for lanes in widths:
        vector = lane_type(lanes)
        lines.append(f"typedef double {vector} __attribute__((vector_size({8 * lanes}), "
                     f"aligned(8)));")
        lines.append(f"typedef long long {vector}_mask __attribute__((vector_size({8 * lanes}), "
                     f"aligned(8)));")
    return "\n".join(lines) + "\n"


def source_library(
    name: str,
    recipe: bytes,
    source: Callable[[], str],
    load: Callable[[str, Path], Any],
    broken: tuple[type[BaseException], ...],
    *,
    warn_missing: bool = True,
    flags: tuple[str, ...] = FLAGS,
) -> tuple[Any, Path] | None:
    """A shared library built from C ``source()`` in the cache, loaded with ``load(name,
    path)``, found by ``recipe`` on a warm cache without calling ``source`` (keys and atomicity
    as :func:`compiled_recipe`; an entry ``load`` refuses with one of ``broken`` is deleted and
    built again, :func:`hgdl.native.library`).  ``flags``: the compiler's (part of both keys).

    Returns:
        (loaded, path), or None when it cannot be built (no C compiler, or the build failed; a
        one-time ``RuntimeWarning`` says so - for a missing compiler only if ``warn_missing``,
        so that a caller whose fallback warns itself gives one warning).
    """
    alias = recipe_path(name, recipe + b"\0" + " ".join(flags).encode())
    if alias.exists():
        try:
            return load(name, alias), alias
        except broken:
            alias.unlink(missing_ok=True)  # broken or stale entry: rebuild it
    import casadi

    def warn(why: str) -> None:
        if warn_missing or not why.startswith("no C compiler"):
            native.warn_once(f"c:{name}", f"hgdl: cannot compile {name!r} to C ({why})")

    found = native.library(name, source(), load, broken, warn, flags=flags,
                           extra=(casadi.CasadiMeta.version(),))
    if found is not None:
        _alias(found[1], alias)
    return found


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
