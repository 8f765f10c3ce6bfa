"""Coaching recipes (issue 40, item 4): each file in conf/coaching/ names its rationale and source, composes into a
valid config, and trains a tiny coached run that does what the recipe says."""

import csv
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from conftest import COACHED_RUN, ROOT, TINY
from rus_coach.config import ConfigError
from rus_coach.storage.checkpoint import load_checkpoint
from test_refused_before_work import _config

RECIPES = sorted(path.stem for path in (ROOT / "conf" / "coaching").glob("*.yaml"))
RECIPE_RUN = [*COACHED_RUN, "logger.eval_every=0", "logger.eval_trials=1"]
"""The shared coached run's overrides (the paper's recipe, seed 5), without the learning-speed curve, with one
final evaluation trial per phantom."""


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_the_recipes_are_the_paper_its_ablations_and_the_anchors_variants():
    expected = {
        "paper",
        "mixed_rows",
        "rlpd",
        "rlif",
        "bc",
        "gated_kl",
        "whole_trajectory",
        "rlpd_bc",
        "rlpd_trajectory",
        "bc_strong",
    }
    assert expected | {"ablate_kl", "ablate_rc", "ablate_rc_updates"} == set(RECIPES)


@pytest.mark.parametrize("recipe", RECIPES)
def test_each_recipe_names_its_source_and_usage_and_composes_into_a_valid_config(recipe):
    text = (ROOT / "conf" / "coaching" / f"{recipe}.yaml").read_text()
    assert re.search(r"^# Source: \S", text, re.M), f"{recipe}.yaml names no source"
    if recipe != "paper":  # (the defaults: nothing to say how to select)
        assert f"coaching={recipe}" in text, f"{recipe}.yaml shows no command"
    cfg = _config("+schedule=every_10k", "coaching.every=48", f"coaching={recipe}", "coaching.update.rows=8")
    assert cfg.coaching.every == 48


def test_symmetric_sampling_needs_fewer_coach_rows_than_a_batch_and_a_mixed_batch():
    with pytest.raises(ConfigError, match=r"coaching\.update\.rows=16 .*< replay_buffer\.batch_size=16"):
        _config("+schedule=every_10k", "coaching.every=48", "coaching=rlpd", "coaching.update.rows=16")
    with pytest.raises(ConfigError, match=r"coaching\.update\.replace_rows=True .*mode=mixed"):
        _config("+schedule=every_10k", "coaching.every=48", "coaching.update.replace_rows=true")
    with pytest.raises(ConfigError, match=r"coaching\.expert\.eval_trials=0 .*kl_gate=true"):
        _config("+schedule=every_10k", "coaching=gated_kl", "coaching.expert.eval_trials=0")


TRAINED = ["paper", "rlpd", "rlpd_bc", "rlpd_trajectory", "bc", "bc_strong", "gated_kl", "rlif", "whole_trajectory"]
TRAINED += ["ablate_rc", "ablate_kl", "ablate_rc_updates"]
"""The recipes ``recipe_runs`` trains (every file but mixed_rows, which test_training trains)."""


@pytest.fixture(scope="module")
def recipe_runs(tmp_path_factory) -> Path:
    """A tiny coached run (``RECIPE_RUN``, R^c rows 8 of the batch of 16) per recipe of ``TRAINED``, as one Hydra
    multirun: one process trains them one after the other, so the imports and the build are paid once (each run
    is seeded from its own config alone, as a sweep's are)."""
    sweep = tmp_path_factory.mktemp("recipes")
    overrides = [*TINY, *RECIPE_RUN, "coaching.update.rows=8", f"coaching={','.join(TRAINED)}"]
    args = [sys.executable, "-m", "rus_coach.train", "-m", *overrides, f"hydra.sweep.dir={sweep}"]
    args.append("hydra.sweep.subdir=${hydra:runtime.choices.coaching}")
    result = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    return sweep


def _train(recipe_runs, recipe):
    run = recipe_runs / recipe
    return run, _rows(run / "metrics.csv"), _rows(run / "coaching.csv")


def _after_first_session(rows):
    return [row for row in rows if int(row["env_steps"]) > 48]


def test_rlpd_fills_half_of_every_sac_batch_from_the_coach_buffer_at_the_batchs_size(recipe_runs):
    run, metrics, sessions = _train(recipe_runs, "rlpd")  # half of the tiny batch of 16
    assert len(sessions) == 2
    fractions = {float(row["coach_fraction"]) for row in _after_first_session(metrics)}
    assert fractions == {0.5}  # 8 of 16 rows: R's batch cut to make room, not grown
    assert all(float(row["coach_kl"]) == 0 or float(row["loss_coach_kl"]) == 0 for row in metrics if row["coach_kl"])
    assert not any(key.startswith("coach_step_") for key in metrics[0])  # no coaching gradient steps


def test_rlpd_bc_clones_the_coach_half_of_every_sac_batch(recipe_runs):
    _, metrics, _ = _train(recipe_runs, "rlpd_bc")
    late = _after_first_session(metrics)
    assert late and all(float(row["coach_fraction"]) == 0.5 and float(row["loss_coach_bc"]) > 0 for row in late)
    assert all(float(row["loss_coach_kl"]) == 0 for row in late)
    assert not any(key.startswith("coach_step_") for key in metrics[0])


