"""coach=replay: a coached run's corrections.jsonl, given back session by session, reproduces the run."""

import json

import numpy as np
import pytest

from conftest import COACHED_RUN, train_tiny
from rus_coach.coaching.coach import SessionEnded, SessionSkipped
from rus_coach.coaching.config import CoachSection
from rus_coach.coaching.replay_coach import ReplayCoach, ReplayError, read_corrections
from rus_coach.run_logger import WALL_CLOCK_COLUMNS
from rus_coach.cli.validation import ConfigError

LOGGED = [
    {"training_step": 48, "t_c": 10, "t_c_asked": 9, "a_c": [0.01, 0, 0, 0, 0, 0], "group": "position"},
    {"training_step": 48, "t_c": 10, "t_c_asked": 10, "a_c": [0.005, 0, 0, 0, 0, 0], "group": "position"},
    {"training_step": 96, "t_c": 20, "a_c": [0, 0, 0, 0, 0, 1.0], "group": "force"},
]


def _write(path, entries):
    path.write_text("".join(json.dumps(e) + "\n" for e in entries))
    return path


def test_replay_gives_the_asked_points_and_corrections_session_by_session(tmp_path):
    coach = ReplayCoach(_write(tmp_path / "c.jsonl", LOGGED))
    targets = np.zeros((50, 6))
    coach.start_session(48)
    first = coach.correct(targets, np.zeros(50))
    assert first[0] == 9 and first[2] == "position" and np.array_equal(first[1], LOGGED[0]["a_c"])
    assert coach.correct(targets, np.zeros(50), 9)[0] == 10
    coach.start_session(96)
    assert coach.correct(targets, np.zeros(50))[0] == 20  # no t_c_asked logged: the executed point
    state = coach.state_dict()
    again = ReplayCoach(tmp_path / "c.jsonl")
    again.load_state_dict(state)
    assert again.cursor == 3 and again.session_step == 96


def test_a_run_that_parts_from_the_logged_one_is_stopped_with_where(tmp_path):
    path = _write(tmp_path / "c.jsonl", LOGGED)
    coach = ReplayCoach(path)
    coach.start_session(48)
    coach.correct(np.zeros((50, 6)), np.zeros(50))
    with pytest.raises(ReplayError, match="ended before all its logged corrections"):
        coach.start_session(96)
    coach = ReplayCoach(path)
    with pytest.raises(ReplayError, match="corrections at step 48, which this run had no session at"):
        coach.start_session(60)


def test_a_logged_session_ends_where_its_corrections_end_and_one_not_logged_is_skipped(tmp_path):
    """A person's run: "done" after the logged corrections; a session they skipped is not in the file."""
    path = _write(tmp_path / "c.jsonl", LOGGED)
    coach = ReplayCoach(path)
    with pytest.raises(SessionSkipped, match="no session at step 24"):
        coach.start_session(24)  # before the first logged session: skipped there
    coach.start_session(48)
    for _ in range(2):
        coach.correct(np.zeros((50, 6)), np.zeros(50))
    with pytest.raises(SessionEnded):
        coach.correct(np.zeros((50, 6)), np.zeros(50))
    with pytest.raises(SessionSkipped, match="no session at step 72"):
        coach.start_session(72)
    coach.start_session(96)
    coach.correct(np.zeros((50, 6)), np.zeros(50))
    with pytest.raises(SessionSkipped, match="all given"):
        coach.start_session(144)
    coach = ReplayCoach(path)
    coach.start_session(48)
    with pytest.raises(ReplayError, match="t_c=9 lies outside this session's 5-step trajectory"):
        coach.correct(np.zeros((5, 6)), np.zeros(5))


@pytest.mark.parametrize(
    "line, message",
    [
        ("{not json", "line 2: not JSON"),
        ('{"training_step": 48, "t_c": 3, "a_c": [1, 2], "group": "position"}', "line 2: a_c must be a list of 6"),
        (
            '{"training_step": 48, "t_c": 3, "a_c": [0, 0, 0, 0, 0, NaN], "group": "force"}',
            "a_c must be a list of 6 finite",
        ),
        (
            '{"training_step": 48, "t_c": -1, "a_c": [0, 0, 0, 0, 0, 0], "group": "force"}',
            "t_c must be an integer >= 0",
        ),
        (
            '{"training_step": 48, "t_c": 3, "a_c": [0, 0, 0, 0, 0, 0], "group": "wrist"}',
            "group must be one of position",
        ),
    ],
)
def test_a_bad_corrections_file_is_refused_naming_the_line(tmp_path, line, message):
    path = tmp_path / "c.jsonl"
    path.write_text(json.dumps(LOGGED[0]) + "\n" + line + "\n")
    with pytest.raises(ReplayError, match=message):
        read_corrections(path)


def test_the_coach_section_checks_the_kind_and_the_replayed_file(tmp_path):
    with pytest.raises(ConfigError, match="coaching.coach.kind='robot'.*one of synthetic, human, replay"):
        CoachSection(kind="robot")
    with pytest.raises(ConfigError, match="coaching.coach.path=.*an existing corrections.jsonl"):
        CoachSection(kind="replay", path=str(tmp_path / "missing.jsonl"))
    with pytest.raises(ConfigError, match="unset unless coaching.coach.kind=replay"):
        CoachSection(path=str(_write(tmp_path / "c.jsonl", LOGGED)))


def _rows(path, drop=WALL_CLOCK_COLUMNS):
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    keep = [i for i, name in enumerate(header) if name not in drop]
    return [header[i] for i in keep], [[line.split(",")[i] for i in keep] for line in lines[1:]]


def test_a_replayed_coached_run_is_the_logged_run(coached_run, tmp_path):
    source = tmp_path / "logged_corrections.jsonl"
    source.write_text((coached_run / "corrections.jsonl").read_text())  # a copy: nothing written beside the run
    train_tiny(tmp_path / "replayed", *COACHED_RUN, "coach=replay", f"coaching.coach.path={source}")
    replayed = tmp_path / "replayed"
    assert (replayed / "corrections.jsonl").read_text() == source.read_text()
    assert _rows(replayed / "coaching.csv") == _rows(coached_run / "coaching.csv")
    assert _rows(replayed / "metrics.csv") == _rows(coached_run / "metrics.csv")


def test_replaying_into_the_file_being_replayed_is_refused_before_training(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    _write(run / "corrections.jsonl", LOGGED)
    before = (run / "corrections.jsonl").read_text()
    result = train_tiny(
        run, *COACHED_RUN, "coach=replay", f"coaching.coach.path={run / 'corrections.jsonl'}", check=False
    )
    assert result.returncode != 0 and "is this run's own corrections.jsonl" in result.stderr
    assert (run / "corrections.jsonl").read_text() == before
