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
from functools import cache
from pathlib import Path
from typing import Any

from hgdl import native
from hgdl.native import FLAGS, cache_dir, compiler

__all__ = [
    "FLAGS",
    "cache_dir",
    "compiler",
    "casadi_version",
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
    "lane_trig",
    "TRIG_BOUND",
    "source_library",
]


def _source(function: Any) -> str:
    import casadi

    generator = casadi.CodeGenerator(f"{function.name()}.c", {"with_header": False})
    generator.add(function)
    return str(generator.dump())


@cache
def casadi_version() -> str:
    """The installed CasADi's version, part of every cache key here.

    Read from the ``Version:`` line of the one ``casadi-*.dist-info/METADATA`` beside the
    package Python would import (``importlib.util.find_spec``, which imports nothing), so a warm
    cache never imports CasADi (40-90 ms in every process that runs a compiled plant model);
    where there is no such file (another kind of install), ``casadi.CasadiMeta.version()`` of
    the imported module.  For the wheels on PyPI the two are the same text.
    """
    import importlib.util

    spec = importlib.util.find_spec("casadi")
    if spec is not None and spec.origin is not None:
        package = Path(spec.origin).parent
        found = list(package.parent.glob("casadi-*.dist-info/METADATA"))
        if len(found) == 1:
            for line in found[0].read_text(encoding="utf-8", errors="replace").splitlines():
                if line.startswith("Version:"):
                    return line.partition(":")[2].strip()
                if not line:  # the end of the headers
                    break
    import casadi

    return str(casadi.CasadiMeta.version())


def _key(source: str, cc: str) -> str:
    return native.key(source, cc, FLAGS, (casadi_version(),))


def library_path(function: Any) -> Path:
    """Where the compiled library of ``function`` is (or would be) cached."""
    return cache_dir() / f"{function.name()}-{_key(_source(function), compiler())}.so"


def _warn_once(name: str, reason: str) -> bool:
    return native.warn_once(
        f"casadi:{name}",
        f"hgdl: cannot compile the CasADi function {name!r} to C ({reason}); "
        "running it interpreted (same results, slower)",
    )


def _load(name: str, path: str | Path) -> Any:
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


def _compiled(function: Any) -> tuple[Any, str | None]:
    """:func:`compiled`, and the cached library's path (None for the interpreted fallback)."""
    name = function.name()
    found = native.library(
        name, _source(function), _load, (RuntimeError,), lambda why: _warn_once(name, why),
        extra=(casadi_version(),),
    )
    return (function, None) if found is None else found


def recipe_path(name: str, recipe: bytes) -> Path:
    """Where :func:`compiled_recipe` keeps the library of ``name`` built from ``recipe``."""
    return cache_dir() / f"{name}-r{_key(recipe.decode('latin-1'), compiler())}.so"


def _cached_alias(name: str, recipe: bytes) -> Path | None:
    """:func:`recipe_path`, or None when there is no cache directory (the build then warns)."""
    try:
        return recipe_path(name, recipe)
    except OSError:
        return None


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
    def built() -> Any:
        function = build()
        if function.name() != name:
            raise ValueError(f"compiled_recipe: built {function.name()!r}, expected {name!r}")
        return function

    def interpreted(reason: str) -> tuple[Any, None]:
        _warn_once(name, reason)
        return built(), None

    found = _by_recipe(name, _cached_alias(name, recipe), _load, (RuntimeError,),
                       lambda: _compiled(built()), interpreted)
    assert found is not None  # (made() always has a function: the interpreted one at worst)
    return found[0]


def _by_recipe(
    name: str,
    alias: Path | None,
    load: Callable[[str, str], Any],
    broken: tuple[type[BaseException], ...],
    made: Callable[[], tuple[Any, str | None] | None],
    failed: Callable[[str], tuple[Any, str | None] | None],
) -> tuple[Any, str | None] | None:
    """The library cached under the recipe's name ``alias`` (loaded with ``load``) and that
    name; else ``made()`` (loaded, its source-keyed path or None), ``alias`` then made a
    second name of the library.  ``made()`` runs holding the alias's build lock
    (:func:`hgdl.native.building`): of the processes that find the cache cold at once (a
    simulation's worker processes), one builds the CasADi graph and compiles it, and the others
    wait and load its library, or, when its build failed, return ``failed(reason)`` without
    compiling it again (:func:`hgdl.native.once`)."""

    def cached() -> tuple[Any, str | None] | None:
        found = None if alias is None else native.cached(name, str(alias), load, broken)
        return None if found is None else (found, str(alias))

    def make(lock: native.Lock) -> tuple[Any, str | None] | None:
        result = made()
        if result is None or result[1] is None:
            if shutil.which(native.compiler()) is not None:  # (none: each finds that at once)
                lock.fail("its build failed in another process")
        elif alias is not None:
            _alias(result[1], alias)  # (before the lock ends: the next holder finds it)
        return result

    return native.once(alias, cached, make, failed)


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


