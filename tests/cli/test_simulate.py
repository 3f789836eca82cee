"""``hgdl simulate``: outputs, their schema, exit codes, interruption."""

import json
import os
import pty
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import jsonschema
import pytest

ROOT = Path(__file__).resolve().parents[2]
FURNACE = ROOT / "examples" / "furnace.hgd"
SCHEMA = json.loads((ROOT / "tests" / "schemas" / "results.schema.json").read_text())
HGDL = [sys.executable, "-m", "hgdl.cli.main"]


def hgdl(*args, **kwargs):
    return subprocess.run([*HGDL, *map(str, args)], capture_output=True, text=True, cwd=ROOT,
                          **kwargs)


def thesis(args):
    """The table-driven run of the thesis (a scenario once the furnace has plant models)."""
    return [*args, "--scenario", "thesis"] if "scenario thesis" in FURNACE.read_text() else args


def test_outputs_validate_and_jobs_do_not_change_them(tmp_path):
    out1, out2 = tmp_path / "a.json", tmp_path / "b.json"
    r = hgdl(*thesis(["simulate", FURNACE, "--runs", "8", "--iterations", "60", "--out", out1,
                      "--csv", tmp_path / "csv", "--plot", tmp_path / "f.png", "--quiet"]))
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    assert "most frequent tasks" in r.stdout
    doc = json.loads(out1.read_text())
    jsonschema.validate(doc, SCHEMA)
    assert doc["runs"] == 8 and doc["iterations"] == 60 and doc["complete"] is True
    assert all(len(p["probability"]) == 60 for p in doc["productions"])
    # Regular Operation's productions 0-1 and Remove Non Melted Materials' 2-3
    assert sorted({p["id"] for p in doc["productions"]}) == [0, 1, 2, 3]
    assert (tmp_path / "f.png").stat().st_size > 10_000
    header = (tmp_path / "csv" / "productions.csv").read_text().splitlines()[0]
    assert header.startswith("iteration,p0[fuel=methane].probability")
    r = hgdl(*thesis(["simulate", FURNACE, "--runs", "8", "--iterations", "60", "--out", out2,
                      "--jobs", "2", "--quiet"]))
    assert r.returncode == 0, r.stderr
    doc2 = json.loads(out2.read_text())
    for key in ("productions", "algorithms", "events", "tasks", "success_rate"):
        assert doc[key] == doc2[key]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--runs", "0"], "must be at least 1"),
        (["--iterations", "-3"], "must be at least 1"),
        (["--jobs", "zero"], "expected a whole number"),
        (["--scenario", "nope"], "unknown scenario 'nope'"),
        (["--out", "/nonexistent/dir/r.json"], "does not exist"),
        (["--plot", "/"], "is a directory"),
        (["--bogus"], "unrecognized arguments"),
    ],
)
def test_impossible_requests_exit_2_before_any_work(args, message):
    r = hgdl("simulate", FURNACE, *args)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr
    assert "Traceback" not in r.stderr
    assert r.stdout == ""


def test_missing_file_exit_2():
    r = hgdl("simulate", ROOT / "no_such.hgd")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr


def start_and_wait_for_progress(argv: list[str], timeout: float = 300.0):
    """Start ``argv`` with stderr on a terminal, as a user would; return once work is shown done.

    Returns the process, a function giving everything written to stderr so far, and whether the
    progress bar reported at least one finished task run (False: the process ended, or timed out).
    """
    master, slave = pty.openpty()
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=slave, text=True)
    os.close(slave)
    chunks: list[bytes] = []
    working = threading.Event()

    def drain() -> None:
        while True:
            try:
                data = os.read(master, 4096)
            except OSError:  # the terminal closes when the process ends
                break
            if not data:
                break
            chunks.append(data)
            if re.search(rb"\s[1-9][0-9]*/[0-9]+ task runs", b"".join(chunks[-3:])):
                working.set()
        os.close(master)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout
    while not working.is_set() and proc.poll() is None and time.monotonic() < deadline:
        working.wait(0.05)

    def stderr() -> str:
        reader.join(timeout=30)
        return b"".join(chunks).decode(errors="replace")

    return proc, stderr, working.is_set()


@pytest.mark.parametrize("machine, runs, jobs", [
    ("furnace", "50", "1"),  # in this process
    ("furnace", "50", "2"),  # worker processes (a world model)
    ("inspection", "400", "2"),  # groups on threads (hgdl.runtime.threads)
])
def test_ctrl_c_stops_quickly_writes_partial_results_and_exits_130(tmp_path, machine, runs, jobs):
    out = tmp_path / "partial.json"
    args = ["simulate", str(ROOT / "examples" / f"{machine}.hgd"), "--runs", runs,
            "--iterations", "400000", "--out", str(out), "--jobs", jobs]
    proc, stderr, working = start_and_wait_for_progress(
        [*HGDL, *(thesis(args) if machine == "furnace" else args)])
    try:
        assert working, "the simulation never reported progress"
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        stdout, _ = proc.communicate(timeout=60)
        stopped = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
    err = stderr()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert "hgdl: interrupted after" in err and f"partial results written to {out}" in err
    assert stopped < 30.0  # hang guard; the loop stops within one task run (bench_rejection.py)
    doc = json.loads(out.read_text())
    assert doc["complete"] is False
    assert 0 < doc["iterations"] < 400000
    assert len(doc["success_rate"]) == doc["iterations"]
    jsonschema.validate(doc, SCHEMA)
    assert "INCOMPLETE" in stdout
