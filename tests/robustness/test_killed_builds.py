"""What a build killed by SIGKILL leaves in the cache folder is removed by the next build, never
what a live build holds (:func:`hgdl.native.clear_stale`); processes that need the same library
at once compile it once (:func:`hgdl.native.building`)."""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hgdl import native

ROOT = Path(__file__).resolve().parents[2]

needs_cc = pytest.mark.skipif(shutil.which(native.compiler()) is None, reason="no C compiler")

#: a compiler that logs each call (``start PID``), waits for ``release`` to exist, then compiles
SLOW_CC = """#!/bin/sh
echo "start $$" >> {log}
while [ ! -e {release} ]; do sleep 0.01; done
{cc} "$@"
"""

#: a process that builds one library through hgdl.native.library and prints its path
BUILD = """
import sys
from hgdl import native
found = native.library("answer", "int answer(void) {{ return 42; }}\\n",
                       lambda name, path: path, (OSError,), lambda why: print(why) or True)
print(found[1] if found else "none", flush=True)
"""


def _slow_cc(tmp_path: Path) -> tuple[Path, Path, Path]:
    """The slow compiler, its log and the file whose creation lets it compile."""
    log, release = tmp_path / "cc.log", tmp_path / "release"
    cc = tmp_path / "slow-cc"
    cc.write_text(SLOW_CC.format(log=log, release=release, cc=shutil.which(native.compiler())))
    cc.chmod(0o755)
    return cc, log, release


def _builder(cache: Path, cc: Path) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "HGDL_CACHE_DIR": str(cache), "CC": str(cc)}
    return subprocess.Popen([sys.executable, "-c", BUILD], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for(condition, what: str) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + 60  # a hang guard, not a timing
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.01)


def _starts(log: Path) -> int:
    return len(log.read_text().splitlines()) if log.exists() else 0


def _age(path: Path, seconds: float) -> None:
    """Make ``path`` look unchanged for ``seconds``."""
    then = time.time() - seconds
    os.utime(path, (then, then), follow_symlinks=False)


def _leftovers(cache: Path) -> list[str]:
    return sorted(p.name for p in cache.iterdir() if p.name.startswith("."))


@needs_cc
def test_a_build_killed_by_sigkill_is_cleared_by_the_next_build(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    cc, log, release = _slow_cc(tmp_path)
    killed = _builder(cache, cc)
    _wait_for(lambda: _starts(log) == 1, "the compiler started")
    os.killpg(killed.pid, signal.SIGKILL)  # the build process and its compiler
    killed.communicate(timeout=60)
    (left,) = [p for p in cache.iterdir() if p.name.startswith(native.BUILD_PREFIX)]
    assert native.clear_stale(cache) == []  # younger than the bound: left for now
    _age(left, native.STALE_SECONDS + 1)
    release.touch()
    done = _builder(cache, cc)
    out, err = done.communicate(timeout=120)
    assert done.returncode == 0 and out.strip().endswith(".so"), err
    assert _leftovers(cache) == []  # the killed build's folder, and no lock file, left
    assert [p.name for p in cache.iterdir()] == [Path(out.strip()).name]


#: a process holding the lock of a build folder (as a build does) until its standard input ends
HOLD = """
import fcntl, sys
with open(sys.argv[1], "w") as held:
    fcntl.flock(held, fcntl.LOCK_EX)
    print("held", flush=True)
    sys.stdin.read()
"""


def test_a_held_build_folder_is_never_cleared(tmp_path: Path) -> None:
    """A build that lasts longer than the bound (its folder unchanged that long) holds its lock:
    kept; once its process is gone, cleared."""
    cache = tmp_path / "cache"
    folder = cache / f"{native.BUILD_PREFIX}live"
    folder.mkdir(parents=True)
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(folder / "held")],
                              text=True, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    assert holder.stdout is not None and holder.stdout.readline() == "held\n"
    (folder / "source.c").write_text("int x;\n")
    _age(folder, native.STALE_SECONDS + 1)
    assert native.clear_stale(cache) == [] and folder.is_dir()
    holder.kill()
    holder.communicate(timeout=60)
    assert native.clear_stale(cache) == [folder.name] and not folder.exists()
    assert native.clear_stale(cache) == []


