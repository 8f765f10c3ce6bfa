"""Learning-speed evaluations during training (issue 40, item 1): eval_curve.csv, its figures, its checks."""

import csv
import json

import numpy as np
import pytest

from conftest import UNCOACHED_RUN, train_tiny
from rus_coach.analysis import records
from rus_coach.analysis.learning_speed import figures, learning_speed, steps_to
from rus_coach.config import ConfigError, LoggerSection, TrainConfig


def _rows(steps, hqi, scripted=40.0):
    return [{"env_steps": str(s), "n_hqi_gt": str(h), "scripted_n_hqi_gt": str(scripted)} for s, h in zip(steps, hqi)]


def test_steps_to_a_level_interpolate_between_the_evaluations_around_its_first_crossing():
    steps, hqi = np.array([0, 1000, 2000, 3000]), np.array([0.0, 10.0, 30.0, 20.0])
    assert steps_to(steps, hqi, 20.0) == (1500.0, False)  # halfway from 10 at 1000 to 30 at 2000
    assert steps_to(steps, hqi, 0.0) == (0.0, False)
    assert steps_to(steps, hqi, 30.0) == (2000.0, False)  # the first crossing, not the last value


def test_a_level_never_reached_is_censored_at_the_last_evaluation():
    assert steps_to(np.array([0, 500, 900]), np.array([1.0, 2.0, 3.0]), 20.0) == (900.0, True)


def test_figures_give_both_levels_of_the_scripted_sonographers_hqis_and_the_area_per_step():
    speed = figures(_rows([0, 1000, 2000], [0.0, 20.0, 36.0]))
    assert speed["steps_to_50"] == 1000.0 and not speed["censored_50"]  # 50 % of 40: 20, reached at 1000
    assert speed["steps_to_80"] == pytest.approx(1000 + 12 / 16 * 1000) and not speed["censored_80"]
    assert speed["auc"] == pytest.approx((10.0 * 1000 + 28.0 * 1000) / 2000)  # trapezoids over the span
    assert speed["final_n_hqi_gt"] == 36.0 and speed["scripted_n_hqi_gt"] == 40.0
    slow = figures(_rows([0, 1000, 2000], [0.0, 5.0, 21.0]))
    assert slow["steps_to_50"] == pytest.approx(1000 + 15 / 16 * 1000) and slow["censored_80"]
    assert slow["steps_to_80"] == 2000.0 and slow["auc"] < speed["auc"]


def test_figures_refuse_a_curve_of_one_evaluation_or_out_of_order():
    with pytest.raises(ValueError, match="at least two evaluations, got 1"):
        figures(_rows([0], [1.0]))
    with pytest.raises(ValueError, match="increasing env steps"):
        figures(_rows([0, 2000, 1000], [1.0, 2.0, 3.0]))


def test_the_curve_seed_must_differ_from_the_final_evaluations_seed():
    with pytest.raises(ConfigError, match=r"logger\.curve_seed=2024 .*other than eval_seed=2024"):
        TrainConfig(logger=LoggerSection(curve_seed=2024))
    TrainConfig(logger=LoggerSection(curve_seed=2024, eval_every=0))  # no curve: no seed to keep apart
    with pytest.raises(ConfigError, match=r"logger\.eval_every=-1 .*an integer >= 0"):
        LoggerSection(eval_every=-1)
    with pytest.raises(ConfigError, match=r"logger\.curve_trials=0"):
        LoggerSection(curve_trials=0)


def _table(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_a_run_evaluates_its_curve_at_step_0_and_at_its_end_and_reports_its_figures(trained_run):
    rows = records.eval_curve(trained_run)
    assert [row["env_steps"] for row in rows] == ["0", "96"]  # 96 steps, eval_every 2500: at 0 and the end
    assert {"n_hqi_gt", "n_hqi_pred", "first_hqi_step_gt", "err_p", "err_o", "err_f"} <= rows[0].keys()
    assert float(rows[0]["scripted_n_hqi_gt"]) > 30  # the scripted sonographer scans under the same protocol
    speed = learning_speed(trained_run)
    assert speed == figures(rows)
    assert json.loads((trained_run / "status.json").read_text())["learning_speed"] == speed
    report = (trained_run / "report.md").read_text()
    assert "Learning speed (`eval_curve.csv`: the protocol with 2 trials on p0 from initial-pose seed 2025" in report
    assert (trained_run / "eval_curve.png").is_file()


def test_the_curve_draws_nothing_from_the_training_streams(trained_run, tmp_path):
    """The same seed without its learning-speed evaluations logs the same training numbers and final evaluation."""
    run = tmp_path / "no_curve"
    overrides = [o for o in UNCOACHED_RUN if o != "resume=auto"]
    train_tiny(run, *overrides, "logger.eval_every=0")
    assert not (run / "eval_curve.csv").exists()
    assert json.loads((run / "status.json").read_text())["learning_speed"] is None

    def unclocked(path):
        return [{k: v for k, v in row.items() if k != "fps"} for row in _table(path)]

    assert unclocked(run / "metrics.csv") == unclocked(trained_run / "metrics.csv")
    for name in ("eval_p0.json", "eval_p1.json"):
        assert json.loads((run / name).read_text()) == json.loads((trained_run / name).read_text())
