"""Training, evaluation and resume, run as a user would (subprocesses with tiny settings)."""

import json
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest
import torch

from rus_coach.storage.checkpoint import load_checkpoint
from rus_coach.sim import get_phantom
from rus_coach.evaluate import EvaluationProtocol, evaluate_policy, load_policy, orientation_error, trial_metrics

from conftest import COACHED, ROOT, TINY, UNCOACHED_RUN, tiny_command
from conftest import train_tiny as _train


def test_smoke_run_writes_checkpoint_metrics_evaluation_and_report(trained_run):
    run = trained_run
    status = json.loads((run / "status.json").read_text())
    assert status["finished"] and status["env_steps"] == 96
    # the phase timer accounts for the training loop's wall time: collection, storing, updates, logging
    assert {"collect", "store", "update", "logging"} <= set(status["phase_s"])
    assert 0.7 * status["train_wall_s"] <= sum(status["phase_s"].values()) <= status["train_wall_s"]
    assert sum(status["phase_shares"].values()) == pytest.approx(1.0)
    # the checkpoint holds the 96 stored transitions, not the preallocated 200k-row storage (~430 MB)
    assert (run / "checkpoint.pt").stat().st_size < 5e6
    rows = (run / "metrics.csv").read_text().splitlines()
    assert rows[0].startswith("env_steps,") and len(rows) == 1 + 96 // 16
    for phantom in ("p0", "p1"):
        result = json.loads((run / f"eval_{phantom}.json").read_text())
        assert len(result["trials"]["n_hqi_gt"]) == 2 and 0 <= result["mean"]["n_hqi_gt"] <= 50
        assert 1 <= result["mean"]["first_hqi_step_gt"] <= 51
    assert (run / "learning_curve.png").stat().st_size > 1000
    assert "| p1 |" in (run / "report.md").read_text()
    payload = load_checkpoint(run)
    assert payload["finished"] and payload["counters"]["updates"] > 0
    assert len(payload["replay_buffer"]["action"]) == 96


def test_same_seed_gives_the_same_training_on_cpu(trained_run, tmp_path):
    _train(tmp_path / "again", *UNCOACHED_RUN)
    losses = [(run / "metrics.csv").read_text() for run in (trained_run, tmp_path / "again")]
    # identical apart from the wall-clock fps column
    strip = [
        [",".join(c for i, c in enumerate(line.split(",")) if i != 7) for line in text.splitlines()] for text in losses
    ]
    assert strip[0] == strip[1] and "loss_qvalue" in losses[0]


USER_CRITIC = (
    "agent.critic._target_=tests.user_networks.BilinearCritic",
    "~agent.critic.hidden_sizes",
    "~agent.critic.layer_norm",
    "+agent.critic.width=4",
)
USER_ACTOR = ("agent.actor._target_=tests.user_networks.GatedActor", "~agent.actor.hidden_sizes")


@pytest.mark.parametrize(
    "overrides", [USER_CRITIC, USER_ACTOR, USER_CRITIC + USER_ACTOR], ids=["own_critic", "own_actor", "both"]
)
def test_a_users_own_networks_train_through_the_cli(overrides, tmp_path):
    """A user's classes, named by ``_target_`` from the command line, are the networks that train and are saved."""
    _train(tmp_path / "own", *overrides, "logger.video=false", "seed=2")
    payload = load_checkpoint(tmp_path / "own")
    assert payload["counters"]["updates"] > 0 and json.loads((tmp_path / "own" / "status.json").read_text())["finished"]
    keys = " ".join(payload["loss"])
    if USER_CRITIC[0] in overrides:
        assert payload["config"]["agent"]["critic"] == {"_target_": "tests.user_networks.BilinearCritic", "width": 4}
        assert "qvalue_network_params.module.state.weight" in keys
        assert "qvalue_network_params.module.0.weight" not in keys  # the default MLP's first layer is not built
    if USER_ACTOR[0] in overrides:
        assert payload["config"]["agent"]["actor"] == {"_target_": "tests.user_networks.GatedActor"}
        assert "module.0.module.gate.weight" in " ".join(payload["actor"])
    actor, _ = load_policy(tmp_path / "own" / "checkpoint.pt")  # rebuilt from the saved sections, not the defaults
    assert actor.state_dict().keys() == payload["actor"].keys()


