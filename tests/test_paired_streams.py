"""Paired seeds (issue 40, item 2): coaching draws from its own streams, so the arms of one seed share training's
random stream until coach data first enters an update."""

import csv
import json

import torch

from conftest import COACHED, train_tiny
from rus_coach.coaching.program import STREAMS, coaching_seeds
from rus_coach.run import Run
from test_run import _collect_and_update, tiny_config


def test_coaching_seeds_are_spawned_per_stream_and_per_run():
    seeds = coaching_seeds(7)
    assert set(seeds) == set(STREAMS) and len(set(seeds.values())) == len(STREAMS)
    assert seeds == coaching_seeds(7) and seeds != coaching_seeds(8)
    assert not {7, 8} & set(seeds.values())  # not the run's own seed, nor the next run's (the old seed + 1)


def test_building_coaching_and_its_sessions_leave_the_training_stream_as_it_was(tmp_path):
    Run.from_config(tiny_config(), tmp_path / "plain")
    after_plain = torch.get_rng_state()
    (tmp_path / "coached").mkdir()  # where the session logs its corrections
    coached = Run.from_config(tiny_config(every=16), tmp_path / "coached")
    assert torch.equal(torch.get_rng_state(), after_plain)  # the coaching plug-in was built on a stream of its own
    _collect_and_update(coached, batches=2)
    before = torch.get_rng_state()
    row = coached.coaching_session()
    assert row["coach_sessions"] == 1 and row["coach_corrections"] >= 1
    assert torch.equal(torch.get_rng_state(), before)  # rollouts, fits and judging drew from coaching's stream
    coaching_stream = coached.coaching.torch_rng.clone()
    assert coached.coaching.coach_batch() is not None
    assert torch.equal(torch.get_rng_state(), before) and not torch.equal(coached.coaching.torch_rng, coaching_stream)


def _table(path):
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k != "fps"} for row in csv.DictReader(f)]


def test_a_coached_run_whose_sessions_correct_nothing_logs_what_the_uncoached_run_logs(tmp_path):
    """A person who never answers: both sessions are skipped, so no coach data is ever used; everything the run
    logs (training curve, learning-speed curve, final evaluations) is the uncoached run's of the same seed."""
    none, coached = tmp_path / "none", tmp_path / "coached"
    plain = ["seed=4", "logger.video=false", "logger.eval_every=48"]
    train_tiny(none, *plain)
    train_tiny(coached, *plain, *COACHED, "coach=human", "coaching.coach.timeout_s=0.5")
    sessions = list(csv.DictReader(open(coached / "coaching.csv")))
    assert [row["coach_skipped"] for row in sessions] == [row["effort_skipped"] for row in sessions] == ["1", "2"]
    # the person's time is counted even where they gave nothing: each unanswered session waited out its timeout
    assert float(sessions[-1]["effort_answer_s"]) >= 2 * 0.5 and sessions[-1]["effort_corrections"] == "0"
    plain, with_coach = _table(none / "metrics.csv"), _table(coached / "metrics.csv")
    assert [{k: row[k] for k in plain[0]} for row in with_coach] == plain  # the coached run adds its KL's columns
    assert _table(coached / "eval_curve.csv") == _table(none / "eval_curve.csv")
    for name in ("eval_p0.json", "eval_p1.json"):
        assert json.loads((coached / name).read_text()) == json.loads((none / name).read_text())
