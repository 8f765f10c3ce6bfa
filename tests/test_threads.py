"""rus_coach/runtime/threads.py: following the machine's load during a run (issue 39, item 8).

The decisions are tested on a scripted clock and scripted looks; the looks themselves on a fake ``/proc``; and
the premise that lets a run change its thread count, that the count does not change its numbers, on the SAC
update at its default sizes. The time the mechanism saves is measured by benchmarks/contention.py, not here.
"""

import os

import pytest
import torch

import rus_coach.runtime.threads as threads
from rus_coach.config import CollectorSection, LoggerSection, TrainConfig, WandbSection
from rus_coach.run import Run


class Script:
    """A clock that moves 0.1 s per look, and looks that say what the test lists (then the last value)."""

    def __init__(self, looks: list[int | None]) -> None:
        self.looks, self.now, self.applied = list(looks), 0.0, []

    def clock(self) -> float:
        return self.now

    def sample(self) -> int | None:
        return self.looks.pop(0) if len(self.looks) > 1 else self.looks[0]

    def follower(self, threads_now: int = 2, cores: int = 2, **kwargs) -> threads.LoadFollower:
        return threads.LoadFollower(
            threads_now, cores, sample=self.sample, apply=self.applied.append, clock=self.clock, **kwargs
        )

    def run(self, follower: threads.LoadFollower, seconds: float) -> list[int]:
        """The counts ``follower`` gives, called every 0.1 s for ``seconds``."""
        counts = []
        for _ in range(round(seconds / 0.1)):
            self.now += 0.1
            counts.append(follower())
        return counts


def test_a_busy_neighbour_takes_a_core_and_gives_it_back_when_it_ends():
    script = Script([0] * 12 + [1] * 30 + [0])  # idle 1.2 s, a busy process for 3 s, then idle
    follower = script.follower()
    counts = script.run(follower, 8.0)
    assert counts[:12] == [2] * 12 and script.applied == [1, 2]  # one core while it runs, both after
    assert counts.index(1) == 14  # the third of five looks that see it: 0.3 s after it started
    assert 1 not in counts[50:] and follower.switches == 2
    assert [threads for _, threads in follower.changes] == [1, 2]


def test_a_look_that_sees_a_job_for_a_moment_changes_nothing():
    script = Script([0, 0, 3, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0])  # a short job now and then: never 3 looks in 5
    follower = script.follower()
    assert set(script.run(follower, 5.0)) == {2} and script.applied == []


def test_the_count_changes_at_most_once_per_hold_and_never_below_one():
    script = Script([1] * 10 + [0] * 3 + [5])  # load, a short lull, then more threads than cores
    follower = script.follower(hold_s=1.0)
    counts = script.run(follower, 4.0)
    assert script.applied == [1]  # a lull within the hold after a change: no return to 2
    assert min(counts) == 1


def test_a_second_run_beside_takes_one_core_each():
    # another 2-thread run: two threads running besides this one's; once it is down to one, one
    script = Script([2] * 5 + [1])
    follower = script.follower()
    assert script.run(follower, 3.0)[-1] == 1 and script.applied == [1]


def test_no_decision_before_the_window_is_full_nor_from_missing_looks():
    script = Script([1, 1, None, None, None, None])
    follower = script.follower()
    assert set(script.run(follower, 2.0)) == {2} and script.applied == []


def test_calls_between_looks_only_read_the_clock():
    looks = []
    follower = threads.LoadFollower(2, 2, sample=lambda: looks.append(1) or 0, apply=None, clock=lambda: 5.0)
    for _ in range(100):
        follower()
    assert len(looks) == 1


def test_others_now_is_the_runnable_count_less_this_process_threads_running(tmp_path):
    proc = tmp_path / "proc"
    tasks = proc / "self" / "task"
    tasks.mkdir(parents=True)
    (proc / "loadavg").write_text("2.10 1.50 0.90 5/212 4242\n")
    for tid, state in ((1, "R"), (2, "S"), (3, "R"), (4, "D")):
        (tasks / str(tid)).mkdir()
        (tasks / str(tid) / "stat").write_text(f"{tid} (py) thread) {state} 1 2 3\n")  # a name holding ")"
    (tasks / "5").mkdir()  # ended before its stat could be read
    assert threads.others_now(proc) == 3
    (proc / "loadavg").write_text("1.0 1.0 1.0 1/212 4242\n")  # a race between the two reads: never below 0
    assert threads.others_now(proc) == 0
    (proc / "loadavg").write_text("garbled")
    assert threads.others_now(proc) is None
    assert threads.others_now(tmp_path / "elsewhere") is None  # not Linux