BAD_CONFIGS = [
    ("replay_buffer.batch_size=-1", "replay_buffer.batch_size"),
    ("env=p7", "env"),
    ("env.phantom=p7", "env.phantom"),
    ("total_steps=0", "total_steps"),
    ("total_steps=1.5", "total_steps"),
    ("collector.frames_per_batch=6", "collector.frames_per_batch"),
    ("logger.wandb.mode=cloud", "logger.wandb.mode"),
    ("env.terminate_quality=7", "env.terminate_quality"),
    ("coaching=paper_v0", "coaching"),
    ("coaching.update.mode=actor_only", "coaching.update.mode"),
    ("coaching.update.rows=0", "coaching.update.rows"),
    ("coaching.expert.action_edge=1.0", "coaching.expert.action_edge"),
    ("coaching.reward.width=0", "coaching.reward.width"),
    ("coaching.coach.reaction_delay=-1", "coaching.coach.reaction_delay"),
    ("coaching.kl_states=all", "kl_states"),
    ("optim.grad_clip=both", "optim.grad_clip"),
    ("agent.critic._target_=no_such_package.Critic", "agent.critic._target_"),
    ("agent.actor._target_=rus_coach.EVAL_SEED_NOT_A_NAME", "agent.actor._target_"),
    ("num_threads=0", "num_threads"),
    ("resume_other_commit=maybe", "resume_other_commit"),
]
"""Bad overrides and the key their error must name: Hydra's for unknown names, ``ConfigError`` for values."""


