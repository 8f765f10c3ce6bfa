"""Smoke runs of the command-line entry points in a subprocess, with tiny settings."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(*args, check=True):
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=300, check=check)


def test_demo_prints_the_scripted_scan():
    out = _run("-m", "rus_coach.demo", "--steps", "3", "--phantom", "p1").stdout
    assert "phantom p1" in out and "optimum" in out
    rows = [line for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 4  # the start and three steps
    assert "peak force" in out


@pytest.mark.parametrize(
    "argv, message", [(["--steps", "0"], "--steps must be >= 1"), (["--phantom", "p3"], "invalid choice")]
)
def test_demo_rejects_bad_arguments(argv, message, capsys):
    from rus_coach import demo  # in-process: argparse refuses before any episode (the subprocess run is above)

    with pytest.raises(SystemExit) as exit_:
        demo.main(argv)
    assert exit_.value.code == 2 and message in capsys.readouterr().err


def test_env_throughput_benchmark_runs(tmp_path):
    out_json = tmp_path / "env.json"
    out = _run(
        "benchmarks/env_throughput.py",
        "--steps",
        "2",
        "--trials",
        "1",
        "--batch-sizes",
        "1",
        "--state",
        "ground_truth",
        "--reward-source",
        "ground_truth",
        "--image-size",
        "0",
        "--json",
        str(out_json),
    ).stdout
    assert "| p0 | 1 |" in out and out_json.exists()


def test_replay_sampling_benchmark_compares_the_two_key_sets(tmp_path):
    _run("benchmarks/replay_sampling.py", "--rows", "512", "--rounds", "1", "--out", str(tmp_path))
    result = json.loads((tmp_path / "replay_sampling.json").read_text())
    assert result["replay_keys"]["keys"] < result["every_key"]["keys"]
    assert result["replay_keys"]["sample_ms"] > 0 and result["every_key"]["sample_ms"] > 0
    bad = _run("benchmarks/replay_sampling.py", "--rows", "100", check=False)
    assert bad.returncode != 0 and "--rows must be a positive multiple of 512" in bad.stderr


def test_console_latency_benchmark_times_a_scripted_person(tmp_path):
    _run("benchmarks/console_latency.py", "--sessions", "1", "--steps", "6", "--out", str(tmp_path))
    result = json.loads((tmp_path / "console_latency.json").read_text())
    assert result["round_trip"]["n"] == 1 and result["preview"]["n"] == 1 and result["round_trip"]["median_ms"] > 0
    bad = _run("benchmarks/console_latency.py", "--sessions", "0", check=False)
    assert bad.returncode != 0 and "--sessions must be >= 1" in bad.stderr


def test_imaging_throughput_benchmark_runs():
    out = _run("benchmarks/imaging_throughput.py", "--repeats", "1", "--trials", "1", "--batch-sizes", "2").stdout
    assert "| p1 | 2 |" in out


def test_gallery_writes_a_labelled_grid(tmp_path):
    out = tmp_path / "gallery.png"
    _run("-m", "rus_coach.sim.gallery", "--phantom", "p1", "--out", str(out), "--columns", "2", "--image-size", "32")
    import cv2

    grid = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert grid is not None and grid.shape[0] > 6 * 32 and grid.shape[1] >= 2 * 32


def test_gallery_rejects_a_bad_output_path(tmp_path):
    result = _run("-m", "rus_coach.sim.gallery", "--out", str(tmp_path / "missing" / "g.png"), check=False)
    assert result.returncode != 0 and "does not exist" in result.stderr
    result = _run("-m", "rus_coach.sim.gallery", "--out", str(tmp_path / "g.txt"), check=False)
    assert result.returncode != 0 and ".png" in result.stderr


def test_state_probe_scores_informative_features_high_and_noise_at_chance():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from state_probe import fit_and_score, spread

    rng = np.random.default_rng(0)
    offsets = rng.standard_normal((1400, 6)) * spread()
    informative = np.hstack([offsets @ rng.standard_normal((6, 20)), rng.standard_normal((1400, 10))])
    good = fit_and_score(informative[:1000], offsets[:1000], informative[1000:], offsets[1000:])
    noise = rng.standard_normal((1400, 30))
    bad = fit_and_score(noise[:1000], offsets[:1000], noise[1000:], offsets[1000:])
    for axis in ("x", "y", "roll", "pitch", "yaw", "fz"):
        assert good[axis]["sign_accuracy"] > 0.97 and good[axis]["r2"] > 0.9
        assert 0.3 < bad[axis]["sign_accuracy"] < 0.7 and bad[axis]["r2"] < 0.05


def test_state_probe_benchmark_runs(tmp_path):
    out_json = tmp_path / "probe.json"
    out = _run(
        "benchmarks/state_probe.py", "--n-train", "60", "--n-test", "30", "--phantom", "p1", "--json", str(out_json)
    ).stdout
    assert "| p1 | sign_accuracy |" in out
    import json

    record = json.loads(out_json.read_text())
    assert set(record["results"]["p1"]) >= {"x", "y", "roll", "pitch", "yaw", "fz"}
    assert str(tmp_path) not in json.dumps(record)  # the --json path is kept as a file name only
    bad = _run("benchmarks/state_probe.py", "--n-train", "10", check=False)
    assert bad.returncode != 0 and "--n-train must be >= 50" in bad.stderr
    twice = _run("benchmarks/state_probe.py", "--phantom", "p0", "--phantom", "p0", check=False)
    assert twice.returncode != 0 and "at most once" in twice.stderr


def test_state_probe_draws_each_phantoms_poses_with_its_own_seed():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from state_probe import run_probe

    from rus_coach.quality.pretrained import load_pretrained

    net = load_pretrained()
    alone = run_probe(net, ("p1",), n_train=60, n_test=30, seed=5)["p1"]
    together = run_probe(net, ("p1", "p0"), n_train=60, n_test=30, seed=5)["p1"]
    assert alone == together


def test_oracle_benchmark_puts_the_scripted_ceiling_above_the_random_floor(tmp_path):
    out_json = tmp_path / "oracle.json"
    _run(
        "benchmarks/oracle.py",
        "--trials",
        "3",
        "--pairs",
        "256",
        "--epochs",
        "1",
        "--states",
        "quality_features",
        "--json",
        str(out_json),
    )
    import json

    rows = {row["policy"].split()[0]: row for row in json.loads(out_json.read_text())["policies"]}
    assert set(rows) == {"scripted", "behaviour", "random"}
    for phantom in ("p0", "p1"):
        scripted = rows["scripted"]["evaluation"][phantom]["3"]["mean"]
        random = rows["random"]["evaluation"][phantom]["3"]["mean"]
        assert scripted["n_hqi_gt"] > 30 > random["n_hqi_gt"]
        assert scripted["first_hqi_step_gt"] < random["first_hqi_step_gt"]
    bad = _run("benchmarks/oracle.py", "--pairs", "10", check=False)
    assert bad.returncode != 0 and "--pairs >= 256" in bad.stderr


def test_cloning_pairs_hold_the_clean_scripted_action_of_their_own_step():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from oracle import collect_pairs

    from rus_coach.sim import get_phantom
    from rus_coach.policies import scripted_action

    data = collect_pairs("ground_truth", 64, noise=0.3, seed=3, num_envs=4)
    clean = scripted_action(
        data["target_pose"].double().numpy(), get_phantom("p0").optimal_pose, (0.005, 0.003, 0.02, 0.02, 0.05, 1.25)
    )
    assert np.allclose(data["expert_action"].numpy(), clean, atol=1e-6)
    assert not np.allclose(data["action"].numpy(), clean, atol=1e-3)  # what ran was the noisy action
    # the observation is of the same step: the measured pose and force the row's own target was tracked to
    from rus_coach.sim.task import ACTION_LIMITS

    low, high = ACTION_LIMITS[:, 0], ACTION_LIMITS[:, 1]
    measured = data["observation"].double().numpy() * (high - low) / 2 + (high + low) / 2
    error = np.median(np.abs(measured - data["target_pose"].double().numpy()), axis=0)
    assert np.all(error < [0.002, 0.002, 0.02, 0.02, 0.02, 1.0])


def test_quality_accuracy_benchmark_scores_fresh_images_of_both_phantoms(tmp_path):
    out_json = tmp_path / "accuracy.json"
    out = _run("benchmarks/quality_accuracy.py", "--n", "20", "--json", str(out_json)).stdout
    assert "p0: exact" in out and "p1: exact" in out
    import json

    results = json.loads(out_json.read_text())["results"]
    for phantom in ("p0", "p1"):
        confusion = np.array(results[phantom]["confusion"])
        assert confusion.shape == (5, 5) and confusion.sum() == 20
        assert confusion.sum(axis=1).tolist() == [4, 4, 4, 4, 4]  # stratified over the ratings
        assert results[phantom]["exact"] == pytest.approx(np.trace(confusion) / 20)
    bad = _run("benchmarks/quality_accuracy.py", "--n", "2", check=False)
    assert bad.returncode != 0 and "--n must be >= 5" in bad.stderr


def test_medium_coaching_effect_trains_and_evaluates_policy_and_expert_from_the_final_seed(tmp_path):
    """experiments/coaching_effect.py --scale medium at tiny size: a coached run, then evaluations of its policy and
    of its approximate expert on both phantoms from the plan's final eval seed (4 trials here, the plan's 50)."""
    from conftest import TINY

    runs = tmp_path / "runs"
    result = _run(
        "experiments/coaching_effect.py",
        "--scale",
        "medium",
        "--steps",
        "96",
        "--seeds",
        "0",
        "--schedules",
        "every_1250",
        "--final-trials",
        "4",
        "--runs",
        str(runs),
        "--out",
        str(tmp_path / "out"),
        *[o for o in TINY if not o.startswith("total_steps")],
        "coaching.every=48",
        "coaching.expert.fit_steps=5",
        "coaching.coach.max_corrections=2",
        check=False,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    run = runs / "every_1250" / "seed0"
    for name in (
        "eval_p0_4trials_seed60417.json",
        "eval_p1_4trials_seed60417.json",
        "eval_expert_p0_4trials_seed60417.json",
        "eval_expert_p1_4trials_seed60417.json",
    ):
        evaluation = json.loads((run / name).read_text())
        assert evaluation["eval_seed"] == 60417 and len(evaluation["trials"]["n_hqi_gt"]) == 4
    assert "## pi_hat, the approximate expert" in (tmp_path / "out" / "README.md").read_text()


def test_speed_tuning_trains_recipe_arms_and_reports_their_learning_speed(tmp_path):
    """experiments/coaching_effect.py --scale speed_tuning at tiny size: none and a recipe arm on one seed, each run
    with its learning-speed curve from the tuning curve seed, and the report (its paired tests: test_speed_report)."""
    from conftest import TINY

    runs, out = tmp_path / "runs", tmp_path / "out"
    common = ["--scale", "speed_tuning", "--steps", "96", "--seeds", "1", "--runs", str(runs), "--out", str(out)]
    bad = _run("experiments/coaching_effect.py", "--schedules", "none", "rlpx@every_1250", *common, check=False)
    assert bad.returncode != 0 and "unknown coaching 'rlpx' in arm 'rlpx@every_1250'; valid: [" in bad.stderr
    assert not runs.exists()  # refused before any run
    result = _run(
        "experiments/coaching_effect.py",
        "--schedules",
        "none",
        "rlpd@every_1250",
        "--jobs",
        "2",
        *common,
        *[o for o in TINY if not o.startswith("total_steps")],
        "coaching.every=48",
        "coaching.update.rows=8",
        "coaching.expert.fit_steps=5",
        "coaching.coach.max_corrections=2",
        "logger.eval_every=32",
        check=False,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert not (runs / "none" / "seed1" / "coaching.csv").exists()  # the uncoached arm, whatever every run is told
    run = runs / "rlpd@every_1250" / "seed1"
    config = (run / "config.yaml").read_text()
    assert "curve_seed: 3031" in config and "replace_rows: true" in config
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tests"] == {}  # one seed: a screen, no test
    assert [len(summary["figures"][arm]) for arm in ("none", "rlpd@every_1250")] == [1, 1]
    readme = (out / "README.md").read_text()
    assert "| rlpd@every_1250 | 1 |" in readme and "![learning speed](speed_curves.png)" in readme
    assert (out / "speed_curves.png").is_file()


def test_demo_benchmark_times_make_demo_and_records_what_its_policy_finds(tmp_path):
    """benchmarks/demo.py runs ``make demo`` as a user does (tiny overrides here: the figures say nothing)."""
    import json

    from conftest import TINY_SIZES

    tiny = [*TINY_SIZES, "total_steps=96", "logger.eval_every=48", "coaching.every=48", "coaching.update.rows=8"]
    tiny += ["coaching.expert.fit_steps=10", "logger.eval_trials=2", "logger.eval_references=false"]
    tiny += ["logger.video=false", "logger.wandb.mode=disabled"]
    _run("benchmarks/demo.py", "--out", str(tmp_path), "--overrides", *tiny)
    record = json.loads((tmp_path / "demo.json").read_text())
    assert record["figures"]["env_steps"] == 96 and record["figures"]["wall_s"] > record["figures"]["train_wall_s"]
    assert set(record["met"]) == {"wall_s", "p0_n_hqi_gt"} and record["command"].startswith("python benchmarks/demo.py")