def test_only_stale_leftovers_of_hgdl_are_removed(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    cache.mkdir()
    entry = cache / "e1-0123.so"
    entry.write_bytes(b"\x7fELF")
    temporary = Path(native.temporary_name(cache / "e1-r0123.so"))
    temporary.write_bytes(b"\x7fELF")
    young = Path(native.temporary_name(cache / "e2-r0123.so"))
    young.write_bytes(b"")
    unlocked = cache / f"{native.BUILD_PREFIX}killed-before-locking"
    unlocked.mkdir()
    (cache / "grammar").mkdir()
    other = cache / ".something-else"
    other.write_text("kept")
    free_lock = cache / ".e1-0123.so.lock"
    free_lock.write_bytes(b"")
    held_lock = cache / ".e2-0123.so.lock"
    holder = os.open(held_lock, os.O_RDONLY | os.O_CREAT, 0o644)
    fcntl.flock(holder, fcntl.LOCK_EX)
    for path in (unlocked, cache / "grammar"):
        _age(path, native.STALE_SECONDS + 1)
    later = time.time() + native.STALE_SECONDS + 1  # (files: their ctime, which no utime sets)
    young.touch()
    os.utime(young, (later, later))  # (changed just now, at that time)
    try:
        assert sorted(native.clear_stale(cache, now=later)) == sorted(
            [temporary.name, unlocked.name, free_lock.name])
    finally:
        os.close(holder)
    held_lock.unlink()
    assert sorted(p.name for p in cache.iterdir()) == sorted(
        [entry.name, young.name, "grammar", other.name])
    assert native.clear_stale(tmp_path / "missing") == []


def _waiting(pid: int) -> bool:
    """Whether process ``pid`` has an entry's lock file open (``/proc/<pid>/fd``): while
    another process holds it, it tries it again and again (``LOCK_NB``) with it open."""
    try:
        descriptors = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return False
    for descriptor in descriptors:
        with contextlib.suppress(OSError):
            if os.readlink(f"/proc/{pid}/fd/{descriptor}").endswith(".so.lock"):
                return True
    return False


@needs_cc
@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs Linux's /proc/<pid>/fd")
def test_processes_needing_the_same_library_compile_it_once(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    cc, log, release = _slow_cc(tmp_path)
    first = _builder(cache, cc)
    _wait_for(lambda: _starts(log) == 1, "the first compiler started")
    second = _builder(cache, cc)
    # the second waits for the first's lock (without it: calls the compiler itself)
    _wait_for(lambda: _waiting(second.pid) or _starts(log) > 1, "the second process")
    release.touch()
    paths = []
    for process in (first, second):
        out, err = process.communicate(timeout=120)
        assert process.returncode == 0, err
        paths.append(out.strip())
    assert paths[0] == paths[1] and paths[0].endswith(".so") and native.intact(paths[0])
    assert _starts(log) == 1  # the second process loaded what the first built
    assert [p.name for p in cache.iterdir()] == [Path(paths[0]).name]


def test_a_live_temporary_hard_link_of_an_old_library_is_kept(tmp_path: Path) -> None:
    """A second name made with ``os.link`` (codegen's alias) carries its library's old
    ``st_mtime``; its ``st_ctime`` is of the link: young, kept."""
    cache = tmp_path / "cache"
    cache.mkdir()
    library = cache / "e1-0123.so"
    library.write_bytes(b"\x7fELF")
    _age(library, native.STALE_SECONDS + 1)
    temporary = Path(native.temporary_name(cache / "e1-r0123.so"))
    os.link(library, temporary)
    assert temporary.stat().st_mtime < time.time() - native.STALE_SECONDS
    assert native.clear_stale(cache) == [] and temporary.exists()
