"""Run: one object per training run, built from a config; its state dict is the whole checkpoint."""

import warnings

import pytest
import torch

import rus_coach.runtime.threads as threads
from rus_coach.coaching.program import CoachingProgram, NoCoaching
from rus_coach.coaching.config import CoachingConfig, CoachSection, ExpertSection
from rus_coach.config import (
    AgentSection,
    CollectorSection,
    EnvSection,
    LoggerSection,
    ReplayBufferSection,
    TrainConfig,
    WandbSection,
)
from rus_coach.envs import make_env
from rus_coach.losses import BatchedSACLoss, CoachedSACLoss
from rus_coach.run import Run


def tiny_config(every: int = 0) -> TrainConfig:
    return TrainConfig(
        total_steps=64,
        env=EnvSection(num_envs=2),
        agent=AgentSection.of_widths(16),
        collector=CollectorSection(frames_per_batch=8, init_random_frames=16),
        replay_buffer=ReplayBufferSection(batch_size=8),
        logger=LoggerSection(wandb=WandbSection(mode="disabled"), video=False),
        coaching=CoachingConfig(every=every, expert=ExpertSection(fit_steps=5), coach=CoachSection(max_corrections=2)),
    )


def _collect_and_update(run: Run, batches: int = 3) -> None:
    for batch, _ in zip(run.collector(), range(batches)):
        run.store(batch)
        if run.learning:
            for _ in range(run.updates_per(batch.numel())):
                run.update(run.sac_batch())


def test_coaching_plug_in_and_loss_follow_coaching_every(tmp_path):
    plain = Run.from_config(tiny_config(), tmp_path / "plain")
    assert isinstance(plain.coaching, NoCoaching) and type(plain.loss) is BatchedSACLoss
    assert list(plain.coaching.coaching_steps()) == [] and not plain.coaching.due(10**9)
    coached = Run.from_config(tiny_config(every=16), tmp_path / "coached")
    assert isinstance(coached.coaching, CoachingProgram) and isinstance(coached.loss, CoachedSACLoss)
    assert coached.loss.policy_kl.coach_policy is coached.coaching.expert


def test_state_dict_is_the_whole_run_and_a_rebuilt_run_continues_it(tmp_path):
    run = Run.from_config(tiny_config(), tmp_path / "a")
    _collect_and_update(run)
    state = run.state_dict()
    assert run.counters["updates"] > 0 and len(run.replay) == run.counters["env_steps"] == 24
    again = Run.from_config(tiny_config(), tmp_path / "b", resume=state)
    assert again.counters == run.counters and len(again.replay) == len(run.replay)
    for (name, a), b in zip(run.loss.state_dict().items(), again.loss.state_dict().values()):
        assert torch.equal(a, b), name
    torch.set_rng_state(state["rng"]["torch"])
    first = run.sac_batch()
    torch.set_rng_state(state["rng"]["torch"])
    assert torch.equal(first["index"], again.sac_batch()["index"])  # the same draws from R


def test_make_env_reads_the_env_section_and_overrides_win():
    section = EnvSection(
        phantom="p1", state="ground_truth", reward_source="ground_truth", max_episode_steps=7, terminate_quality=None
    )
    env = make_env(section, batch_size=2, seed=3, max_episode_steps=9)
    assert env.phantom.name == "p1" and env.config.task.max_episode_steps == 9
    assert env.config.task.terminate_quality is None
    reference = make_env(
        "p1", 2, 3, state="ground_truth", reward_source="ground_truth", max_episode_steps=9, terminate_quality=None
    )
    assert torch.equal(env.reset()["observation"], reference.reset()["observation"])


@pytest.mark.parametrize("cores, load, expected", [(2, 0.0, 2), (2, 0.6, 1), (2, 1.4, 1), (2, 7.0, 1), (16, 3.4, 13)])
def test_a_run_takes_the_cores_the_load_leaves_free(cores, load, expected):
    assert threads.cores_to_itself(cores, load) == expected