def _compose(*overrides):
    """The validated ``TrainConfig`` that ``python -m rus_coach.train`` builds from ``overrides`` first, in-process."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import rus_coach.train  # noqa: F401  (registers the config schemas)

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        return OmegaConf.to_object(compose("train", overrides=list(overrides)))


@pytest.mark.parametrize("override, message", BAD_CONFIGS)
def test_bad_config_is_refused_naming_the_key(override, message):
    with pytest.raises(Exception) as error:
        _compose(*TINY, override)
    assert message in str(error.value)
    assert _compose(*TINY).total_steps == 96  # the same settings without the bad one compose


@pytest.mark.parametrize("override, message", [BAD_CONFIGS[1], BAD_CONFIGS[3], BAD_CONFIGS[14]])
def test_bad_config_stops_the_cli_before_any_work(tmp_path, override, message):
    """The CLI on an unknown name (Hydra), a bad value (ConfigError) and an unknown key: one message, no files."""
    run = tmp_path / "run"
    result = _train(run, override, check=False)
    assert result.returncode != 0
    assert message in result.stderr
    for produced in ("checkpoint.pt", "metrics.csv", "status.json", "eval_p0.json"):
        assert not (run / produced).exists()


def _kill_once(run, ready, *overrides) -> list[str]:
    """Start ``python -m rus_coach.train`` at the tiny settings plus ``overrides`` (no video) into ``run``, and kill it
    without warning as soon as its checkpoint passes ``ready`` (or after 300 s); its command line, to rerun it with."""
    args = tiny_command(run, *overrides, "logger.video=false")
    with tempfile.TemporaryFile() as stderr:
        process = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=stderr)
        deadline = time.time() + 300
        while time.time() < deadline and process.poll() is None:
            if (run / "checkpoint.pt").exists() and ready(load_checkpoint(run)):
                break
            time.sleep(0.2)
        running = process.poll() is None
        process.send_signal(signal.SIGKILL)
        process.wait()
        stderr.seek(0)
        assert running, stderr.read().decode()[-2000:]  # still running, past a checkpoint
    return args


def test_killed_run_resumes_to_completion(tmp_path):
    run = tmp_path / "run"
    overrides = ("total_steps=320", "logger.checkpoint_every=64")
    args = _kill_once(run, lambda payload: payload["counters"]["env_steps"] >= 128, *overrides)
    killed_at = load_checkpoint(run)["counters"]["env_steps"]
    assert 128 <= killed_at < 320 and not (run / "status.json").exists()
    # the same command as the first, with resume=auto: what a rerun sweep does
    result = subprocess.run([*args, "resume=auto"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    status = json.loads((run / "status.json").read_text())
    assert status["finished"] and status["env_steps"] == 320
    metrics = (run / "metrics.csv").read_text()
    steps = [line.split(",")[0] for line in metrics.splitlines()[1:]]
    assert all(step.isdigit() for step in steps)  # rows kept across the resume stay integers (not 320.0)
    steps = [int(step) for step in steps]
    assert steps == sorted(steps) and steps[-1] == 320  # no duplicated or lost rows around the kill
    again = subprocess.run([*args, "resume=auto"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and "already finished; skipped" in again.stdout
    assert (run / "metrics.csv").read_text() == metrics and json.loads((run / "status.json").read_text()) == status
    # other settings into the same folder: refused, naming them, instead of silently reusing the run
    other = subprocess.run(
        [*args, "resume=auto", "agent.gamma=0.95"], cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert other.returncode != 0 and "agent.gamma=0.99 (asked 0.95)" in other.stderr
    assert (run / "metrics.csv").read_text() == metrics and json.loads((run / "status.json").read_text()) == status


def test_trial_metrics_on_a_hand_made_trajectory():
    optimum = get_phantom("p0").optimal_pose
    steps = 5
    quality_gt = np.array([[1, 2, 4, 5, 3], [1, 1, 1, 1, 1]])
    quality_pred = np.array([[1, 4, 4, 4, 3], [2, 2, 2, 2, 2]])
    reward = np.array([[0.2, 0.4, 0.8, 11.0, 0.6], [0.2, 0.2, 0.2, 0.2, 0.2]])
    pose = np.zeros((2, steps, 6))
    pose[..., [0, 1, 3, 4, 5]] = optimum[:5]
    pose[0, 3, 0] += 0.003
    pose[0, 3, 1] -= 0.004  # 5 mm off at the best step
    pose[1, 0, 5] += 0.1  # 0.1 rad of yaw off at the first (tied-best) step
    force = np.full((2, steps), optimum[5])
    force[0, 3] += 2.0
    m = trial_metrics(quality_gt, quality_pred, reward, pose, force, optimum)
    assert m["n_hqi_gt"].tolist() == [2, 0] and m["n_hqi_pred"].tolist() == [3, 0]
    assert m["first_hqi_step_gt"].tolist() == [3, steps + 1]
    assert m["first_hqi_step_pred"].tolist() == [2, steps + 1]
    assert m["err_p"] == pytest.approx([0.005, 0.0], abs=1e-9)
    assert m["err_o"] == pytest.approx([0.0, 0.1], abs=1e-6)
    assert m["err_f"] == pytest.approx([2.0, 0.0])
    assert orientation_error(np.array([0.0, 0.2, 0.0]), np.zeros(3)) == pytest.approx(0.2)


def test_evaluation_protocol_judges_each_policy_as_a_fresh_env_would():
    from rus_coach.losses.sac import make_sac_models
    from rus_coach.config import AgentSection
    from rus_coach.envs import make_env

    torch.manual_seed(0)
    actors = [make_sac_models(make_env("p0"), AgentSection.of_widths(16))[0] for _ in range(2)]
    protocol = EvaluationProtocol("p0", trials=2, steps=6, eval_seed=7)
    for actor in (actors[0], actors[1], actors[0]):  # its env reused, by another policy in between
        assert protocol(actor) == evaluate_policy(actor, "p0", trials=2, steps=6, eval_seed=7)
    assert protocol(actors[0]) != evaluate_policy(actors[0], "p0", trials=2, steps=6, eval_seed=8)


def test_evaluate_cli_on_a_trained_checkpoint(trained_run, tmp_path):
    run = trained_run
    out = tmp_path / "eval.json"
    subprocess.run(
        [sys.executable, "-m", "rus_coach.evaluate", f"checkpoint={run}", "env=p1", "trials=3", f"out={out}"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
        timeout=600,
    )
    result = json.loads(out.read_text())
    assert result["phantom"] == "p1" and len(result["trials"]["err_f"]) == 3
    bad = subprocess.run(
        [sys.executable, "-m", "rus_coach.evaluate", f"checkpoint={tmp_path / 'none'}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert bad.returncode != 0 and "checkpoint" in bad.stderr


def test_coached_run_logs_sessions_and_kl_and_keeps_the_coach_buffer(coached_run):
    run = coached_run
    status = json.loads((run / "status.json").read_text())
    assert status["coaching_sessions"] == 2 and status["coaching_wall_s"] > 0
    sessions = (run / "coaching.csv").read_text().splitlines()
    assert sessions[0].startswith("env_steps,coach_sessions") and len(sessions) == 3
    assert "w_c" in sessions[0] and "expert_nll" in sessions[0]
    header = sessions[0].split(",")
    rows = [dict(zip(header, line.split(","))) for line in sessions[1:]]
    for row in rows:  # what each session taught: the weights' margin, R^c's HQI share, pi_hat's own scanning
        assert float(row["coach_preference_margin"]) == float(row["coach_preference_margin"])
        assert 0.0 <= float(row["coach_buffer_hqi_share"]) <= 1.0
        assert 0.0 <= float(row["expert_hqi_per_trial"]) <= 50.0
        # the session's cost in its parts: rollouts, fits, the per-row caches, pi_hat's short evaluation
        parts = [float(row[f"coach_{part}_s"]) for part in ("rollouts", "fit", "caches", "judge")]
        assert all(t >= 0 for t in parts) and sum(parts) == pytest.approx(float(row["coach_session_s"]), rel=1e-6)
    for phantom in ("p0", "p1"):  # the full protocol for pi_hat beside the actor
        assert len(json.loads((run / f"eval_expert_{phantom}.json").read_text())["trials"]["n_hqi_gt"]) == 2
    assert "| approximate expert pi_hat" in (run / "report.md").read_text()
    corrections = [json.loads(line) for line in (run / "corrections.jsonl").read_text().splitlines()]
    assert corrections and {"t_c", "a_c", "window", "mu", "quality_before", "quality_after"} <= set(corrections[0])
    assert "coach_step_loss_coach_kl" in (run / "metrics.csv").read_text().splitlines()[0]
    payload = load_checkpoint(run)
    stored = payload["coaching"]["buffer"]
    rows = [dict(zip(sessions[0].split(","), line.split(","))) for line in sessions[1:]]
    # R^c holds exactly the preferred segments of the two sessions
    assert len(stored["action"]) == sum(int(row["coach_segment_steps"]) for row in rows) > 0
    assert bool(stored["is_coach"].all())


def _updates_around_first_session(run):
    """metrics.csv's columns, and its update rows before the first session and one log window after it."""
    header, *rows = (run / "metrics.csv").read_text().splitlines()
    columns = header.split(",")
    records = [dict(zip(columns, row.split(","))) for row in rows]
    sessions = [int(line.split(",")[0]) for line in (run / "coaching.csv").read_text().splitlines()[1:]]
    after = [r for r in records if int(r["env_steps"]) > sessions[0] + 16]
    before = [r for r in records if int(r["env_steps"]) <= sessions[0] and r.get("coach_fraction", "") != ""]
    return columns, before, after


