"""Warnings of ``hgdl check``: legal but probably mistaken; the file stays valid (exit 0)."""

import json
import subprocess
import sys
from pathlib import Path

import jsonschema

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = json.loads((ROOT / "tests" / "schemas" / "check.schema.json").read_text())

TEXT = """machine w "warnings"
environment {
    door in {open, shut} = open
}
event e1 act {
    algorithm a1 { cost 0  reliability 0.9 }
}
event e2 spare {
    algorithm a2 { cost 0  reliability 0.9 }
}
command go { S -> e1 }
"""


def test_unused_event_and_unseen_variable_warn_but_stay_valid(tmp_path):
    path = tmp_path / "w.hgd"
    path.write_text(TEXT)
    r = subprocess.run([sys.executable, "-m", "hgdl.cli.main", "check", str(path)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert f"{path}:3:5: warning: state variable 'door' is seen by no event" in r.stderr
    assert f"{path}:8:7: warning: event 'e2' is used by no production: it never runs" in r.stderr
    assert "machine w" in r.stdout
    r = subprocess.run([sys.executable, "-m", "hgdl.cli.main", "check", "--json", str(path)],
                       capture_output=True, text=True, cwd=ROOT)
    doc = json.loads(r.stdout)
    jsonschema.validate(doc, SCHEMA)
    assert doc["valid"] is True
    assert [(d["severity"], d["line"], d["column"]) for d in doc["diagnostics"]] == [
        ("warning", 3, 5), ("warning", 8, 7)]


def test_the_examples_have_no_warnings():
    import hgdl

    for path in sorted((ROOT / "examples").glob("*.hgd")):
        assert hgdl.load(path).model.warnings == (), path
