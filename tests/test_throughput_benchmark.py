"""benchmarks/throughput.py: its full-run projection on known costs, and the script end to end."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import throughput  # noqa: E402


def test_full_run_projection_weighs_each_cost_as_a_200k_step_run():
    # 1,000 steps with 200 of warm-up: 1 ms per step of collection, 10 ms per update-step
    uncoached = {"wall_s": 9.0, "env_s": 0.5, "sessions": 0,
                 "phase_s": {"collect": 0.8, "store": 0.1, "logging": 0.1, "update": 8.0}}
    plain = throughput.full_run(uncoached, steps=1000, warmup=200)
    assert plain["hours"] * 3600 == pytest.approx(0.001 * 200_000 + 0.010 * 198_000)
    assert plain["env_share"] == pytest.approx(0.0005 * 200_000 / (plain["hours"] * 3600))
    # coached: 12 ms updates (relabelled), 2 ms of coach steps per env step, 3 s per session, 4 sessions
    coached = {"wall_s": 23.6, "env_s": 0.5, "sessions": 4,
               "phase_s": {"collect": 0.8, "store": 0.1, "logging": 0.1, "update": 9.6, "coach_update": 1.6,
                           "coaching": 12.0}}
    full = throughput.full_run(coached, steps=1000, warmup=200, uncoached_update_ms=10.0)
    expected = 0.001 * 200_000 + 0.010 * 3_000 + (0.012 + 0.002) * 195_000 + 3.0 * 40
    assert full["hours"] * 3600 == pytest.approx(expected) and full["session_s"] == pytest.approx(3.0)
    sb3 = throughput.full_run({"wall_s": 10.0, "train_s": 8.0, "env_s": 1.5}, steps=1000, warmup=200)
    assert sb3["hours"] * 3600 == pytest.approx(0.002 * 200_000 + 0.010 * 198_000)


def test_update_flops_are_counted_forward_and_backward():
    import torch

    layer = torch.nn.Linear(64, 32)
    x = torch.randn(16, 64)
    with throughput.CountFlops() as counter:
        layer(x).sum().backward()
    # forward 2*16*64*32, backward the weight gradient and no input gradient (x needs none)
    assert counter.flops == 2 * (2 * 16 * 64 * 32)


def test_throughput_script_writes_its_table_and_json(tmp_path):
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "benchmarks/throughput.py", "--steps", "512", "--warmup", "256",
                           "--rounds", "1", "--update-rounds", "1", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads((out / "throughput.json").read_text())
    for key in ("ratio_vs_sb3", "coached_over_uncoached", "env_share", "update_matmul_fraction"):
        assert result[key] > 0
    assert result["end_to_end"]["ours_coached"]["sessions"] == 2 and result["update"]["flops_per_update"] > 1e8
    assert "| `ratio_vs_sb3` |" in (out / "throughput.md").read_text()
    assert "baddbmm" in (out / "throughput_profile.txt").read_text()


@pytest.mark.parametrize("args, message", [(["--steps", "100"], "--steps"), (["--warmup", "100"], "--warmup"),
                                           (["--rounds", "0"], "--rounds")])
def test_throughput_script_rejects_bad_arguments_before_any_work(tmp_path, args, message):
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "benchmarks/throughput.py", *args, "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and message in done.stderr and not out.exists()
