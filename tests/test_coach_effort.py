"""Coach effort, counted (issue 40, item 3): sessions, corrections, corrected steps into R^c and the seconds the
coach took to answer, cumulative in every coaching.csv row, in status.json, the learning-speed figures and the
report."""

import json

import numpy as np


from rus_coach.analysis import records
from rus_coach.analysis.learning_speed import effort_at, learning_speed
from rus_coach.coaching.program import EFFORT
from rus_coach.storage.checkpoint import load_checkpoint


def _session(step, sessions, corrections, rows, skipped=0, answer_s=0.0):
    given = (sessions, skipped, corrections, rows, answer_s)
    return {"env_steps": str(step), **{f"effort_{name}": str(value) for name, value in zip(EFFORT, given)}}


def test_the_effort_at_a_step_is_that_of_the_sessions_before_it_and_nothing_before_the_first():
    rows = [_session(1000, 1, 2, 10), _session(2000, 2, 3, 16)]
    effort = effort_at(rows, [0, 999, 1000, 1001, 2000, 9000])
    # a session at an evaluation's step runs after that step's updates: the actor evaluated there has not used it
    assert effort["corrections"].tolist() == [0, 0, 0, 2, 2, 3]
    assert effort["rows"].tolist() == [0, 0, 0, 10, 10, 16] and set(effort) == set(EFFORT)


def test_a_coached_runs_sessions_count_what_the_coach_gave_cumulatively(coached_run):
    rows = records.coaching(coached_run)
    assert len(rows) == 2

    def column(name):
        return np.array([float(row[name]) for row in rows])

    assert column("effort_sessions").tolist() == column("coach_sessions").tolist() == [1, 2]
    assert column("effort_corrections").tolist() == np.cumsum(column("coach_corrections")).tolist()
    assert column("effort_rows").tolist() == np.cumsum(column("coach_segment_steps")).tolist()
    assert np.all(np.diff(column("effort_answer_s")) >= 0) and np.all(column("coach_answer_s") >= 0)
    # the counts are what the run kept: the logged corrections, and R^c's rows (far below its size here)
    logged = (coached_run / "corrections.jsonl").read_text().splitlines()
    assert column("effort_corrections")[-1] == len(logged) >= 2
    checkpoint = load_checkpoint(coached_run / "checkpoint.pt")
    assert column("effort_rows")[-1] == len(checkpoint["coaching"]["buffer"]["observation"])
    assert checkpoint["coaching"]["effort"]["corrections"] == len(logged)

    status = json.loads((coached_run / "status.json").read_text())
    last = {name.removeprefix("effort_"): float(value) for name, value in rows[-1].items() if name.startswith("effort")}
    assert {name.removeprefix("effort_"): value for name, value in status["coaching_effort"].items()} == last
    speed = learning_speed(coached_run)
    assert speed["effort"] == last  # the totals: every session of the run
    for key in (50, 80):
        at = speed[f"corrections_to_{key}"]
        assert at is None if speed[f"censored_{key}"] else at in {0.0, *column("effort_corrections")}
    report = (coached_run / "report.md").read_text()
    assert f"{last['corrections']:.0f} corrections, {last['rows']:.0f} corrected steps into R^c" in report


def test_an_uncoached_run_reports_no_effort(trained_run):
    status = json.loads((trained_run / "status.json").read_text())
    assert status["coaching_effort"] == {} and "effort" not in status["learning_speed"]
    assert "corrections" not in (trained_run / "report.md").read_text()
