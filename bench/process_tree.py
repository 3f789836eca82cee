"""Wall time and peak resident memory of a command over its whole process tree.

``measure(argv)`` starts the command and samples ``/proc`` every few milliseconds: the resident
set sizes (``VmRSS``) of the process and all its descendants are summed, and the largest sum seen
is the peak over the process tree (worker processes included, which ``/usr/bin/time`` does not
add up).  Linux only.  Run on its own::

    .venv/bin/python bench/process_tree.py hgdl simulate examples/robot.hgd --quiet
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Measurement", "measure"]

_PERIOD = 0.05  # s between samples of /proc


@dataclass(frozen=True)
class Measurement:
    """One whole-process run: wall time [s], CPU time (user + system, the process and its
    descendants) [s], peak summed RSS [MiB], exit code and output."""

    wall: float
    cpu: float
    peak_mib: float
    returncode: int
    stdout: str
    stderr: str


def checkout_env(root: Path, **changes: str | None) -> dict[str, str]:
    """This environment with ``root`` (a checkout of hgdl) first on ``PYTHONPATH``, and each of
    ``changes`` set (a value) or removed (None)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(root) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                      else "")
    for key, value in changes.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return env


def _children() -> dict[int, list[int]]:
    tree: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        parent = int(stat.rsplit(")", 1)[1].split()[1])
        tree.setdefault(parent, []).append(int(entry))
    return tree


def _rss_kib(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def tree_rss_kib(root: int) -> int:
    """Summed resident memory [KiB] of ``root`` and all its descendants now."""
    tree = _children()
    total, stack = 0, [root]
    while stack:
        pid = stack.pop()
        total += _rss_kib(pid)
        stack.extend(tree.get(pid, ()))
    return total


def measure(argv: list[str], *, cwd: str | Path | None = None, env: dict[str, str] | None = None,
            timeout: float | None = None) -> Measurement:
    """Run ``argv`` to completion (killed after ``timeout`` s) and measure it."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    process = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    peak = 0
    out: list[str] = []
    err: list[str] = []

    def drain(stream, sink: list[str]) -> None:  # type: ignore[no-untyped-def]
        sink.append(stream.read())

    readers = [threading.Thread(target=drain, args=(process.stdout, out)),
               threading.Thread(target=drain, args=(process.stderr, err))]
    for reader in readers:
        reader.start()
    while True:
        try:
            process.wait(timeout=_PERIOD)  # returns as soon as the command ends
            break
        except subprocess.TimeoutExpired:
            peak = max(peak, tree_rss_kib(process.pid))
        if timeout is not None and time.perf_counter() - start > timeout:
            process.kill()
            process.wait()
            break
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    for reader in readers:
        reader.join()
    return Measurement(wall, cpu, peak / 1024, process.returncode, "".join(out), "".join(err))


def main() -> None:
    result = measure(sys.argv[1:])
    sys.stdout.write(result.stdout)
    sys.stderr.write(result.stderr)
    print(f"wall {result.wall:.2f} s, CPU {result.cpu:.2f} s, peak RSS over the process tree "
          f"{result.peak_mib:.0f} MiB, exit {result.returncode}")


if __name__ == "__main__":
    main()