#: Largest |x| :func:`lane_trig` reduces itself (Cody-Waite with the 33-bit parts of pi/2, exact
#: for a quotient of at most 20 bits); lanes beyond it, infinities and NaN go to libm.
TRIG_BOUND = 2.0**19

_TRIG = """
/* sin and cos of {lanes} lanes at once (fdlibm's __rem_pio2 medium case, always with its second
   round, and its __kernel_sin / __kernel_cos of FreeBSD msun, lane by lane; less than one ulp
   from the exact values, not libm's bits).  Lanes with |x| > TRIG_BOUND or NaN: libm. */
static inline __attribute__((always_inline)) {attribute}void {name}({vector} x, {vector}* s,
                                                                  {vector}* c) {{
  const {vector} invpio2 = {invpio2}, shifter = {shifter}, pio2_1 = {pio2_1},
      pio2_2 = {pio2_2}, pio2_2t = {pio2_2t}, half = {half}, one = {one},
      four = {four}, quarter = {quarter}, bound = {bound},
      S1 = {S1}, S2 = {S2}, S3 = {S3}, S4 = {S4}, S5 = {S5}, S6 = {S6},
      C1 = {C1}, C2 = {C2}, C3 = {C3}, C4 = {C4}, C5 = {C5}, C6 = {C6};
  const {mask} sign = ({mask}){negative_zero};
  const {vector} fn = (x * invpio2 + shifter) - shifter;  /* x / (pi/2) to nearest */
  const {vector} r0 = x - fn * pio2_1;
  const {vector} w0 = fn * pio2_2;
  const {vector} r = r0 - w0;
  const {vector} w = fn * pio2_2t - ((r0 - r) - w0);
  const {vector} y0 = r - w;
  const {vector} y1 = (r - y0) - w;
  const {vector} z = y0 * y0, zz = z * z;
  const {vector} rs = S2 + z * (S3 + z * S4) + z * zz * (S5 + z * S6);
  const {vector} v = z * y0;
  const {vector} ks = y0 - ((z * (half * y1 - v * rs) - y1) - v * S1);
  const {vector} rc = z * (C1 + z * (C2 + z * C3)) + zz * zz * (C4 + z * (C5 + z * C6));
  const {vector} hz = half * z, wc = one - hz;
  const {vector} kc = wc + (((one - wc) - hz) + (z * rc - y0 * y1));
  /* the quadrant n mod 4 from q = fn - 4 round(fn / 4), in {{-2, -1, 0, 1, 2}} (exact) */
  const {vector} q = fn - four * ((fn * quarter + shifter) - shifter);
  const {mask} odd = (q == one) | (q == -one);
  const {mask} sin_negative = (q < -half) | (q > one + half);
  const {mask} cos_negative = (q > half) | (q < -(one + half));
  const {mask} bits_s = (odd & ({mask})kc) | (~odd & ({mask})ks);
  const {mask} bits_c = (odd & ({mask})ks) | (~odd & ({mask})kc);
  const {mask} inside = ({vector})(({mask})x & ~sign) <= bound;
  int j;
  *s = ({vector})(bits_s ^ (sin_negative & sign));
  *c = ({vector})(bits_c ^ (cos_negative & sign));
  if (__builtin_expect(({every_lane_inside}) == 0, 0)) {{
    for (j = 0; j < {lanes}; ++j) {{
      if (!inside[j]) {{
        (*s)[j] = sin(x[j]);
        (*c)[j] = cos(x[j]);
      }}
    }}
  }}
}}
"""

#: fdlibm's constants, as C hexadecimal literals
_TRIG_CONSTANTS = {
    "invpio2": "0x1.45F306DC9C883p-1", "shifter": "0x1.8p52", "pio2_1": "0x1.921FB544p0",
    "pio2_2": "0x1.0B4611A6p-34", "pio2_2t": "0x1.3198A2E037073p-69",
    "half": "0x1p-1", "one": "0x1p0", "four": "0x1p2", "quarter": "0x1p-2",
    "S1": "-0x1.5555555555549p-3", "S2": "0x1.111111110F8A6p-7", "S3": "-0x1.A01A019C161D5p-13",
    "S4": "0x1.71DE357B1FE7Dp-19", "S5": "-0x1.AE5E68A2B9CEBp-26", "S6": "0x1.5D93A5ACFD57Cp-33",
    "C1": "0x1.555555555554Cp-5", "C2": "-0x1.6C16C16C15177p-10", "C3": "0x1.A01A019CB159p-16",
    "C4": "-0x1.27E4F809C52ADp-22", "C5": "0x1.1EE9EBDB4B1C4p-29", "C6": "-0x1.8FAE9BE8838D4p-37",
    "negative_zero": "-0x0p0", "bound": TRIG_BOUND.hex(),
}


