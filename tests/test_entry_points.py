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
    out = _run("benchmarks/env_throughput.py", "--steps", "2", "--trials", "1", "--batch-sizes", "1", "--state", "ground_truth",
               "--reward-source", "ground_truth", "--image-size", "0", "--json", str(out_json)).stdout
    assert "| p0 | 1 |" in out and out_json.exists()


def test_imaging_throughput_benchmark_runs():
    out = _run("benchmarks/imaging_throughput.py", "--repeats", "1", "--trials", "1", "--batch-sizes", "2").stdout
    assert "| p1 | 2 |" in out


def test_gallery_writes_a_labelled_grid(tmp_path):
    out = tmp_path / "gallery.png"
    _run("-m", "rus_coach.envs.gallery", "--phantom", "p1", "--out", str(out), "--columns", "2",
         "--image-size", "32")
    import cv2

    grid = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert grid is not None and grid.shape[0] > 6 * 32 and grid.shape[1] >= 2 * 32


def test_gallery_rejects_a_bad_output_path(tmp_path):
    result = _run("-m", "rus_coach.envs.gallery", "--out", str(tmp_path / "missing" / "g.png"), check=False)
    assert result.returncode != 0 and "does not exist" in result.stderr
    result = _run("-m", "rus_coach.envs.gallery", "--out", str(tmp_path / "g.txt"), check=False)
    assert result.returncode != 0 and ".png" in result.stderr
