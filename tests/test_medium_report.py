"""The medium comparison's report from run records: seed means, tests against none, pi_hat, the target."""

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))

import coaching_effect  # noqa: E402

from rus_coach.analysis.compare import seed_statistics  # noqa: E402

HQIS = {"none": [0.5, 1.0, 1.5], "every_5k": [1.0, 1.5, 2.0], "every_2500": [2.0, 2.5, 3.0],
        "every_1250": [3.0, 4.0, 5.0]}
"""HQIs per trial of each arm's three seeds (every trial of a seed the same)."""


def _evaluation(hqi: float, trials: int = 50) -> dict:
    first = 51.0 - 5 * hqi
    return {"trials": {"n_hqi_gt": [hqi] * trials, "first_hqi_step_gt": [first] * trials, "err_p": [0.01] * trials,
                       "err_o": [0.1] * trials, "err_f": [1.0] * trials}}


def _records(root: Path) -> Path:
    runs = root / "runs"
    for arm, values in HQIS.items():
        for seed, hqi in enumerate(values):
            run = runs / arm / f"seed{seed}"
            run.mkdir(parents=True)
            for phantom in ("p0", "p1"):
                (run / f"eval_{phantom}_50trials_seed60417.json").write_text(json.dumps(_evaluation(hqi)))
                if arm != "none":
                    (run / f"eval_expert_{phantom}_50trials_seed60417.json").write_text(json.dumps(_evaluation(1.0)))
            (run / "metrics.csv").write_text("env_steps,normalized_avg_reward\n"
                                             + "".join(f"{k * 500},{0.02 + 0.001 * k * hqi}\n" for k in range(1, 11)))
            if arm != "none":
                (run / "coaching.csv").write_text("env_steps,expert_hqi_per_trial\n1250,0.4\n2500,0.6\n")
    return runs


def test_medium_report_tests_each_arm_on_seed_means_and_judges_the_target(tmp_path):
    runs = _records(tmp_path)
    readme = coaching_effect.medium_report(runs, tmp_path, list(HQIS), [0, 1, 2])
    summary = json.loads((tmp_path / "summary.json").read_text())
    expected = seed_statistics(np.array(HQIS["every_1250"]), np.array(HQIS["none"]), "greater")
    assert summary["arms"]["every_1250"]["p0"]["tests"]["n_hqi_gt"] == expected
    assert expected["p"] == 0.05 and expected["exact"]  # 3 vs 3 seeds: 20 assignments, the best one
    assert summary["target"]["ratio_to_none"] == 4.0 and summary["target"]["means ordered 1.25k >= 2.5k >= 5k >= none"]
    assert not summary["target"]["HQIs p < 0.05"]  # p = 0.05 is not below 0.05: three seeds cannot show it
    text = readme.read_text()
    assert "| every_1250 | 4 +- 0.82 | 150 / 150 |" in text and "- HQIs >= 2x none: met" in text
    assert summary["arms"]["every_5k"]["expert"]["per_session"] == [0.4, 0.6] * 3
    assert (tmp_path / "learning_curves.png").stat().st_size > 1000


def test_medium_report_waits_for_every_run(tmp_path):
    runs = _records(tmp_path)
    (runs / "none" / "seed1" / "eval_p1_50trials_seed60417.json").unlink()
    try:
        coaching_effect.medium_report(runs, tmp_path, list(HQIS), [0, 1, 2])
    except SystemExit as stopped:
        assert "none/seed1" in str(stopped) and "rerun the same command" in str(stopped)
    else:
        raise AssertionError("a report from unfinished runs")
    assert not (tmp_path / "README.md").exists()
