"""Smoke runs of the command-line entry points in a subprocess, with tiny settings."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(*args, check=True):
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          check=check)


def test_demo_prints_the_scripted_scan():
    out = _run("-m", "rus_coach.demo", "--steps", "3", "--phantom", "p1").stdout
    assert "phantom p1" in out and "optimum" in out
    rows = [line for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 4  # the start and three steps
    assert "peak force" in out


def test_demo_rejects_bad_arguments():
    result = _run("-m", "rus_coach.demo", "--steps", "0", check=False)
    assert result.returncode != 0 and "--steps must be >= 1" in result.stderr
    result = _run("-m", "rus_coach.demo", "--phantom", "p3", check=False)
    assert result.returncode != 0 and "invalid choice" in result.stderr


def test_env_throughput_benchmark_runs(tmp_path):
    out_json = tmp_path / "env.json"
    out = _run("benchmarks/env_throughput.py", "--steps", "2", "--batch-sizes", "1", "--json", str(out_json)).stdout
    assert "| p0 | 1 |" in out and out_json.exists()
