"""The build lock of a cache entry (:func:`hgdl.native.building`): never a wait without end, one
holder at a time even when the lock file is replaced while a process waits on it, and a failed
build's reason handed to the processes that waited for it."""

from __future__ import annotations

import contextlib
import fcntl
import os
import threading
import time
import warnings
from pathlib import Path

import pytest

from hgdl import native
from hgdl.errors import HgdlWarning

#: a hang guard for joining threads, not a timing
GUARD = 60.0


def _hold(path: Path) -> int:
    """A descriptor of ``path`` (created) holding its exclusive flock."""
    descriptor = os.open(path, os.O_RDONLY | os.O_CREAT, 0o644)
    fcntl.flock(descriptor, fcntl.LOCK_EX)
    return descriptor


def _open_count(path: Path) -> int:
    """How many descriptors of this process name ``path`` (``/proc/self/fd``)."""
    count = 0
    for descriptor in os.listdir("/proc/self/fd"):
        with contextlib.suppress(OSError):
            count += os.readlink(f"/proc/self/fd/{descriptor}") == str(path)
    return count


def _lock_of(target: Path) -> Path:
    return target.parent / f".{target.name}.lock"


def test_a_held_lock_is_waited_for_within_the_bound_then_the_block_runs_without_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(native, "WAIT_NOTICE_SECONDS", 0.0)
    monkeypatch.setattr(native, "WAIT_LIMIT_SECONDS", 0.3)
    target = tmp_path / "answer-0123.so"
    held = _hold(_lock_of(target))  # a stopped (Ctrl-Z) or hanging builder
    outcome: list[bool] = []
    caught: list[warnings.WarningMessage] = []

    def wait() -> None:
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            with native.building(target) as lock:
                outcome.append(lock.held)
        caught.extend(seen)

    try:
        worker = threading.Thread(target=wait, daemon=True)
        worker.start()
        worker.join(GUARD)
        assert not worker.is_alive(), "building() waited past its bound"
    finally:
        os.close(held)
    assert outcome == [False]  # it ran, without the lock
    said = [str(w.message) for w in caught if issubclass(w.category, HgdlWarning)]
    assert said == [f"hgdl: waiting for another process building {target.name}"]


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs Linux's /proc/self/fd")
def test_a_lock_file_replaced_while_waiting_is_not_entered_beside_its_new_holder(
        tmp_path: Path) -> None:
    target = tmp_path / "answer-0123.so"
    lock = _lock_of(target)
    first = _hold(lock)  # process A, building
    entered = threading.Event()
    leave = threading.Event()

    def waiter() -> None:  # process B
        with native.building(target) as held:
            assert held.held
            entered.set()
            leave.wait(GUARD)

    worker = threading.Thread(target=waiter, daemon=True)
    worker.start()
    try:
        deadline = time.monotonic() + GUARD  # B has A's file open, trying it again and again
        while _open_count(lock) < 2:
            assert time.monotonic() < deadline, "the waiter never opened the lock file"
            time.sleep(0.01)
        # A ends: removes its file (still held); C arrives, creates a new one and holds it
        os.unlink(lock)
        third = _hold(lock)
        os.close(first)
        # B may hold A's removed file now: without the check it would be in beside C
        assert not entered.wait(1.0), "entered while another process holds the entry's lock"
        os.close(third)
        assert entered.wait(GUARD)
    finally:
        leave.set()
        worker.join(GUARD)
    assert not lock.exists()  # removed by its last holder


def test_a_failed_build_s_reason_reaches_the_process_that_waited_for_it(tmp_path: Path) -> None:
    target = tmp_path / "answer-0123.so"
    started = threading.Event()
    got: list[str | None] = []
    finish = threading.Event()

    def builder() -> None:
        with native.building(target) as lock:
            assert lock.held and lock.failed is None
            started.set()
            finish.wait(GUARD)
            lock.fail("gcc failed: out of memory")

    first = threading.Thread(target=builder, daemon=True)
    first.start()
    assert started.wait(GUARD)

    def waiter() -> None:
        got.append(native.once(target, lambda: None, lambda lock: "built again",
                               lambda why: f"fallback ({why})"))

    second = threading.Thread(target=waiter, daemon=True)
    second.start()
    lock, deadline = _lock_of(target), time.monotonic() + GUARD
    while _open_count(lock) < 2:  # the waiter has the builder's lock file open, trying it
        assert time.monotonic() < deadline, "the waiter never opened the lock file"
        time.sleep(0.01)
    finish.set()
    first.join(GUARD)
    second.join(GUARD)
    assert got == ["fallback (gcc failed: out of memory)"]
    # a later process (the file removed with the failed build) builds it again
    assert native.once(target, lambda: None, lambda lock: "built", lambda why: why) == "built"


def test_the_lock_file_is_not_removed_when_another_process_s_replaced_it(tmp_path: Path) -> None:
    target = tmp_path / "answer-0123.so"
    lock = _lock_of(target)
    with native.building(target) as held:
        assert held.held
        os.unlink(lock)
        other = os.open(lock, os.O_RDONLY | os.O_CREAT, 0o644)  # another process's file
    try:
        assert lock.exists()
    finally:
        os.close(other)


def test_a_forked_child_does_not_keep_the_lock_its_parent_holds(tmp_path: Path) -> None:
    target = tmp_path / "answer-0123.so"
    with native.building(target) as held:
        assert held.held
        descriptors = set(native._HELD_DESCRIPTORS)
        assert descriptors
        pid = os.fork()
        if pid == 0:  # the child: its copies closed by the at-fork hook
            code = 0
            for descriptor in descriptors:
                try:
                    os.fstat(descriptor)
                    code = 1
                except OSError:
                    pass
            os._exit(code if not native._HELD_DESCRIPTORS else 2)
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0