def lane_trig(lanes: int = LANES) -> str:
    """C of ``static void sincos_<type>(T x, T* s, T* c)``: the sine and cosine of every lane
    of ``x`` (T = :func:`lane_type`), the same operations in every lane and at every width, so a
    lane's result depends on its own argument only; within one ulp of the exact values (not
    libm's bits: lanes beyond :data:`TRIG_BOUND` and NaN only go through libm).  Needs
    :func:`lane_prelude`."""
    vector = lane_type(lanes)
    mask = f"{vector}_mask"

    def splat(value: str) -> str:
        return f"({vector}){{{', '.join([value] * lanes)}}}"

    return _TRIG.format(
        lanes=lanes, vector=vector, mask=mask, name=f"sincos_{vector}",
        attribute=lane_attribute(lanes),
        every_lane_inside=" & ".join(f"inside[{j}]" for j in range(lanes)),
        **{k: splat(v) for k, v in _TRIG_CONSTANTS.items()})


def lane_source(
    function: Any, name: str, lanes: int = LANES, trig: str = "libm"
) -> str:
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

    ``trig="lanes"`` computes ``sin`` and ``cos`` by :func:`lane_trig` instead (whose source must
    come before it), all lanes at once and each sine with the cosine of the same argument in
    one call where both are taken: within one ulp of libm, not its bits (:func:`lane_trig`).

    Raises:
        ValueError: the function uses an operation this emitter does not know.
    """
    import casadi

    vector = lane_type(lanes)
    mask = f"{vector}_mask"
    ops = {getattr(casadi, op): op for op in dir(casadi) if op.startswith("OP_")}
    header = [f"static {lane_attribute(lanes)}void {name}(const {vector}* const* arg, "
              f"{vector}* const* res) {{"]
    width = int(function.sz_w())
    header += [f"  {vector} w{i};" for i in range(width)]
    zero = f"({vector}){{{', '.join(['0.'] * lanes)}}}"
    one = f"({vector}){{{', '.join(['1.'] * lanes)}}}"
    if trig not in ("libm", "lanes"):
        raise ValueError(f"lane_source: trig must be 'libm' or 'lanes', got {trig!r}")
    declared: list[str] = []  # the spare results of sincos calls
    pending: dict[tuple[int, str], str] = {}  # (w index, "sin" | "cos") -> its spare result
    lines: list[str] = []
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
        elif op in ("OP_SIN", "OP_COS") and trig == "lanes":
            a, kind = inputs[0], op[3:].lower()
            if (a, kind) in pending:  # the partner of an earlier sincos of the same w{a}
                lines.append(f"  w{outputs[0]} = {pending.pop((a, kind))};")
            else:
                spare = f"t{k}"
                declared.append(f"  {vector} {spare};")
                out = (f"&w{outputs[0]}, &{spare}" if kind == "sin"
                       else f"&{spare}, &w{outputs[0]}")
                lines.append(f"  sincos_{vector}(w{a}, {out});")
                pending[(a, "cos" if kind == "sin" else "sin")] = spare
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
        if op != "OP_OUTPUT":  # w{outputs[0]} overwritten: a pending partner is no longer it
            pending.pop((outputs[0], "sin"), None)
            pending.pop((outputs[0], "cos"), None)
    return "\n".join(header + declared + lines + ["}"]) + "\n"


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
    load: Callable[[str, str], Any],
    broken: tuple[type[BaseException], ...],
    *,
    warn_missing: bool = True,
    flags: tuple[str, ...] = FLAGS,
) -> tuple[Any, str] | None:
    """A shared library built from C ``source()`` in the cache, loaded with ``load(name,
    path)``, found by ``recipe`` on a warm cache without calling ``source`` (keys and atomicity
    as :func:`compiled_recipe`; an entry ``load`` refuses with one of ``broken`` is deleted and
    built again, :func:`hgdl.native.library`).  ``flags``: the compiler's (part of both keys).

    Returns:
        (loaded, path), or None when it cannot be built (no C compiler, or the build failed; a
        one-time ``RuntimeWarning`` says so - for a missing compiler only if ``warn_missing``,
        so that a caller whose fallback warns itself gives one warning).
    """
    def warn(why: str) -> bool:
        if warn_missing or not why.startswith("no C compiler"):
            return native.warn_once(f"c:{name}", f"hgdl: cannot compile {name!r} to C ({why})")
        return False

    def made() -> tuple[Any, str] | None:
        return native.library(name, source(), load, broken, warn, flags=flags,
                              extra=(casadi_version(),))

    alias = _cached_alias(name, recipe + b"\0" + " ".join(flags).encode())

    def failed(reason: str) -> None:
        warn(reason)

    found = _by_recipe(name, alias, load, broken, made, failed)
    return None if found is None or found[1] is None else (found[0], found[1])


def _alias(library: str, alias: Path) -> None:
    """Make ``alias`` a second name of ``library`` atomically (hard link, else a copy)."""
    temporary = Path(native.temporary_name(alias))  # (a killed process's: native.clear_stale)
    try:
        temporary.unlink(missing_ok=True)
        try:
            os.link(library, temporary)
        except OSError:
            shutil.copyfile(library, temporary)
        os.replace(temporary, alias)
    except OSError:  # the cache stays usable through the source-keyed entry
        temporary.unlink(missing_ok=True)
