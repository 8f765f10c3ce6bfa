"""The learning-speed comparison's report from run records: per-seed figures, paired tests against none, Holm."""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))

import coaching_effect  # noqa: E402

CROSSING = {"none": [10000, 12000, 14000], "rlpd@every_1250": [5000, 6000, 7000], "bc@every_1250": [9000, 13000, 30000]}
"""The env step at which each arm's seed (0, 1, 2) jumps from 0 to 40 HQIs per trial (30000: never, in 20k)."""


def _records(root: Path, crossing: dict[str, list[int]] = CROSSING) -> Path:
    runs = root / "runs"
    for arm, crossings in crossing.items():
        for seed, crossing in enumerate(crossings):
            run = runs / arm / f"seed{seed}"
            run.mkdir(parents=True)
            rows = [(step, 40.0 if step >= crossing else 0.0) for step in range(0, 20001, 2500)]
            (run / "eval_curve.csv").write_text(
                "env_steps,n_hqi_gt,scripted_n_hqi_gt\n" + "".join(f"{s},{h},40.0\n" for s, h in rows)
            )
            for phantom in ("p0", "p1"):
                evaluation = {"steps": 50, "mean": {"n_hqi_gt": 30.0 + seed}, "trials": {"n_hqi_gt": [30.0 + seed]}}
                (run / f"eval_{phantom}.json").write_text(json.dumps(evaluation))
            if arm != "none":
                (run / "coaching.csv").write_text(
                    "env_steps,expert_hqi_per_trial,effort_sessions,effort_skipped,effort_corrections,effort_rows,"
                    "effort_answer_s\n1250,2.0,1,0,2,10,0.1\n5000,3.0,2,0,5,20,0.2\n"
                )
            (run / "status.json").write_text(json.dumps({"finished": True, "train_wall_s": 600.0}))
            (run / "train.log").write_text(f"[t][rus_coach.train][INFO] - training {arm}/seed{seed}: ...\n")
    return runs


def test_each_recipe_is_tested_against_none_paired_by_seed_with_holms_correction(tmp_path):
    runs = _records(tmp_path)
    arms, seeds = list(CROSSING), [0, 1, 2]
    readme = coaching_effect.speed_report(runs, tmp_path / "out", arms, seeds, "Speed").read_text()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    rlpd, bc = summary["tests"]["rlpd@every_1250"], summary["tests"]["bc@every_1250"]
    # 50 % of 40 is 20: crossed halfway between the evaluations around each jump (linear interpolation)
    assert [f["steps_to_50"] for f in summary["figures"]["none"]] == [8750.0, 11250.0, 13750.0]
    # rlpd crosses at 3750, 6250, 6250 (its jumps land on the evaluations at 5000, 7500, 7500)
    assert rlpd["steps_to_50"]["difference"] == pytest.approx((-5000 - 5000 - 7500) / 3, abs=1e-6)
    assert rlpd["steps_to_50"]["assignments"] == 8
    assert rlpd["steps_to_50"]["p"] == pytest.approx(1 / 8)  # every seed sooner: the smallest of 2^3 sign flips
    assert bc["steps_to_50"]["p"] > rlpd["steps_to_50"]["p"]  # one seed later, one never (censored at 20k)
    ps = sorted([rlpd["steps_to_50"]["p"], bc["steps_to_50"]["p"]])
    assert rlpd["steps_to_50"]["p_holm"] == pytest.approx(min(1.0, 2 * ps[0]))
    assert bc["steps_to_50"]["p_holm"] == pytest.approx(min(1.0, max(2 * ps[0], ps[1])))
    assert "| bc@every_1250 | 2 | ≥20000 |" in readme  # a censored crossing is a bound, marked
    assert "| rlpd@every_1250 | 0 | 3750 |" in readme and (tmp_path / "out" / "speed_curves.png").is_file()
    # 80 % (32) at 7500 + 0.8 x 2500; AUC: (2500 x 40 / 2 + 10000 x 40) / 20000
    assert "| none | 0 | 8750 | 9500 | 22.50 | 40.0 | 30.0 | 30.0 | - | - |" in readme


def test_a_report_needs_every_run_finished_and_its_curve(tmp_path):
    runs = _records(tmp_path)
    (runs / "none" / "seed1" / "eval_p1.json").unlink()
    with pytest.raises(SystemExit, match="have not finished"):
        coaching_effect.speed_report(runs, tmp_path / "out", list(CROSSING), [0, 1, 2], "Speed")


def test_the_target_needs_half_the_steps_a_holm_p_below_005_and_p0_within_one_hqi(tmp_path):
    runs = _records(tmp_path)
    for seed in range(3):  # rlpd's final P0 evaluation 0.5 HQIs per trial below none's on every seed
        path = runs / "rlpd@every_1250" / f"seed{seed}" / "eval_p0.json"
        evaluation = json.loads(path.read_text())
        evaluation["mean"]["n_hqi_gt"] -= 0.5
        path.write_text(json.dumps(evaluation))
    arms, seeds = list(CROSSING), [0, 1, 2]
    readme = coaching_effect.speed_report(runs, tmp_path / "out", arms, seeds, "Speed", targets=True).read_text()
    rlpd = json.loads((tmp_path / "out" / "summary.json").read_text())["targets"]["rlpd@every_1250"]
    assert rlpd["steps_ratio"] == pytest.approx((3750 + 6250 + 6250) / (8750 + 11250 + 13750))  # under 0.5
    assert rlpd["p0_bound"] == pytest.approx(-0.5)  # within the 1.0 margin
    assert rlpd["p_holm"] == pytest.approx(0.25) and not rlpd["target"]  # three seeds cannot reach p < 0.05
    assert rlpd["auc_ratio"] > 1.5 and rlpd["p1_p"] == 1.0 and not rlpd["stretch"]  # P1 the same as none's
    assert "| rlpd@every_1250 | 0.48 | 0.250 | -0.5 | missed |" in readme


