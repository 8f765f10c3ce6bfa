"""Table I and learning-curve builders on synthetic run folders, the launcher configs, and reproduce.py end to end."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rus_coach.analysis.curves import convergence_step, plot_learning_curves, seed_band
from rus_coach.analysis.table import COLUMNS, collect, derived_claims, latex, markdown, read_csv, write_csv

from conftest import ROOT, TINY_SIZES

PAPER = ROOT / "benchmarks" / "paper_table1.csv"
REPRODUCE = [sys.executable, "benchmarks/reproduce.py"]


def _fake_run(folder: Path, n_hqi: list[int], err_p: float, rewards: list[float] | None = None) -> Path:
    folder.mkdir(parents=True)
    for phantom, shift in (("p0", 0), ("p1", -1)):
        trials = {
            "n_hqi_gt": [max(n + shift, 0) for n in n_hqi],
            "first_hqi_step_gt": [51 - n for n in n_hqi],
            "err_p": [err_p] * len(n_hqi),
            "err_o": [0.1] * len(n_hqi),
            "err_f": [2.0] * len(n_hqi),
        }
        (folder / f"eval_{phantom}.json").write_text(json.dumps({"trials_n": len(n_hqi), "trials": trials}))
    if rewards is not None:
        with open(folder / "metrics.csv", "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["env_steps", "normalized_avg_reward"])
            for i, r in enumerate(rewards):
                writer.writerow([(i + 1) * 100, r])
    (folder / "status.json").write_text(json.dumps({"finished": True, "train_wall_s": 1.0}))
    return folder


def test_table_pools_trials_over_seeds_per_policy_and_phantom(tmp_path):
    runs = {
        "none": [_fake_run(tmp_path / "n0", [0, 2], 0.04), _fake_run(tmp_path / "n1", [4, 6], 0.02)],
        "every_20k": [_fake_run(tmp_path / "c0", [10, 10], 0.01)],
    }
    rows = collect(runs)
    assert [(r["phantom"], r["policy"]) for r in rows] == [
        ("p0", "none"),
        ("p0", "every_20k"),
        ("p1", "none"),
        ("p1", "every_20k"),
    ]
    none_p0 = rows[0]
    assert none_p0["n_hqi_mean"] == pytest.approx(3.0) and none_p0["n_hqi_std"] == pytest.approx(np.std([0, 2, 4, 6]))
    assert none_p0["first_hqi_mean"] == pytest.approx(48.0) and none_p0["err_p_mean"] == pytest.approx(0.03)
    assert none_p0["n_seeds"] == 2 and rows[2]["n_hqi_mean"] == pytest.approx(np.mean([0, 1, 3, 5]))
    path = write_csv(rows, tmp_path / "table1.csv")
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS)
    assert read_csv(path)[1]["n_hqi_mean"] == pytest.approx(10.0)
    claims = derived_claims(rows)
    assert claims["p0"]["hqi_increase_20k"] == pytest.approx((10 - 3) / 10)
    assert claims["p0"]["err_p_reduction_20k"] == pytest.approx((0.03 - 0.01) / 0.03)
    text = markdown(rows, read_csv(PAPER))
    # ours then the paper's, p in m x 10^-1 as in the paper
    assert "| P0 | No coaching | ours | 3.0 +- 2.2 | 48.0 +- 2.2 | 0.30 +- 0.10 |" in text
    assert "| | | paper | 2.1 +- 0.5 | 45.0 +- 1.1 | 0.32 +- 0.10 |" in text
    assert r"\begin{tabular}" in latex(rows, read_csv(PAPER)) and "$10.0\\pm0.0$" in latex(rows, read_csv(PAPER))


def test_table_refuses_unknown_policies_and_unevaluated_runs(tmp_path):
    with pytest.raises(ValueError, match="unknown policies.*every_5k"):
        collect({"every_2k": [tmp_path]})
    with pytest.raises(FileNotFoundError, match="eval_p0.json"):
        collect({"none": [tmp_path]})


def test_paper_table_gives_back_the_papers_derived_claims():
    claims = derived_claims(read_csv(PAPER))
    assert claims["p0"]["hqi_increase_20k"] == pytest.approx(0.744, abs=0.001)  # "74.4 %"
    assert claims["p1"]["hqi_increase_20k"] == pytest.approx(0.746, abs=0.001)  # "74.6 %"
    p1 = claims["p1"]
    assert (p1["err_p_reduction_20k"], p1["err_o_reduction_20k"], p1["err_f_reduction_20k"]) == pytest.approx(
        (0.316, 0.267, 0.59), abs=0.001
    )  # "31.6 %, 26.6 %, 59.0 %"
    assert p1["error_reduction_20k"] == pytest.approx(0.39, abs=0.01)  # "about 40 %"


def test_convergence_step_finds_where_a_rising_curve_settles_and_none_for_a_flat_one():
    steps = np.arange(1, 101) * 100
    rising = 0.1 + 0.5 / (1 + np.exp(-(steps - 4000) / 300))
    step = convergence_step(steps, rising)
    assert 4000 < step < 6000
    assert convergence_step(steps, np.full(100, 0.2)) is None
    noisy_flat = 0.2 + 0.01 * np.random.default_rng(0).standard_normal(100)
    assert convergence_step(steps, noisy_flat) is None


def test_learning_curves_average_seeds_on_common_steps_and_write_the_figure(tmp_path):
    rise = [0.1] * 5 + [0.5] * 15
    runs = {
        "none": [_fake_run(tmp_path / "n0", [0], 0.03, [0.1] * 20), _fake_run(tmp_path / "n1", [0], 0.03, [0.1] * 18)],
        "every_5k": [_fake_run(tmp_path / "c0", [5], 0.01, rise)],
    }
    steps, mean, std = seed_band(runs["none"])
    assert len(steps) == 18 and np.allclose(mean, 0.1) and np.allclose(std, 0.0)
    converged = plot_learning_curves(runs, tmp_path / "curves.png")
    assert converged["none"] is None and converged["every_5k"] == 1000
    assert (tmp_path / "curves.png").stat().st_size > 10_000


def test_launcher_configs_compose_for_joblib_submitit_and_slurm():
    from hydra import compose, initialize_config_dir

    from rus_coach.config import register_configs

    register_configs()
    targets = {"local": "JoblibLauncher", "local_submitit": "LocalLauncher", "slurm": "SlurmLauncher"}
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        for name, target in targets.items():
            cfg = compose("train", overrides=[f"hydra/launcher={name}"], return_hydra_config=True)
            assert cfg.hydra.launcher._target_.endswith(target)
        slurm = compose("train", overrides=["hydra/launcher=slurm"], return_hydra_config=True).hydra.launcher
        assert slurm.cpus_per_task == 4 and slurm.max_num_timeout >= 1 and "partition" in slurm
        assert compose("train", overrides=["hydra/launcher=local"], return_hydra_config=True).hydra.launcher.n_jobs == 2


TINY = [
    *TINY_SIZES,
    "logger.checkpoint_every=200",
    "logger.eval_trials=2",
    "logger.eval_every=0",
    "coaching.expert.fit_steps=10",
    "coaching.coach.max_corrections=2",
]


def _reproduce_quick(out, *args) -> list[str]:
    """The command line of ``benchmarks/reproduce.py --scale quick`` with one seed and ``args`` into ``out``, each
    run at the tiny sizes."""
    return [*REPRODUCE, "--scale", "quick", "--seeds", "1", *args, "--out", str(out), *TINY]


def test_reproduce_runs_two_policies_through_the_local_launcher_and_skips_them_on_rerun(tmp_path):
    command = _reproduce_quick(tmp_path, "--policies", "none", "every_5k", "--steps", "560")
    first = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stderr[-3000:]
    assert (tmp_path / "runs" / "every_500" / "seed0" / "coaching.csv").is_file()  # quick: every_5k -> every 500
    rows = read_csv(tmp_path / "table1.csv")
    assert [(r["phantom"], r["policy"]) for r in rows] == [
        ("p0", "none"),
        ("p0", "every_5k"),
        ("p1", "none"),
        ("p1", "every_5k"),
    ]
    readme = (tmp_path / "README.md").read_text()
    assert "reproduce.py --scale quick" in readme and "2 trials x 50 steps" in readme
    assert (tmp_path / "learning_curves.png").is_file() and (tmp_path / "table1.tex").is_file()
    before = (tmp_path / "runs" / "none" / "seed0" / "metrics.csv").read_text()
    again = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "2 runs finished, 0 to run" in again.stdout
    assert (tmp_path / "runs" / "none" / "seed0" / "metrics.csv").read_text() == before


def test_reproduce_runs_through_the_submitit_local_launcher(tmp_path):
    command = _reproduce_quick(tmp_path, "--policies", "none", "--steps", "96", "--launcher", "submitit_local")
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    assert json.loads((tmp_path / "runs" / "none" / "seed0" / "status.json").read_text())["finished"]
    assert (tmp_path / "runs" / ".submitit").is_dir() and (tmp_path / "table1.csv").is_file()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--scale", "quick", "--seeds", "0"], "--seeds must be >= 1"),
        (["--scale", "quick", "--policies", "every_2k"], "--policies must be distinct names"),
        (["--scale", "huge"], "invalid choice: 'huge'"),
    ],
)
def test_reproduce_rejects_bad_arguments_before_any_work(tmp_path, args, message):
    result = subprocess.run(
        [*REPRODUCE, *args, "--out", str(tmp_path / "out")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2 and message in result.stderr
    assert not (tmp_path / "out").exists()