def test_others_now_reads_this_machine():
    now = threads.others_now()
    assert now is None if not os.path.isdir("/proc/self/task") else isinstance(now, int) and now >= 0


@pytest.fixture
def thread_count():
    """Restores torch's thread count and the module's follower after the test."""
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)
    threads._follower = None


def test_the_load_is_followed_only_where_the_count_came_from_it(monkeypatch, thread_count):
    monkeypatch.setattr(threads, "machine_load", lambda: 0.0)
    monkeypatch.setattr(threads, "machine_cores", lambda: 2)
    monkeypatch.setattr(threads.os, "cpu_count", lambda: 2)
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.delenv(threads.FOLLOW_VARIABLE, raising=False)
    assert threads.use_threads(None) == 2 and threads.load_follower() is not None
    assert threads.follow_load() == 2
    assert threads.use_threads(2) == 2 and threads.load_follower() is None  # num_threads given: kept
    assert threads.follow_load() is None
    monkeypatch.setenv("OMP_NUM_THREADS", "2")  # the environment's count: kept
    assert threads.use_threads(None) == 2 and threads.load_follower() is None
    monkeypatch.delenv("OMP_NUM_THREADS")
    for off in ("0", "false", "OFF"):  # the behaviour before: the count chosen at the start, kept
        monkeypatch.setenv(threads.FOLLOW_VARIABLE, off)
        assert threads.use_threads(None) == 2 and threads.load_follower() is None
    monkeypatch.setenv(threads.FOLLOW_VARIABLE, "1")
    assert threads.use_threads(None) == 2 and threads.load_follower() is not None
    monkeypatch.setattr(threads.os, "cpu_count", lambda: 8)  # part of a bigger machine: its counts say nothing
    assert threads.use_threads(None) == 2 and threads.load_follower() is None


def test_a_follower_sets_torch_threads(monkeypatch, thread_count):
    monkeypatch.setattr(threads, "machine_load", lambda: 0.0)
    monkeypatch.setattr(threads, "machine_cores", lambda: 2)
    monkeypatch.setattr(threads.os, "cpu_count", lambda: 2)
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.delenv(threads.FOLLOW_VARIABLE, raising=False)
    threads.use_threads(None)
    follower = threads.load_follower()
    follower.sample, follower.every_s, follower.hold_s = lambda: 1, 0.0, 0.0
    for _ in range(5):
        follower()
    assert follower.threads == 1 and torch.get_num_threads() == 1


def default_sizes_run(run_dir) -> Run:
    """A run at the default networks (256 wide), batch (256) and cells (8), learning after its first collection."""
    cfg = TrainConfig(
        total_steps=1024,
        collector=CollectorSection(init_random_frames=16),
        logger=LoggerSection(wandb=WandbSection(mode="disabled"), video=False),
    )
    return Run.from_config(cfg, run_dir)


def train_a_little(run: Run, counts: list[int]) -> list[dict]:
    """Two collections and 16 updates, torch's threads set from ``counts`` (in turn) before each of them."""
    losses, turn = [], 0
    for _, batch in zip(range(2), run.collector()):
        torch.set_num_threads(counts[turn % len(counts)])
        turn += 1
        run.store(batch)
        if run.learning:
            for _ in range(run.updates_per(batch.numel())):
                torch.set_num_threads(counts[turn % len(counts)])
                turn += 1
                losses.append(run.update(run.sac_batch()))
    return losses


def test_changing_the_thread_count_mid_run_leaves_the_numbers_as_they_were(tmp_path, thread_count):
    # the premise of following the load: the SAC update (default sizes: 256-wide networks, batch 256) and the
    # env give the same floats on one thread as on two, so a seeded run's numbers do not depend on the load
    fixed = default_sizes_run(tmp_path / "fixed")
    fixed_losses = train_a_little(fixed, [1])
    switched = default_sizes_run(tmp_path / "switched")
    switched_losses = train_a_little(switched, [2, 1])
    assert fixed.counters["updates"] == switched.counters["updates"] == 16
    assert fixed_losses == switched_losses
    for (name, a), b in zip(fixed.loss.state_dict().items(), switched.loss.state_dict().values()):
        assert torch.equal(a, b), name
