"""A brand-new machine and hostile environments, each command in a subprocess with real caches
and real compilers: no cache yet, no home directory, a cache that cannot be written, no C
compiler, two processes building the same library at once, truncated cache entries, an ASCII
locale with non-ASCII text and file names, standard input closed.  Each ends in success with
the results of a normal environment, or in one line and a documented exit code (docs/cli.md),
never a traceback."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hgdl import native

ROOT = Path(__file__).resolve().parents[2]
INSPECTION = ROOT / "examples" / "inspection.hgd"
FOUR = ROOT / "examples" / "four_algorithms.hgd"
SIMULATE = ["simulate", str(INSPECTION), "--runs", "20", "--iterations", "30", "--quiet"]

#: Python started with no home directory at all: HOME unset (below) and no password entry.
_NO_PASSWORD_ENTRY = """
import pwd
def _missing(uid):
    raise KeyError(f"getpwuid(): uid not found: {uid}")
pwd.getpwuid = _missing
"""


def _environment(env: dict[str, str | None]) -> dict[str, str]:
    """This process's environment without hgdl's own settings, changed by ``env`` (None:
    unset)."""
    full = dict(os.environ, PYTHONPATH=str(ROOT))
    for name in ("HGDL_CACHE_DIR", "HGDL_KERNEL", "MPLCONFIGDIR"):
        full.pop(name, None)
    for name, value in env.items():
        if value is None:
            full.pop(name, None)
        else:
            full[name] = value
    return full


def _hgdl(args: list[str], env: dict[str, str | None], cwd: Path | None = None,
          stdin: int | None = subprocess.DEVNULL, timeout: float = 120,
          ) -> subprocess.CompletedProcess[str]:
    """``python -m hgdl ARGS`` with the environment changed by ``env`` (None: unset)."""
    full = _environment(env)
    done = subprocess.run([sys.executable, "-m", "hgdl", *args], env=full, cwd=cwd or ROOT,
                          capture_output=True, text=True, timeout=timeout, stdin=stdin,
                          errors="replace")
    assert "Traceback" not in done.stderr, done.stderr
    return done


def _results(path: Path) -> dict[str, object]:
    """A results file without the one field that differs between identical runs."""
    document = json.loads(path.read_text(encoding="utf-8"))
    document.pop("elapsed_seconds")
    document.pop("file", None)
    return document


#: The tests that need the C compiler to build something (skipped without it).
needs_cc = pytest.mark.skipif(shutil.which(native.compiler()) is None, reason="no C compiler")


@pytest.fixture(scope="module")
def warm(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache that the inspection machine's simulation filled (parse tables; the kernel and
    the spread reduction where there is a compiler), built once for the module: copied with
    :func:`_warm_copy` where a cold cache is not the point of a test."""
    cache = tmp_path_factory.mktemp("warm") / "cache"
    done = _hgdl([*SIMULATE], {"HGDL_CACHE_DIR": str(cache), "HGDL_KERNEL": "1"})
    assert done.returncode == 0, done.stderr
    return cache


def _warm_copy(warm: Path, where: Path) -> Path:
    shutil.copytree(warm, where)
    return where


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory, warm: Path) -> dict[str, object]:
    """The inspection machine's results in an ordinary environment (numpy's task runs)."""
    folder = tmp_path_factory.mktemp("reference")
    out = folder / "r.json"
    done = _hgdl([*SIMULATE, "--out", str(out)],
                 {"HGDL_CACHE_DIR": str(_warm_copy(warm, folder / "cache")), "HGDL_KERNEL": "0"})
    assert done.returncode == 0, done.stderr
    return _results(out)


def _warnings(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("hgdl: cannot compile")]


@needs_cc
def test_an_empty_home_and_temporary_folder_write_every_cache(tmp_path: Path, reference) -> None:
    home, temporary = tmp_path / "home", tmp_path / "tmp"
    home.mkdir()
    temporary.mkdir()
    env = {"HOME": str(home), "TMPDIR": str(temporary), "HGDL_KERNEL": "1"}
    assert _hgdl(["check", str(INSPECTION)], env).returncode == 0
    out = tmp_path / "r.json"
    done = _hgdl([*SIMULATE, "--out", str(out), "--csv", str(tmp_path / "csv"),
                  "--plot", str(tmp_path / "r.png")], env)
    assert done.returncode == 0, done.stderr
    assert _warnings(done.stderr) == []
    assert _results(out) == reference
    cache = home / ".cache" / "hgdl"
    assert list((cache / "grammar").glob("*.marshal"))
    assert [p.name for p in cache.glob("hlsa_kernel-*.so")]
    assert (tmp_path / "r.png").stat().st_size > 0  # matplotlib without MPLCONFIGDIR


