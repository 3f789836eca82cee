"""The generated-code cache (hgdl.plants.codegen)."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import casadi
import numpy as np
import pytest

from hgdl import native
from hgdl.plants import codegen


def _function(name: str, power: int = 2) -> casadi.Function:
    x = casadi.SX.sym("x", 3)
    return casadi.Function(name, [x], [casadi.sin(x) ** power + x[0] * x[2]])


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setattr(native, "_WARNED", set())
    return tmp_path / "cache"


def _value(function: casadi.Function) -> np.ndarray:
    return np.array(function([0.1, -0.7, 2.0])).ravel()


def test_compiled_function_is_cached_and_agrees(cache: Path) -> None:
    f = _function("cg_agree")
    g = codegen.compiled(f)
    assert g.is_a("External")
    path = codegen.library_path(f)
    assert path.parent == cache and path.name.startswith("cg_agree-") and path.exists()
    np.testing.assert_allclose(_value(g), _value(f), rtol=1e-15)
    assert [p.name for p in cache.iterdir()] == [path.name]  # no build directory left behind


def test_warm_cache_does_not_rebuild(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    f = _function("cg_warm")
    codegen.compiled(f)

    def no_build(*args: object) -> None:
        raise AssertionError("rebuilt a cached entry")

    monkeypatch.setattr(native, "build", no_build)
    assert codegen.compiled(f).is_a("External")


def test_key_depends_on_source_and_compiler(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    first = codegen.library_path(_function("cg_key", 2))
    assert codegen.library_path(_function("cg_key", 3)) != first
    monkeypatch.setenv("CC", "cc")
    assert codegen.library_path(_function("cg_key", 2)) != first


def test_broken_entry_is_rebuilt(cache: Path) -> None:
    f = _function("cg_broken")
    path = codegen.library_path(f)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"not a shared library")
    g = codegen.compiled(f)
    assert g.is_a("External")
    assert path.stat().st_size > 1000
    np.testing.assert_allclose(_value(g), _value(f), rtol=1e-15)


def test_no_compiler_falls_back_and_warns_once(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CC", str(cache / "no-such-compiler"))
    f = _function("cg_nocc")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = codegen.compiled(f)
        second = codegen.compiled(f)
    messages = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert len(messages) == 1 and "interpreted" in messages[0] and "cg_nocc" in messages[0]
    assert first is f and second is f
    np.testing.assert_allclose(_value(first), _value(f), rtol=0)


def test_failing_compiler_falls_back(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CC", "false")  # exists, always fails
    f = _function("cg_false")
    with pytest.warns(RuntimeWarning, match="false failed"):
        assert codegen.compiled(f) is f
    assert not any(cache.glob("*.so"))


def test_concurrent_builds_do_not_corrupt_the_cache(cache: Path) -> None:
    script = (
        "import casadi, numpy\n"
        "from hgdl.plants import codegen\n"
        "x = casadi.SX.sym('x', 3)\n"
        "f = casadi.Function('cg_race', [x], [casadi.sin(x) ** 2 + x[0] * x[2]])\n"
        "g = codegen.compiled(f)\n"
        "assert g.is_a('External'), g\n"
        "print(float(g([0.1, -0.7, 2.0])[0]))\n"
    )
    processes = [
        subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
        for _ in range(3)
    ]
    outputs = [p.communicate(timeout=60)[0] for p in processes]
    assert all(p.returncode == 0 for p in processes)
    assert len(set(outputs)) == 1
    assert len(list(cache.glob("cg_race-*.so"))) == 1
    assert not any(cache.glob(".build-*"))


def test_recipe_entry_loads_without_building(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    built: list[str] = []

    def build() -> casadi.Function:
        built.append("x")
        return _function("cg_recipe")

    first = codegen.compiled_recipe("cg_recipe", b"recipe 1", build)
    assert first.is_a("External") and built == ["x"]
    alias = codegen.recipe_path("cg_recipe", b"recipe 1")
    assert alias.exists() and alias.name.startswith("cg_recipe-r")
    # the alias is a second name of the source-keyed library, not another build
    assert alias.read_bytes() == codegen.library_path(_function("cg_recipe")).read_bytes()
    monkeypatch.setattr(native, "build", lambda *args: pytest.fail("rebuilt"))
    second = codegen.compiled_recipe("cg_recipe", b"recipe 1", build)
    assert built == ["x"]  # warm cache: the function was not built again
    np.testing.assert_array_equal(_value(second), _value(first))
    assert codegen.recipe_path("cg_recipe", b"recipe 2") != alias


def test_recipe_must_name_the_built_function(cache: Path) -> None:
    with pytest.raises(ValueError, match="expected 'other'"):
        codegen.compiled_recipe("other", b"r", lambda: _function("cg_named"))


def test_recipe_without_compiler_falls_back(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CC", str(cache / "no-such-compiler"))
    f = _function("cg_recipe_nocc")
    with pytest.warns(RuntimeWarning, match="interpreted"):
        assert codegen.compiled_recipe("cg_recipe_nocc", b"r", lambda: f) is f
    assert not list(cache.glob("*.so"))


def _trig_library(cache: Path) -> tuple[object, tuple[int, ...]]:
    """lane_trig of every width, applied to arrays, and libm's sin and cos, in one library."""
    import ctypes

    widths = (2, 4, 8)
    parts = [codegen.lane_prelude(widths)]
    for lanes in widths:
        vector = codegen.lane_type(lanes)
        parts += [codegen.lane_trig(lanes), f"""
{codegen.lane_attribute(lanes)}void apply{lanes}(long long n, const double* x, double* s,
                                               double* c) {{
  long long i;
  for (i = 0; i + {lanes} <= n; i += {lanes}) {{
    {vector} v, a, b;
    __builtin_memcpy(&v, x + i, sizeof v);
    sincos_{vector}(v, &a, &b);
    __builtin_memcpy(s + i, &a, sizeof a);
    __builtin_memcpy(c + i, &b, sizeof b);
  }}
}}
"""]
    parts.append("""
int runnable(void) {
  int w = 1 << 2;
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx")) w |= 1 << 4;
  if (__builtin_cpu_supports("avx512f")) w |= 1 << 8;
  return w;
}
void libm(long long n, const double* x, double* s, double* c) {
  long long i;
  for (i = 0; i < n; ++i) { s[i] = sin(x[i]); c[i] = cos(x[i]); }
}
""")
    found = codegen.source_library("lane_trig_test", b"test", lambda: "".join(parts),
                                   lambda _n, p: ctypes.CDLL(str(p)), (OSError,),
                                   flags=(*codegen.FLAGS, "-ffp-contract=off"))
    if found is None:
        pytest.skip("no C compiler")
    library = found[0]
    library.runnable.restype = ctypes.c_int
    mask = int(library.runnable())
    return library, tuple(w for w in widths if mask & (1 << w))


