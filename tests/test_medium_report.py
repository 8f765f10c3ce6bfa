"""The medium comparison's report from run records: seed means, tests against none, pi_hat, the target."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))

import coaching_effect  # noqa: E402

from rus_coach.analysis.compare import seed_statistics  # noqa: E402

HQIS = {
    "none": [0.5, 1.0, 1.5],
    "every_5k": [1.0, 1.5, 2.0],
    "every_2500": [2.0, 2.5, 3.0],
    "every_1250": [3.0, 4.0, 5.0],
}
"""HQIs per trial of each arm's three seeds (every trial of a seed the same)."""


def _evaluation(hqi: float, trials: int = 50) -> dict:
    first = 51.0 - 5 * hqi
    return {
        "steps": 50,
        "trials": {
            "n_hqi_gt": [hqi] * trials,
            "first_hqi_step_gt": [first] * trials,
            "err_p": [0.01] * trials,
            "err_o": [0.1] * trials,
            "err_f": [1.0] * trials,
        },
    }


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
            (run / "metrics.csv").write_text(
                "env_steps,normalized_avg_reward,hqi_rate_gt\n"
                + "".join(f"{k * 500},{0.02 + 0.001 * k * hqi},0.1\n" for k in range(1, 11))
            )
            if arm != "none":  # two sessions, the second ending at q = 3
                (run / "coaching.csv").write_text(
                    "env_steps,expert_hqi_per_trial,coach_quality_after,coach_buffer_rows,coach_buffer_hqi_share,"
                    "w_c,w_pi,coach_session_s\n1250,0.4,4,10,0.5,0.125,0.02,2.0\n"
                    f"2500,0.6,3,{20 + seed},0.25,0.25,0.02,3.0\n"
                )
            (run / "status.json").write_text(json.dumps({"finished": True, "train_wall_s": 1800.0}))
            (run / "train.log").write_text(f"[t][rus_coach.train][INFO] - training {arm}/seed{seed}: ...\n")
    with (runs / "none" / "seed2" / "train.log").open("a") as log:  # killed once, continued from its checkpoint
        log.write("[t][rus_coach.train][INFO] - resuming none/seed2: ...\n")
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
    assert (
        "| every_1250 | 4.0 +- 1.0 | 31.0 +- 5.0 | 10.00 +- 0.00 | 0.100 +- 0.000 | 1.00 +- 0.00 | 150 / 150 | +3.00 ["
    ) in text and "- HQIs >= 2x none: met" in text
    assert summary["arms"]["every_5k"]["expert"]["per_session"] == [0.4, 0.6] * 3
    assert (tmp_path / "learning_curves.png").stat().st_size > 1000
    # 2x none's 1.0 HQIs fits in a 50-step trial; every run folder is listed, the one started twice with it
    assert summary["target"]["trial_steps"] == 50 and summary["target"]["two_x_none_reachable"]
    assert "2x none's 1 is 2, within reach" in text
    assert "| none | seed2 | yes | 1x | 0x | 0.50 |" in text and "| every_1250 | seed0 | yes | 0x | 0x | 0.50 |" in text


def test_medium_report_says_when_twice_none_is_beyond_a_trial(tmp_path):
    runs = _records(tmp_path)
    for seed in range(3):  # none finds 30 HQIs in its 50 steps: 2x that cannot be had
        (runs / "none" / f"seed{seed}" / "eval_p0_50trials_seed60417.json").write_text(json.dumps(_evaluation(30.0)))
    text = coaching_effect.medium_report(runs, tmp_path, list(HQIS), [0, 1, 2]).read_text()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert not summary["target"]["two_x_none_reachable"] and "- HQIs >= 2x none: missed" in text
    assert "2x none's 30 is 60, beyond any policy at this scale" in text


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


def test_medium_report_holds_the_plan_the_seed_means_and_the_hand_written_discussion(tmp_path):
    runs = _records(tmp_path)
    (tmp_path / "PLAN.md").write_text("# Pre-registered: a plan\n\n## Tests\n- one-sided exact permutation\n")
    (tmp_path / "discussion.md").write_text("None is near its ceiling on P0.\n")
    text = coaching_effect.medium_report(runs, tmp_path, list(HQIS), [0, 1, 2]).read_text()
    assert "| every_1250 | 3.0, 4.0, 5.0 | 3.0, 4.0, 5.0 | -, -, - |" in text
    assert "| none | 0.5, 1.0, 1.5 | 0.5, 1.0, 1.5 | -, -, - |" in text
    assert "## Discussion\n\nNone is near its ceiling on P0." in text
    plan = text[text.index("## The plan, as written before the runs") :]
    assert "### Pre-registered: a plan" in plan and "#### Tests\n- one-sided exact permutation" in plan
    assert text.index("## Discussion") < text.index("## The plan, as written")


