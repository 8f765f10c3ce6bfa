"""benchmarks/known_defects.py, the record of issue 39's defects on a checkout, runs on this one."""

import json
import subprocess
import sys

from conftest import ROOT


def test_known_defects_finds_the_quick_ones_gone_here_and_writes_its_record(tmp_path):
    out = tmp_path / "record" / "here.json"
    result = subprocess.run(
        [sys.executable, "benchmarks/known_defects.py", "--only", "7a", "7b", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    findings = json.loads(out.read_text())["findings"]
    assert set(findings) == {"7a", "7b"} and not any(f["shows"] for f in findings.values()), findings
    assert "| 7a. " in (out.parent / "README.md").read_text()


def test_known_defects_refuses_an_unknown_defect_naming_the_valid_ones():
    result = subprocess.run(
        [sys.executable, "benchmarks/known_defects.py", "--only", "9"], cwd=ROOT, capture_output=True, text=True
    )
    assert result.returncode == 2 and "unknown defects ['9']; valid: 1, 2, 3, 4, 5, 6, 7a, 7b, 7c, 7d" in result.stderr