def _apply(function: object, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    import ctypes

    s, c = np.empty_like(x), np.empty_like(x)
    function.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 3  # type: ignore[attr-defined]
    function(len(x), x.ctypes.data, s.ctypes.data, c.ctypes.data)  # type: ignore[operator]
    return s, c


def _ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance in units in the last place (ordered bit patterns; +0 and -0 are 0 apart)."""
    def ordered(v: np.ndarray) -> np.ndarray:
        bits = v.view(np.int64)
        return np.where(bits < 0, np.int64(-2**63) - bits, bits)

    return np.abs(ordered(a) - ordered(b))


def test_lane_trig_is_within_one_ulp_of_libm_at_every_width(cache: Path) -> None:
    # fdlibm's reduction and kernels are accurate to < 1 ulp, as is glibc's sin / cos: the two
    # differ by at most one ulp.  Every width performs the same operations lane by lane: the
    # same bits.  Beyond TRIG_BOUND, infinities and NaN go to libm itself.
    library, widths = _trig_library(cache)
    rng = np.random.default_rng(0)
    x = np.concatenate([
        rng.uniform(-10.0, 10.0, 200_000), rng.uniform(-1e-3, 1e-3, 8_000),
        rng.uniform(-codegen.TRIG_BOUND, codegen.TRIG_BOUND, 8_000),
        np.arange(-64, 64) * (np.pi / 4),
        [0.0, -0.0, 5e-324, 1e-300, np.pi / 2, codegen.TRIG_BOUND, -codegen.TRIG_BOUND,
         np.nextafter(codegen.TRIG_BOUND, np.inf), 1e6, -3e300, np.inf, -np.inf, np.nan, 1.0,
         2.0, 3.0]])
    assert len(x) % 8 == 0
    sin, cos = _apply(library.libm, x)  # type: ignore[attr-defined]
    finite = np.isfinite(x)
    first = None
    for lanes in widths:
        s, c = _apply(getattr(library, f"apply{lanes}"), x)
        assert _ulps(s[finite], sin[finite]).max() <= 1
        assert _ulps(c[finite], cos[finite]).max() <= 1
        beyond = ~(np.abs(x) <= codegen.TRIG_BOUND)
        np.testing.assert_array_equal(s[beyond], sin[beyond])  # libm's, NaN included
        np.testing.assert_array_equal(c[beyond], cos[beyond])
        zero = x == 0.0
        np.testing.assert_array_equal(s[zero].view(np.int64), x[zero].view(np.int64))  # +-0
        assert np.all(c[zero] == 1.0)
        if first is None:
            first = (s.view(np.int64), c.view(np.int64))
        else:
            np.testing.assert_array_equal(s.view(np.int64), first[0])
            np.testing.assert_array_equal(c.view(np.int64), first[1])


def test_lane_source_pairs_sine_and_cosine_of_one_argument() -> None:
    x = casadi.SX.sym("x", 2)
    f = casadi.Function("f", [x], [casadi.vertcat(casadi.sin(x[0]) * casadi.cos(x[0]),
                                                  casadi.cos(x[1]))])
    source = codegen.lane_source(f, "f", trig="lanes")
    assert source.count("sincos_lanes(") == 2  # x[0]'s pair in one call, x[1]'s cosine alone
    assert "sin(" not in source.replace("sincos_lanes(", "")
    with pytest.raises(ValueError, match="trig"):
        codegen.lane_source(f, "f", trig="fast")


def test_casadi_version_is_the_imported_modules() -> None:
    assert codegen.casadi_version() == casadi.CasadiMeta.version()


def test_casadi_version_is_read_without_importing_casadi() -> None:
    code = ("import sys\nfrom hgdl.plants import codegen\n"
            "v = codegen.casadi_version()\nprint(v, 'casadi' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == [casadi.CasadiMeta.version(), "False"]


def _fake_casadi(site: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Make ``importlib.util.find_spec("casadi")`` find a package in ``site``."""
    import importlib.util

    (site / "casadi").mkdir()
    (site / "casadi" / "__init__.py").write_text("")
    real = importlib.util.find_spec

    def find_spec(name: str, *args: object) -> object:
        if name == "casadi":
            return importlib.util.spec_from_file_location("casadi", site / "casadi" / "__init__.py")
        return real(name, *args)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    codegen.casadi_version.cache_clear()


def test_casadi_version_is_read_from_the_dist_info_beside_the_package(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    _fake_casadi(tmp_path, monkeypatch)
    (tmp_path / "casadi-9.1.dist-info").mkdir()
    (tmp_path / "casadi-9.1.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: casadi\nVersion: 9.1.post2\n\nVersion: no\n")
    try:
        assert codegen.casadi_version() == "9.1.post2"
    finally:
        codegen.casadi_version.cache_clear()


@pytest.mark.parametrize("copies", [0, 2])
def test_casadi_version_without_one_dist_info_is_the_imported_modules(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path, copies: int) -> None:
    _fake_casadi(tmp_path, monkeypatch)
    for i in range(copies):
        (tmp_path / f"casadi-9.{i}.dist-info").mkdir()
        (tmp_path / f"casadi-9.{i}.dist-info" / "METADATA").write_text(f"Version: 9.{i}\n")
    try:
        assert codegen.casadi_version() == casadi.CasadiMeta.version()
    finally:
        codegen.casadi_version.cache_clear()