def test_eight_seeds_crossing_in_half_the_steps_meet_the_target_and_a_screen_gets_no_verdict(tmp_path):
    crossing = {"none": [10000 + 500 * k for k in range(8)], "rlpd@every_1250": [5000] * 8}
    runs = _records(tmp_path, crossing)
    arms, seeds = list(crossing), list(range(8))
    coaching_effect.speed_report(runs, tmp_path / "out", arms, seeds, "Speed", targets=True)
    rlpd = json.loads((tmp_path / "out" / "summary.json").read_text())["targets"]["rlpd@every_1250"]
    assert rlpd["steps_ratio"] <= 0.5 and rlpd["p_holm"] == pytest.approx(1 / 256) and rlpd["target"]
    readme = coaching_effect.speed_report(runs, tmp_path / "screen", arms, seeds, "Screen").read_text()
    assert "targets" not in json.loads((tmp_path / "screen" / "summary.json").read_text()) and "| met |" not in readme


def test_the_speed_scale_is_its_plans_comparison_on_seeds_tuning_never_used_at_the_papers_budget():
    """``--scale speed`` runs what benchmarks/results/speed/PLAN.md pre-registers: 8 fresh training seeds, 30k env
    steps, none, paper and the two chosen recipes every 1,250 (the same coach budget) and the first every 500, its
    curve and final evaluation seeds used by nothing else."""
    from rus_coach.config import CURVE_SEED, EVAL_SEED
    from test_refused_before_work import _config

    speed, scales = coaching_effect.SCALES["speed"], coaching_effect.SCALES
    first, second = coaching_effect.SPEED_RECIPES
    assert speed["steps"] == 30000 and speed["schedules"] == [
        "none",
        "paper@every_1250",
        f"{first}@every_1250",
        f"{second}@every_1250",
        f"{first}@every_500",
    ]
    assert len(set(speed["seeds"])) == 8 and not set(speed["seeds"]) & {*scales["speed_tuning"]["seeds"], 101, 102, 103}
    assert not set(speed["seeds"]) & {*scales["medium"]["seeds"], *scales["quick"]["seeds"]}
    used = {EVAL_SEED, CURVE_SEED, coaching_effect.FINAL_EVAL_SEED, coaching_effect.TUNING_CURVE_SEED}
    assert len({coaching_effect.SPEED_EVAL_SEED, coaching_effect.SPEED_CURVE_SEED} | used) == len(used) + 2
    assert all(coaching_effect.arm_error(arm) is None for arm in speed["schedules"])
    budgets = set()
    for arm in speed["schedules"][1:4]:  # the recipes of the primary comparison: no more sessions or corrections
        shipped = ["replay_buffer.batch_size=256", f"total_steps={speed['steps']}"]  # the shipped batch, not TINY's
        cfg = _config(*coaching_effect.arm_overrides(arm), *speed["overrides"], *shipped)
        assert cfg.eval_seed == coaching_effect.SPEED_EVAL_SEED and cfg.logger.eval_trials == 50
        budgets.add((cfg.coaching.every, cfg.coaching.coach.max_corrections))
    assert len(budgets) == 1 and next(iter(budgets))[0] == 1250
    plan = (ROOT / "benchmarks" / "results" / "speed" / "PLAN.md").read_text()
    for value in (*speed["seeds"], coaching_effect.SPEED_EVAL_SEED, coaching_effect.SPEED_CURVE_SEED):
        assert str(value) in plan
    assert all(f"`{arm}`" in plan for arm in speed["schedules"])  # each arm by its name, not a word that holds it


def _trained_on(run: Path, *cpus: str) -> None:
    """A config.yaml whose code block says the run started on ``cpus[0]`` and was resumed on each of the others."""
    entries = [f"commit: null\n  dirty: null\n  machine:\n    cpu: {cpu}\n    torch_kernels: AVX2\n" for cpu in cpus]
    resumed = "".join("  - " + entry.replace("\n  ", "\n    ") for entry in entries[1:])
    (run / "config.yaml").write_text("seed: 0\ncode:\n  " + entries[0] + ("  resumed:\n" + resumed if resumed else ""))


def test_the_report_names_every_runs_cpu_and_the_seeds_whose_arms_trained_on_different_ones(tmp_path):
    runs = _records(tmp_path)
    for arm in CROSSING:
        for seed in range(3):
            _trained_on(runs / arm / f"seed{seed}", "CPU A")
    arms, seeds = list(CROSSING), [0, 1, 2]
    readme = coaching_effect.speed_report(runs, tmp_path / "same", arms, seeds, "Speed").read_text()
    assert "Every run trained on one kind of CPU, CPU A (AVX2): each seed's arms share their streams." in readme
    _trained_on(runs / "rlpd@every_1250" / "seed1", "CPU A", "CPU B")  # resumed elsewhere
    (runs / "bc@every_1250" / "seed2" / "config.yaml").unlink()  # a run from before runs named their machine
    readme = coaching_effect.speed_report(runs, tmp_path / "mixed", arms, seeds, "Speed").read_text()
    named = [line for line in readme.splitlines() if line.startswith("- seed ")]
    assert named == [
        "- seed 1: none CPU A (AVX2); rlpd@every_1250 CPU A (AVX2), CPU B (AVX2); bc@every_1250 CPU A (AVX2)",
        "- seed 2: none CPU A (AVX2); rlpd@every_1250 CPU A (AVX2); bc@every_1250 unrecorded",
    ]
    assert "| rlpd@every_1250 | seed1 | yes | 0x | 0x | 0.17 | CPU A (AVX2), CPU B (AVX2) |" in readme
