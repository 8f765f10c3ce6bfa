"""``logger.compare_to``: a run's report draws another run's learning-speed curve beside its own (make demo: the
uncoached run of the same seed), and a run recorded otherwise is refused before any work."""

import pytest

from conftest import COACHED, train_tiny
from rus_coach.config import saved_config
from rus_coach.storage.checkpoint import load_checkpoint
from test_refused_before_work import _refused

SAME_CURVE = ("seed=3", "logger.eval_every=2500")
"""The shared uncoached run's seed and curve cadence (conftest's UNCOACHED_RUN): its curve at 0 and 96."""


def test_a_coached_run_draws_the_uncoached_curve_of_its_seed_beside_its_own_and_says_how_they_differ(
    trained_run, tmp_path
):
    run = tmp_path / "coached"
    train_tiny(run, *COACHED, *SAME_CURVE, "logger.video=false", f"logger.compare_to={trained_run}")
    report = (run / "report.md").read_text()
    said = f"Beside it in the figure, uncoached from the same seed (`{trained_run}`), over the 96 env steps both"
    assert said in report
    assert (run / "eval_curve.png").stat().st_size > 0
    # the check is the run's start's: its checkpoint loads (evaluate, resume) wherever the compared run went since
    payload = load_checkpoint(run / "checkpoint.pt")
    payload["config"]["logger"]["compare_to"] = str(tmp_path / "moved")
    assert saved_config(payload).logger.compare_to == str(tmp_path / "moved")


@pytest.mark.parametrize(
    "overrides, allowed",
    [
        (("seed=4", "logger.eval_every=2500"), "a run recorded as this one is (seed=3 there, 4 here)"),
        ((*SAME_CURVE, "logger.curve_trials=3"), "(logger.curve_trials=2 there, 3 here)"),
        (("seed=3", "logger.eval_every=0"), "None unless logger.eval_every > 0"),
    ],
)
def test_a_compared_run_recorded_otherwise_is_refused_naming_what_differs(trained_run, overrides, allowed):
    message = _refused(*overrides, f"logger.compare_to={trained_run}")
    assert message.startswith(f"logger.compare_to='{trained_run}' is not allowed: ") and allowed in message


def test_a_compared_run_that_is_not_there_is_refused(tmp_path):
    message = _refused(*SAME_CURVE, f"logger.compare_to={tmp_path / 'nothing'}")
    assert "is not allowed: a finished run's folder" in message and "eval_curve.csv" in message