def test_medium_report_without_a_discussion_leaves_the_section_out(tmp_path):
    text = coaching_effect.medium_report(_records(tmp_path), tmp_path, list(HQIS), [0, 1, 2]).read_text()
    assert "## Discussion" not in text and "## The plan, as written" not in text


def test_medium_report_shows_when_each_arm_learnt_and_what_the_reference_policies_score(tmp_path):
    runs = _records(tmp_path)
    for arm in HQIS:
        for seed in range(3):
            run = runs / arm / f"seed{seed}"
            rate = 0.25 if arm == "none" else 0.5  # the same in every logged step
            (run / "metrics.csv").write_text(
                "env_steps,normalized_avg_reward,hqi_rate_gt\n"
                + "".join(f"{k * 2500},0.03,{rate * (k > 2)}\n" for k in range(1, 5))
            )
            for phantom, hqis in (("p0", 44.0), ("p1", 40.0)):
                (run / f"eval_scripted_{phantom}.json").write_text(
                    json.dumps({"trials_n": 10, "eval_seed": 2024, "mean": {"n_hqi_gt": hqis}})
                )
    text = coaching_effect.medium_report(runs, tmp_path, list(HQIS), [0, 1, 2]).read_text()
    assert "| arm | 0-5k | 5-10k |" in text
    assert "| none | 0.00 +- 0.00 | 0.25 +- 0.00 |" in text and "| every_1250 | 0.00 +- 0.00 | 0.50 +- 0.00 |" in text
    assert (
        "- the scripted coach scanning on its own (the expert whose corrections the coached arms get): 44 HQIs "
        "per trial on P0, 40 on P1 (10 trials from eval seed 2024"
    ) in text and "random actions" not in text
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["arms"]["every_5k"]["training_hqi_rate"] == [0.0, 0.5]


def test_medium_report_sums_up_each_coached_arms_sessions(tmp_path):
    text = coaching_effect.medium_report(_records(tmp_path), tmp_path, list(HQIS), [0, 1, 2]).read_text()
    assert "| every_2500 | 6 | 50.0% | 21 +- 1 | 0.25 +- 0.00 | 0.250 +- 0.000 | 0.020 +- 0.000 | 2.5 |" in text
    assert "| none | 0 |" not in text
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["arms"]["every_5k"]["sessions"]["ending_q4"] == 0.5
    assert summary["arms"]["every_5k"]["sessions"]["coach_buffer_rows"] == [20.0, 21.0, 22.0]


def test_medium_report_tests_the_errors_and_pi_hat_against_its_own_actor(tmp_path):
    runs = _records(tmp_path)
    for seed in range(3):  # every_5k's force error smaller than none's on P0 in every seed
        path = runs / "every_5k" / f"seed{seed}" / "eval_p0_50trials_seed60417.json"
        record = json.loads(path.read_text())
        record["trials"]["err_f"] = [0.5] * 50
        path.write_text(json.dumps(record))
    text = coaching_effect.medium_report(runs, tmp_path, list(HQIS), [0, 1, 2]).read_text()
    summary = json.loads((tmp_path / "summary.json").read_text())
    force = summary["arms"]["every_5k"]["p0"]["tests"]["err_f"]
    assert force["difference"] == -0.5 and force["p"] == 0.05  # one-sided, smaller errors: the best of 20
    assert "## Secondary: the errors against none" in text and "| every_5k | P0 | +0.00 [" in text
    expert = summary["arms"]["every_1250"]["expert"]
    assert expert["against_actor_p0"]["assignments"] == 8 and expert["against_actor_p0"]["difference"] == -3.0
    assert expert["last_session"] == [0.6, 0.6, 0.6] and expert["per_window"] == [0.5]
    assert "with 3 seeds the smallest two-sided p is 0.250" in text


def test_holm_multiplies_the_kth_smallest_p_by_the_hypotheses_left_and_keeps_the_order():
    from rus_coach.analysis.compare import holm

    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])  # 3 x 0.01; 2 x 0.03; max(0.06, 0.04)
    assert holm([0.5, 0.6]) == [1.0, 1.0] and holm([0.02]) == [0.02]