def test_no_home_directory_runs_without_a_cache(tmp_path: Path, reference) -> None:
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(_NO_PASSWORD_ENTRY)
    env = {"HOME": None, "HGDL_KERNEL": "1",
           "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])}
    assert _hgdl(["check", str(INSPECTION)], env).returncode == 0
    out = tmp_path / "r.json"
    done = _hgdl([*SIMULATE, "--out", str(out)], env)
    assert done.returncode == 0, done.stderr  # was RuntimeError: Could not determine home ...
    assert _warnings(done.stderr) == [
        "hgdl: cannot compile the simulation kernel (no cache directory (no home directory); "
        "set HGDL_CACHE_DIR); simulating with numpy (same results, slower)"]
    assert _results(out) == reference


@needs_cc
@pytest.mark.parametrize("where", ["a file", "under a file"])
def test_a_cache_directory_that_cannot_be_written(tmp_path: Path, reference, where) -> None:
    blocker = tmp_path / "cache"
    blocker.write_text("not a folder")
    cache = blocker if where == "a file" else blocker / "hgdl"
    out = tmp_path / "r.json"
    done = _hgdl([*SIMULATE, "--out", str(out)],
                 {"HGDL_CACHE_DIR": str(cache), "HGDL_KERNEL": "1"})
    assert done.returncode == 0, done.stderr
    assert _warnings(done.stderr) == [
        f"hgdl: cannot compile the simulation kernel (cannot write the cache directory {cache}: "
        "not a directory); simulating with numpy (same results, slower)"]
    assert _results(out) == reference
    assert blocker.read_text() == "not a folder"


def test_no_c_compiler_falls_back_to_numpy_with_one_warning(tmp_path: Path, reference) -> None:
    out = tmp_path / "r.json"
    missing = str(tmp_path / "no-such-cc")
    done = _hgdl([*SIMULATE, "--out", str(out)],
                 {"HGDL_CACHE_DIR": str(tmp_path / "cache"), "HGDL_KERNEL": "1", "CC": missing})
    assert done.returncode == 0, done.stderr
    assert _warnings(done.stderr) == [
        f"hgdl: cannot compile the simulation kernel (no C compiler {missing!r}); "
        "simulating with numpy (same results, slower)"]
    assert _results(out) == reference


@needs_cc
def test_two_processes_building_on_an_empty_cache_both_succeed(tmp_path: Path,
                                                                reference) -> None:
    """Both processes need the same libraries at once: the compiler is a script that waits
    1.5 s before compiling, so the second process asks for each library while the first builds
    it; it waits for that build (the entry's lock) and loads the library: each is compiled
    once, the builds never overlap (checked from the compiler's log)."""
    cache = tmp_path / "cache"
    log = tmp_path / "builds.log"
    slow_cc = tmp_path / "slow-cc"
    slow_cc.write_text(f'#!/bin/sh\necho "start $$ $(date +%s.%N)" >> {log}\nsleep 1.5\n'
                       f'{shutil.which(native.compiler())} "$@"; done=$?\n'
                       f'echo "end $$ $(date +%s.%N)" >> {log}\nexit $done\n')
    slow_cc.chmod(0o755)
    full = _environment({"HGDL_CACHE_DIR": str(cache), "HGDL_KERNEL": "1", "CC": str(slow_cc)})
    outs = [tmp_path / f"r{i}.json" for i in range(2)]
    started = [subprocess.Popen([sys.executable, "-m", "hgdl", *SIMULATE, "--out", str(out)],
                                env=full, cwd=ROOT, stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
               for out in outs]
    for process in started:
        _, stderr = process.communicate(timeout=120)
        assert process.returncode == 0 and "Traceback" not in stderr, stderr
        assert _warnings(stderr) == []
    assert _results(outs[0]) == _results(outs[1]) == reference
    spans: dict[str, list[float]] = {}
    for line in log.read_text().splitlines():
        _, build, moment = line.split()
        spans.setdefault(build, []).append(float(moment))
    intervals = sorted(spans.values())
    pairs = zip(intervals, intervals[1:], strict=False)
    assert all(earlier[1] <= later[0] for earlier, later in pairs), intervals  # one at a time
    built = list(cache.glob("hlsa_kernel-*.so"))
    assert len(built) == 1 and native.intact(built[0])
    libraries = [p for p in cache.glob("*.so") if not re.search(r"-r[0-9a-f]+\.so$", p.name)]
    assert len(intervals) == len(libraries), intervals  # each library once (not its aliases)
    assert [p.name for p in cache.iterdir() if p.name.startswith(".")] == []  # no build, lock


@needs_cc
def test_truncated_cache_entries_are_rebuilt(tmp_path: Path, reference, warm: Path) -> None:
    cache = _warm_copy(warm, tmp_path / "cache")
    env = {"HGDL_CACHE_DIR": str(cache), "HGDL_KERNEL": "1"}
    out = tmp_path / "r.json"
    (kernel,) = cache.glob("hlsa_kernel-*.so")
    (tables,) = (cache / "grammar").glob("*.marshal")
    size, table_size = kernel.stat().st_size, tables.stat().st_size
    kernel.write_bytes(kernel.read_bytes()[:4096])  # loading it killed the process (SIGBUS)
    tables.write_bytes(tables.read_bytes()[:100])
    done = _hgdl([*SIMULATE, "--out", str(out)], env)
    assert done.returncode == 0, done.stderr
    assert _warnings(done.stderr) == []
    assert _results(out) == reference
    assert kernel.stat().st_size == size and native.intact(kernel)
    assert _hgdl(["check", str(INSPECTION)], env).returncode == 0
    assert tables.stat().st_size == table_size


@needs_cc
def test_intact_finds_a_library_cut_anywhere(tmp_path: Path) -> None:
    elf = tmp_path / "whole.so"
    native.build("int answer(void) { return 42; }\n", native.compiler(), elf)
    data = elf.read_bytes()
    assert native.intact(elf)
    for cut in (4, 63, 64, 200, len(data) // 2, len(data) - 1):
        part = tmp_path / f"cut{cut}.so"
        part.write_bytes(data[:cut])
        assert not native.intact(part), cut
    other = tmp_path / "other.so"
    other.write_bytes(b"\xcf\xfa\xed\xfe" + bytes(100))  # not ELF: left to the loader
    assert native.intact(other)


def _handmade_elf(bits: int, order: str) -> bytes:
    """An ELF shared object of ``bits`` (32, 64) and byte ``order`` ("<", ">"): its header, one
    loadable segment spanning the whole file, and 200 bytes of content."""
    import struct

    word = "I" if bits == 32 else "Q"
    header_size, entry_size = (52, 32) if bits == 32 else (64, 56)
    total = header_size + entry_size + 200
    ident = b"\x7fELF" + bytes([bits // 32, 1 if order == "<" else 2, 1]) + bytes(9)
    header = ident + struct.pack(f"{order}HHI{word}{word}{word}IHHHHHH", 3, 0, 1, 0,
                                 header_size, 0, 0, header_size, entry_size, 1, 0, 0, 0)
    if bits == 32:  # p_type, p_offset, p_vaddr, p_paddr, p_filesz, p_memsz, p_flags, p_align
        segment = struct.pack(f"{order}IIIIIIII", 1, 0, 0, 0, total, total, 5, 4096)
    else:  # p_type, p_flags, p_offset, p_vaddr, p_paddr, p_filesz, p_memsz, p_align
        segment = struct.pack(f"{order}IIQQQQQQ", 1, 5, 0, 0, 0, total, total, 4096)
    data = header + segment + bytes(200)
    assert len(header) == header_size and len(data) == total
    return data


@pytest.mark.parametrize(("bits", "order"), [(32, "<"), (32, ">"), (64, ">")])
def test_intact_reads_32_bit_and_big_endian_headers(tmp_path: Path, bits: int,
                                                    order: str) -> None:
    data = _handmade_elf(bits, order)
    whole = tmp_path / "whole.so"
    whole.write_bytes(data)
    assert native.intact(whole)
    header_size = 52 if bits == 32 else 64
    for cut in (4, header_size - 1, header_size + 10, len(data) - 100, len(data) - 1):
        part = tmp_path / f"cut{cut}.so"
        part.write_bytes(data[:cut])
        assert not native.intact(part), cut


def test_an_ascii_locale_with_non_ascii_text_and_file_names(tmp_path: Path, warm: Path) -> None:
    folder = tmp_path / "dir é ü"
    folder.mkdir()
    text = FOUR.read_text(encoding="utf-8").replace(
        '"A four-algorithm learning automaton (thesis section 6.2.3)"',
        '"Lernautomat für vier Algorithmen — 6.2.3"')
    machine = folder / "vier ä.hgd"
    machine.write_text(text, encoding="utf-8")
    env = {"LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONIOENCODING": None,
           "HGDL_CACHE_DIR": str(_warm_copy(warm, tmp_path / "cache ä"))}
    done = _hgdl(["check", str(machine)], env)
    assert done.returncode == 0, done.stderr  # was UnicodeEncodeError
    assert "Lernautomat f\\xfcr vier Algorithmen \\u2014 6.2.3" in done.stdout
    exported = folder / "export ü.prism"
    done = _hgdl(["export", str(machine), "--to", "prism", "-o", str(exported)], env)
    assert done.returncode == 0, done.stderr  # was UnicodeEncodeError (surrogates)
    assert str(machine).encode("utf-8") in exported.read_bytes()
    out = folder / "r ü.json"
    done = _hgdl(["simulate", str(machine), "--runs", "2", "--iterations", "5", "--quiet",
                  "--out", str(out), "--csv", str(folder / "csv ü")], env)
    assert done.returncode == 0, done.stderr
    document = json.loads(out.read_text(encoding="utf-8"))
    assert document["machine"] == "four_algorithms"
    assert f"hgdl: wrote {out}" in done.stderr  # the name's own bytes, not \udcc3 escapes
    assert sys.getfilesystemencoding() == "utf-8"  # this process: the name is its text
    assert document["file"] == str(machine)  # as under a UTF-8 locale, not \udcc3\udca4
    read_back = subprocess.run(  # the machine found again from that text, under that locale
        [sys.executable, "-c", "import sys; from hgdl.machine import load_results; "
         "print(load_results(sys.argv[1]).runs)", str(out)],
        env=_environment(env), cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert read_back.returncode == 0 and read_back.stdout == "2\n", read_back.stderr


def test_standard_input_closed(tmp_path: Path, warm: Path) -> None:
    env: dict[str, str | None] = {"HGDL_CACHE_DIR": str(_warm_copy(warm, tmp_path / "cache"))}
    code = ("import os, subprocess, sys; os.close(0); "  # the child starts with fd 0 closed
            "sys.exit(subprocess.run(sys.argv[1:], stdin=None).returncode)")
    full = _environment(env)
    for args, expected in ((["check", str(INSPECTION)], 0), (["lsp"], 2)):
        done = subprocess.run([sys.executable, "-c", code, sys.executable, "-m", "hgdl", *args],
                              env=full, cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert "Traceback" not in done.stderr, done.stderr
        assert done.returncode == expected, (args, done.stderr)
        if expected == 2:
            assert done.stderr.strip() == "hgdl lsp: standard input is closed"


@needs_cc
@pytest.mark.slow
def test_robot_on_a_cold_then_truncated_cache(tmp_path: Path) -> None:
    """The robot's e1 CasADi code generated, compiled and cached on a cold cache; a truncated
    artefact then rebuilt; the results the same each time."""
    robot = ROOT / "examples" / "robot.hgd"
    cache = tmp_path / "cache"
    env = {"HGDL_CACHE_DIR": str(cache), "HOME": str(tmp_path)}
    args = ["simulate", str(robot), "--runs", "2", "--iterations", "5", "--quiet", "--out"]
    first, second = tmp_path / "a.json", tmp_path / "b.json"
    done = _hgdl([*args, str(first)], env, timeout=600)
    assert done.returncode == 0 and _warnings(done.stderr) == [], done.stderr
    libraries = sorted(cache.glob("e1_*.so"))
    assert libraries
    for library in libraries:
        library.write_bytes(library.read_bytes()[:5000])
    done = _hgdl([*args, str(second)], env, timeout=600)
    assert done.returncode == 0 and _warnings(done.stderr) == [], done.stderr
    assert _results(first) == _results(second)
    assert all(native.intact(p) for p in cache.glob("e1_*.so"))


def test_a_cache_entry_that_cannot_be_searched_or_removed_is_passed_by(
        tmp_path: Path, monkeypatch) -> None:
    """A cache folder without read or write permission: the entry counts as missing (was an
    OSError that the command line reported as standard output failing, exit 2)."""
    entry = tmp_path / "lib-0.so"
    entry.write_bytes(b"\x7fELF")  # cut short: to be removed

    def refused(self: Path, *args: object, **kwargs: object) -> bool:
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "unlink", refused)
    assert native.cached("lib", entry, lambda name, path: path, (OSError,)) is None
    monkeypatch.setattr(Path, "exists", refused)
    assert native.cached("lib", entry, lambda name, path: path, (OSError,)) is None


def test_an_entry_that_cannot_be_read_is_missing_but_kept(tmp_path: Path, monkeypatch) -> None:
    """An OSError while reading an entry (EACCES on another user's 0600 file, ENOENT in a race)
    says nothing of its content: the entry counts as missing and is not removed."""
    entry = tmp_path / "lib-0.so"
    entry.write_bytes(b"\x7fELF")
    with pytest.raises(FileNotFoundError):
        native.intact(tmp_path / "gone.so")

    def refused(path: object) -> bool:
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(native, "intact", refused)
    assert native.cached("lib", str(entry), lambda name, path: path, (OSError,)) is None
    assert entry.read_bytes() == b"\x7fELF"


def test_no_home_directory_escaping_a_caller_is_said_as_itself(monkeypatch, capsys) -> None:
    """No cache folder is an OSError (callers pass it by) that, if it escapes, the command line
    reports as itself, exit 2 - not as standard output failing."""
    from hgdl.cli import main as cli
    from hgdl.files import NoCacheFolder

    monkeypatch.delenv("HGDL_CACHE_DIR", raising=False)
    monkeypatch.setattr(os.path, "expanduser", lambda path: path)  # no home directory
    with pytest.raises(NoCacheFolder) as raised:
        native.entry("lib", "int x;\n")
    assert isinstance(raised.value, OSError)

    def escaping(*args: object, **kwargs: object) -> object:
        return native.entry("lib", "int x;\n")

    monkeypatch.setattr(cli, "build_parser", escaping)  # where a command's own code runs
    assert cli._guarded(["check"]) == 2
    assert capsys.readouterr().err == f"hgdl: {native.NO_HOME}\n"


def _as_another_user() -> list[str] | None:
    """The prefix that runs a command as a user other than root (None: not possible here)."""
    import shutil

    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        return None
    return ["setpriv", "--reuid", "65534", "--regid", "65534", "--clear-groups"]


@needs_cc
def test_a_read_only_cache_with_a_truncated_entry(tmp_path: Path, reference,
                                                  monkeypatch) -> None:
    prefix = _as_another_user()
    if prefix is None:
        pytest.skip("root, and no setpriv to run as another user")
    import tempfile

    probe = subprocess.run([*prefix, sys.executable, "-c", "import hgdl"],
                           env=_environment({}), cwd=ROOT, capture_output=True, timeout=60,
                           stdin=subprocess.DEVNULL)
    if probe.returncode != 0:
        pytest.skip("that user cannot import hgdl here")
    shared = Path(tempfile.mkdtemp(prefix="hgdl-readonly-"))  # searchable by that user
    try:
        shared.chmod(0o755)
        cache = shared / "cache"
        cache.mkdir()
        full = dict(os.environ, PYTHONPATH=str(ROOT), HGDL_CACHE_DIR=str(cache),
                    HGDL_KERNEL="1")
        subprocess.run([sys.executable, "-m", "hgdl", "check", str(INSPECTION)], env=full,
                       check=True, capture_output=True, timeout=120)
        from hgdl.runtime import kernel

        monkeypatch.setenv("HGDL_CACHE_DIR", str(cache))
        entry = native.entry(kernel._NAME, kernel._C_SOURCE, kernel._FLAGS)
        entry.write_bytes(b"\x7fELF")  # the kernel's very entry, cut short
        for path in (cache, *cache.rglob("*")):
            path.chmod(0o555 if path.is_dir() else 0o444)
        output = shared / "out"
        output.mkdir()
        output.chmod(0o777)
        out = output / "r.json"
        done = subprocess.run([*prefix, sys.executable, "-m", "hgdl", *SIMULATE, "--out",
                               str(out)], env=full, cwd=ROOT, capture_output=True, text=True,
                              timeout=120, stdin=subprocess.DEVNULL)
        assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
        assert _warnings(done.stderr) == [  # the entry kept: a build in the cache is refused
            f"hgdl: cannot compile the simulation kernel (cannot write the cache directory "
            f"{cache}: Permission denied); simulating with numpy (same results, slower)"]
        assert _results(out) == reference
    finally:
        for path in (shared, *shared.rglob("*")):
            path.chmod(0o755)
        import shutil

        shutil.rmtree(shared)


def test_standard_error_closed(tmp_path: Path, warm: Path) -> None:
    """Messages are dropped, the exit codes stand, standard output stays the command's own (was
    exit 1 with worker processes, and errors printed on standard output)."""
    code = "import os, sys; os.close(2); os.execv(sys.argv[1], sys.argv[1:])"
    full = _environment({"HGDL_CACHE_DIR": str(_warm_copy(warm, tmp_path / "cache"))})
    for args, expected in (([*SIMULATE[:2], "--runs", "4", "--iterations", "5", "--timeout",
                             "5", "--quiet"], 0), (["check", str(ROOT / "missing.hgd")], 2)):
        done = subprocess.run([sys.executable, "-c", code, sys.executable, "-m", "hgdl", *args],
                              env=full, cwd=ROOT, capture_output=True, text=True, timeout=120,
                              stdin=subprocess.DEVNULL)
        assert done.returncode == expected, (args, done.stdout)
        assert "missing.hgd" not in done.stdout
        if expected == 0:
            assert done.stdout.startswith("inspection: 4 runs x 5 task runs")


@pytest.mark.parametrize("closed", [(2,), (0, 2)])
def test_standard_error_closed_is_open_for_children_and_takes_no_other_descriptor(
        closed: tuple[int, ...]) -> None:
    """Descriptor 2 reopened on /dev/null is inheritable (``os.open`` makes it not, PEP 446) and
    is ``sys.stderr``'s own: no further descriptor, which could land on a closed 0 or 1."""
    code = f"""if True:
        import os, subprocess, sys
        for fd in {closed}:
            os.close(fd)
        sys.stderr = None  # as Python starts with descriptor 2 closed
        from hgdl.cli.main import _stderr_to_devnull_if_closed
        _stderr_to_devnull_if_closed()
        child = subprocess.run([sys.executable, "-c", "import os; os.fstat(2)"],
                               stdin=subprocess.DEVNULL)
        try:
            os.fstat(0)
            zero = "open"
        except OSError:
            zero = "closed"
        print(sys.stderr.fileno(), child.returncode, zero)
    """
    full = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", code], env=full, cwd=ROOT,
                          stdout=subprocess.PIPE, text=True, timeout=60)
    assert done.returncode == 0
    assert done.stdout.split() == ["2", "0", "closed" if 0 in closed else "open"]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_standard_error_full(tmp_path: Path, warm: Path) -> None:
    """Diagnostics that a full standard error cannot take are dropped; the command's work and
    exit code stand (``simulate --out`` was exit 2, blamed on standard output)."""
    env = _environment({"HGDL_CACHE_DIR": str(_warm_copy(warm, tmp_path / "cache"))})
    out = tmp_path / "r.json"
    for args, expected in (([*SIMULATE[:2], "--runs", "4", "--iterations", "5", "--quiet",
                             "--out", str(out)], 0), (["check", str(ROOT / "missing.hgd")], 2)):
        with open("/dev/full", "w") as full:
            done = subprocess.run([sys.executable, "-m", "hgdl", *args], env=env, cwd=ROOT,
                                  stdout=subprocess.DEVNULL, stderr=full, timeout=120,
                                  stdin=subprocess.DEVNULL)
        assert done.returncode == expected, args
    assert json.loads(out.read_text(encoding="utf-8"))["runs"] == 4