def test_the_load_a_run_leaves_to_others_does_not_count_its_own_process(monkeypatch):
    # the last minute's average says 1.6 (this process was busy); right now nothing else runs: both cores are free
    monkeypatch.setattr(threads.os, "getloadavg", lambda: (1.6, 1.0, 0.5))
    monkeypatch.setattr(threads, "others_running", lambda: 0)
    assert threads.machine_load() == 0.0 and threads.cores_to_itself(2, threads.machine_load()) == 2
    # two other jobs running now and over the last minute: one core for this run
    monkeypatch.setattr(threads, "others_running", lambda: 3)
    assert threads.machine_load() == 1.6 and threads.cores_to_itself(2, threads.machine_load()) == 1
    monkeypatch.setattr(threads, "others_running", lambda: None)  # not Linux: the average alone
    assert threads.machine_load() == 1.6


def test_threads_running_besides_this_process_are_the_runnable_count_less_its_own(tmp_path):
    proc = tmp_path / "proc"
    (proc / "self" / "task").mkdir(parents=True)
    (proc / "loadavg").write_text("2.10 1.50 0.90 5/212 4242\n")
    for tid, state in ((1, "R"), (2, "S"), (3, "R"), (4, "D")):  # this process: two threads running
        (proc / "self" / "task" / str(tid)).mkdir()
        (proc / "self" / "task" / str(tid) / "stat").write_text(f"{tid} (py thread (x)) {state} 1 2 3\n")
    (proc / "self" / "task" / "5").mkdir()  # a thread that ended before its stat could be read
    assert threads.others_running(samples=2, interval_s=0.0, proc=proc) == 3
    (proc / "loadavg").write_text("garbled")
    assert threads.others_running(samples=1, proc=proc) is None


def test_threads_running_besides_this_process_are_counted_on_linux():
    import sys

    now = threads.others_running()
    assert now is None if not sys.platform.startswith("linux") else isinstance(now, int) and now >= 0


def test_a_busy_machine_is_warned_about_and_a_requested_count_is_kept(monkeypatch):
    before = torch.get_num_threads()
    try:
        monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
        monkeypatch.setattr(threads, "machine_load", lambda: threads.machine_cores() + 2.0)
        with pytest.warns(UserWarning, match="exceeds"):
            assert threads.use_threads(None) == 1
        monkeypatch.setattr(threads, "machine_load", lambda: 0.0)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert threads.use_threads(1) == 1 and torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)


def test_the_thread_count_the_environment_asks_for_is_kept(monkeypatch):
    before = torch.get_num_threads()
    monkeypatch.setattr(threads, "machine_load", lambda: 0.0)
    try:
        monkeypatch.setenv("OMP_NUM_THREADS", "3")
        assert threads.use_threads(None) == 3 and torch.get_num_threads() == 3
        assert threads.use_threads(1) == 1  # an explicit num_threads wins
        monkeypatch.setenv("OMP_NUM_THREADS", "many")
        assert threads.use_threads(None) == threads.machine_cores()
    finally:
        torch.set_num_threads(before)


def test_replay_rows_keep_what_the_update_reads_and_old_checkpoints_restore_into_them(tmp_path):
    run = Run.from_config(tiny_config(every=16), tmp_path / "a")
    _collect_and_update(run)
    stored = set(run.replay[:1].keys(True, True)) - {"index"}
    expected = {*run.loss.in_keys, ("next", "reward_u"), ("next", "quality_gt")}
    assert stored == expected, stored ^ expected
    assert run.coaching.stored_keys == run.stored_keys  # R^c's rows keep the same keys
    # a checkpoint of the code that kept every key (probe pose, force, truncated...) restores into these rows
    state = run.state_dict()
    rows = state["replay_buffer"]
    rows["probe_pose"] = torch.zeros(len(run.replay), 7)
    rows["next"]["truncated"] = torch.zeros(len(run.replay), 1, dtype=torch.bool)
    again = Run.from_config(tiny_config(every=16), tmp_path / "b", resume=state)
    assert set(again.replay[:1].keys(True, True)) - {"index"} == expected
    _collect_and_update(again, batches=1)  # and new rows join them
    assert len(again.replay) == len(run.replay) + 8