def test_mixed_coach_rows_join_every_sac_batch_instead_of_coaching_steps(tmp_path):
    """coaching=mixed_rows: after the first session each update's batch holds update.rows rows of R^c."""
    run = tmp_path / "run"
    _train(run, *COACHED, "coaching=mixed_rows", "coaching.update.rows=4", "logger.video=false")
    columns, before, after = _updates_around_first_session(run)
    # 4 R^c rows beside the 16 of R (TINY's batch size), the KL on them; no separate coaching steps
    assert after and all(
        float(r["coach_fraction"]) == pytest.approx(4 / 20) and float(r["loss_coach_kl"]) > 0 for r in after
    )
    assert before and all(float(r["coach_fraction"]) == 0.0 for r in before)
    assert not any(name.startswith("coach_step_") for name in columns)
    status = json.loads((run / "status.json").read_text())
    assert status["updates"] == load_checkpoint(run)["counters"]["updates"] == 96 - 32


def test_ground_truth_state_and_reward_checkpoint_and_resume(tmp_path):
    """The plain env (no quality network) checkpoints its generator and resumes: it used to fail at the first
    checkpoint, reaching for a TransformedEnv's base_env."""
    run = tmp_path / "run"
    overrides = (
        "total_steps=320",
        "logger.checkpoint_every=32",
        "env.state=ground_truth",
        "env.reward_source=ground_truth",
    )
    args = _kill_once(run, lambda payload: payload["counters"]["env_steps"] >= 64, *overrides)
    payload = load_checkpoint(run)
    assert 64 <= payload["counters"]["env_steps"] < 320 and "state" in payload["rng"]["env"]
    result = subprocess.run([*args, "resume=auto"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    assert json.loads((run / "status.json").read_text())["env_steps"] == 320
