"""experiments/pilot_summary.py and rus_coach.analysis.compare on hand-made run records, as a user would call them."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "experiments" / "pilot_summary.py"

from rus_coach.analysis.compare import compare, seed_statistics  # noqa: E402


def _run(root: Path, name: str, losses: list[float], n_hqi: list[int] | None = None) -> Path:
    run = root / name
    run.mkdir()
    lines = ["env_steps,normalized_avg_reward,loss_qvalue"]
    for i, loss in enumerate(losses):  # one row per 5k steps; the first has no update yet
        lines.append(f"{5000 * (i + 1)},{0.01 * (i + 1)},{'' if i == 0 else loss}")
    (run / "metrics.csv").write_text("\n".join(lines) + "\n")
    if n_hqi is not None:
        first = [51.0 if n == 0 else 50.0 - n for n in n_hqi]
        (run / "eval_p0_50trials.json").write_text(
            json.dumps({"trials": {"n_hqi_gt": n_hqi, "first_hqi_step_gt": first}})
        )
    return run


def test_runs_report_reward_windows_and_the_first_runaway_step(tmp_path):
    steady = _run(tmp_path, "steady", [0, 2.0, 2.5, 1.0], n_hqi=[0, 2, 0, 1])
    runaway = _run(tmp_path, "runaway", [0, 5.0, 150.0, 1e6])
    result = subprocess.run(
        [sys.executable, str(SCRIPT), str(steady), str(runaway)], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    a, b = (json.loads(line) for line in result.stdout.splitlines())
    assert a["reward_windows"] == [0.015, 0.035] and a["max_critic_loss"] == 2.5
    assert a["critic_loss_over_100_from"] is None
    assert (a["hqi_per_trial"], a["trials_with_hqi"], a["trials"]) == (0.75, 2, 4)
    assert b["critic_loss_over_100_from"] == 15000 and b["max_critic_loss"] == 1e6 and "hqi_per_trial" not in b


def test_seed_test_is_exact_and_one_sided_on_seed_means():
    better, worse = np.array([3.0, 3.5, 4.0, 4.5]), np.array([0.0, 0.5, 1.0, 1.5])
    result = seed_statistics(better, worse, "greater")
    assert result["exact"] and result["assignments"] == 70
    assert result["p"] == 1 / 70  # only the observed split is as extreme: the smallest exact p
    assert result["difference"] == 3.0 and result["ci"][0] > 0
    assert seed_statistics(worse, better, "greater")["p"] == 1.0
    same = np.array([0.0, 1.0, 0.0, 1.0])
    assert 0.3 < seed_statistics(same, same.copy(), "greater")["p"] <= 1.0


def test_assignments_with_equal_differences_tie_whatever_the_float_rounding():
    # the medium comparison's every_2500 and none seed means on P0 (HQIs per trial, multiples of 1/50): three of
    # the 252 assignments give the observed difference, 40 give at least it; rounding near 40 hid one of them
    every_2500, none = np.array([40.82, 41.1, 40.1, 40.84, 41.28]), np.array([40.16, 41.06, 40.56, 40.64, 40.34])
    assert seed_statistics(every_2500, none, "greater")["p"] == 40 / 252


def test_paired_seed_test_flips_each_seeds_difference():
    expert, actor = np.array([10.0, 12.0, 14.0, 16.0, 18.0]), np.array([38.0, 40.0, 39.0, 41.0, 40.0])
    result = seed_statistics(expert, actor, "two-sided", paired=True)
    assert result["assignments"] == 32 and result["exact"]
    assert result["p"] == 2 / 32  # all five differences negative: only that sign pattern and its mirror
    assert result["difference"] == -25.6 and result["ci"][1] < 0
    try:
        seed_statistics(expert, actor[:4], "two-sided", paired=True)
    except ValueError as refused:
        assert "one value per seed" in str(refused)
    else:
        raise AssertionError("a paired test of unequal groups")
    try:
        seed_statistics(expert[:1], actor[:1], "two-sided", paired=True)
    except ValueError as refused:
        assert "at least two seeds" in str(refused)
    else:
        raise AssertionError("a paired test of one seed")


def test_compare_tests_seed_means_not_pooled_trials(tmp_path):
    # two seeds each: one seed with many HQIs in a single trial must not count as many independent trials
    a = [_run(tmp_path, "a0", [0, 1.0], n_hqi=[40] + [0] * 49), _run(tmp_path, "a1", [0, 1.0], n_hqi=[0] * 50)]
    b = [_run(tmp_path, f"b{k}", [0, 1.0], n_hqi=[0] * 50) for k in range(2)]
    result = compare(a, b)["n_hqi_gt"]
    assert result["seed_means"] == [[0.8, 0.0], [0.0, 0.0]] and result["assignments"] == 6
    assert result["p"] == 0.5  # 3 of the 6 assignments put the one high seed in A
    assert result["pooled_trials"] == [100, 100] and result["pooled_trials_with_hqi"] == [1, 0]


def test_missing_records_are_named_before_any_output(tmp_path):
    result = subprocess.run(
        [sys.executable, str(SCRIPT), "--compare", str(tmp_path / "a"), str(tmp_path / "b")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode != 0 and str(tmp_path / "a") in result.stderr and not result.stdout
    evaluated_on_p0 = _run(tmp_path, "p0_only", [0, 1.0], n_hqi=[1, 0])
    result = subprocess.run(
        [sys.executable, str(SCRIPT), "--phantom", "p1", "--compare", str(evaluated_on_p0), str(evaluated_on_p0)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode != 0 and "eval_p1_50trials.json" in result.stderr and not result.stdout


def test_compare_plot_draws_both_groups_and_refuses_a_plot_without_compare(tmp_path):
    coached = [_run(tmp_path, f"coached{k}", [0, 2.0, 2.5], n_hqi=[1, 2, 0, 1]) for k in range(2)]
    plain = [_run(tmp_path, f"plain{k}", [0, 1.0, 1.5], n_hqi=[0, 0, 0, 1]) for k in range(2)]
    out = tmp_path / "compare.png"
    result = subprocess.run(
        [
            sys.executable,
            str(SCRIPT),
            "--compare",
            ",".join(map(str, coached)),
            ",".join(map(str, plain)),
            "--permutations",
            "200",
            "--plot",
            str(out),
            "--labels",
            "coached",
            "none",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10000
    refused = subprocess.run(
        [sys.executable, str(SCRIPT), str(coached[0]), "--plot", str(tmp_path / "x.png")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert refused.returncode != 0 and "--plot needs --compare" in refused.stderr
    assert not (tmp_path / "x.png").exists()