def test_rlpd_trajectory_samples_half_its_batches_from_whole_corrected_trajectories(recipe_runs):
    _, metrics, sessions = _train(recipe_runs, "rlpd_trajectory")
    _, _, paper = _train(recipe_runs, "paper")  # same seed: the same first session
    assert sessions[0]["coach_corrections"] == paper[0]["coach_corrections"]
    assert int(sessions[0]["coach_segment_steps"]) > int(paper[0]["coach_segment_steps"])
    assert {float(row["coach_fraction"]) for row in _after_first_session(metrics)} == {0.5}


def test_bc_clones_the_coach_rows_in_the_coaching_steps_and_drops_the_kl(recipe_runs):
    run, metrics, _ = _train(recipe_runs, "bc")
    late = _after_first_session(metrics)
    assert late and all(float(row["coach_step_loss_coach_bc"]) != 0 for row in late)
    assert all(float(row["coach_step_loss_coach_kl"]) == 0 for row in late)


def test_bc_strong_weighs_the_cloning_ten_times_as_much_as_bc(recipe_runs):
    for recipe, weight in (("bc", 0.1), ("bc_strong", 1.0)):  # loss_coach_bc = bc_coef x the coach rows' NLL
        late = _after_first_session(_train(recipe_runs, recipe)[1])
        for row in late:
            loss, nll = float(row["coach_step_loss_coach_bc"]), float(row["coach_step_coach_bc_nll"])
            assert loss == pytest.approx(weight * nll, rel=1e-5) and float(row["coach_step_loss_coach_kl"]) == 0


def test_gated_kl_judges_pi_hat_against_the_actor_and_opens_the_gate_only_where_it_scans_as_well(recipe_runs):
    run, metrics, sessions = _train(recipe_runs, "gated_kl")
    for row in sessions:
        opened = float(row["expert_hqi_per_trial"]) >= float(row["actor_hqi_per_trial"])
        assert float(row["kl_gate_open"]) == float(opened)
    checkpoint = load_checkpoint(run / "checkpoint.pt")
    assert checkpoint["coaching"]["kl_open"] == bool(float(sessions[-1]["kl_gate_open"]))


def test_rlif_puts_the_robots_intervened_step_into_the_coach_buffer_with_a_penalty_and_out_of_the_kl(recipe_runs):
    run, _, sessions = _train(recipe_runs, "rlif")
    buffer = load_checkpoint(run / "checkpoint.pt")["coaching"]["buffer"]
    is_coach = buffer["is_coach"].reshape(-1)
    assert int((~is_coach).sum()) == len(sessions) == 2  # one intervened step per session
    assert float(sessions[-1]["coach_buffer_rows"]) == int(is_coach.sum())  # the coach's rows, counted alone
    penalised = buffer["next"]["reward_u"].reshape(-1)[~is_coach]
    assert torch.all(penalised <= buffer["next"]["reward"].reshape(-1)[~is_coach] - 0.2 + 1e-6)


def test_whole_trajectory_stores_more_of_the_same_first_session_than_the_paper(recipe_runs):
    _, _, sessions = _train(recipe_runs, "whole_trajectory")
    _, _, paper = _train(recipe_runs, "paper")  # same seed: the same first session
    assert sessions[0]["coach_corrections"] == paper[0]["coach_corrections"]
    assert sessions[0]["coach_preference_margin"] == paper[0]["coach_preference_margin"]  # (on the segment)
    assert int(sessions[0]["coach_segment_steps"]) > int(paper[0]["coach_segment_steps"])


def test_ablate_rc_sets_w_c_to_zero_and_still_learns_w_pi(recipe_runs):
    _, _, sessions = _train(recipe_runs, "ablate_rc")
    assert all(float(row["w_c"]) == 0 and float(row["w_pi"]) > 0 for row in sessions)


def test_ablate_kl_keeps_the_coaching_steps_without_their_kl(recipe_runs):
    _, metrics, _ = _train(recipe_runs, "ablate_kl")
    late = _after_first_session(metrics)
    assert all(float(row["coach_step_loss_coach_kl"]) == 0 and float(row["coach_step_loss_actor"]) != 0 for row in late)


def test_ablate_rc_updates_holds_sessions_but_no_coaching_steps(recipe_runs):
    _, metrics, sessions = _train(recipe_runs, "ablate_rc_updates")
    assert len(sessions) == 2 and not any(key.startswith("coach_step_") for key in metrics[0])


def test_comparison_arms_are_a_schedule_or_a_recipe_at_a_schedule():
    sys.path.insert(0, str(ROOT / "experiments"))
    import coaching_effect

    assert coaching_effect.arm_overrides("rlpd@every_1250") == ["coaching=rlpd", "+schedule=every_1250"]
    assert coaching_effect.arm_overrides("every_1250") == ["+schedule=every_1250"]
    assert coaching_effect.arm_error("bc@every_500") is None and coaching_effect.arm_error("none") is None
    assert "names no recipe before '@'" in coaching_effect.arm_error("@every_1250")
    assert "unknown coaching 'rlpx'" in coaching_effect.arm_error("rlpx@every_1250")
    assert "unknown schedule 'every_3'" in coaching_effect.arm_error("paper@every_3")
