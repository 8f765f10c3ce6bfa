"""``python -m rus_coach.evaluate`` never overwrites a run's records, and refuses every bad argument in one line
before any work."""

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rus_coach import evaluate
from rus_coach.analysis import records
from conftest import ROOT


def _copy(run: Path, tmp_path: Path) -> Path:
    """The shared run, copied: a test that writes beside a run's records must not write into the shared one."""
    return Path(shutil.copytree(run, tmp_path / "run"))


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


def _evaluate(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rus_coach.evaluate", *args], cwd=ROOT, capture_output=True, text=True, timeout=600
    )


@pytest.fixture
def no_work(monkeypatch):
    """Building an env or evaluating fails the test: a refusal must come before any work."""

    def work(*args, **kwargs):
        raise AssertionError("work started before the refusal")

    monkeypatch.setattr(evaluate, "EvaluationProtocol", work)
    monkeypatch.setattr(evaluate, "make_env", work)


def _refusal(argv: list[str]) -> str:
    """The one line ``rus_coach.evaluate`` exits with on ``argv``."""
    with pytest.raises(SystemExit) as exit_:
        evaluate.main(argv)
    message = str(exit_.value.code)
    assert message.startswith("invalid evaluation arguments: ") and "\n" not in message, message
    return message


def test_evaluate_writes_beside_the_run_under_a_name_of_its_own_and_leaves_the_runs_records(trained_run, tmp_path):
    run = _copy(trained_run, tmp_path)
    before = _digests(run)
    own = records.evaluation(run, "p1")  # what report.md shows: the run's own evaluation, logger.eval_trials=2

    result = _evaluate(f"checkpoint={run / 'checkpoint.pt'}", "env=p1")  # the command: 10 trials
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == f"wrote {run / 'eval_p1_10trials.json'}"
    result = _evaluate(f"checkpoint={run}", "env=p1", "trials=3", "eval_seed=7")
    assert result.returncode == 0, result.stderr

    after = _digests(run)
    assert {name: after[name] for name in before} == before  # every record of the run as it was
    assert set(after) - set(before) == {"eval_p1_10trials.json", "eval_p1_3trials_seed7.json"}
    assert records.evaluation(run, "p1") == own and own["trials_n"] == 2
    assert records.evaluation(run, "p1", trials=10)["trials_n"] == 10
    assert records.evaluation(run, "p1", trials=3, eval_seed=7)["eval_seed"] == 7
    evaluations = {name for name in after if name.startswith("eval_") and name.endswith(".json")}
    assert set(records.evaluations(run)) == evaluations  # each evaluation's name is read (eval_curve.csv: a table)


def test_evaluate_refuses_to_overwrite_a_file_without_overwrite_true(trained_run, tmp_path, no_work):
    run = _copy(trained_run, tmp_path)
    elsewhere, beside = tmp_path / "eval.json", run / "eval_p1_10trials.json"
    for path in (elsewhere, beside):
        path.write_text("kept")
    message = _refusal([f"checkpoint={run}", "env=p1", f"out={elsewhere}"])
    assert message.endswith(f"out={str(elsewhere)!r} is not allowed: the file exists (overwrite=true replaces it)")
    message = _refusal([f"checkpoint={run}", "env=p1"])  # the default name, already written by an earlier evaluate
    assert message.endswith(f"out={str(beside)!r} is not allowed: the file exists (overwrite=true replaces it)")
    assert elsewhere.read_text() == beside.read_text() == "kept"


def test_evaluate_overwrites_a_later_evaluation_when_told_to(trained_run, tmp_path):
    run = _copy(trained_run, tmp_path)
    later = run / "eval_p0_2trials.json"
    later.write_text("an earlier evaluate's")
    evaluate.main([f"checkpoint={run}", "trials=2", "overwrite=true"])
    assert json.loads(later.read_text())["trials_n"] == 2


@pytest.mark.parametrize(
    "name, why",
    [
        ("eval_p1.json", "in the run's folder an evaluation is named for what it is"),  # the run's own
        ("eval_scripted_p1.json", "in the run's folder an evaluation is named for what it is"),  # a reference's
        ("eval_p0_10trials.json", "in the run's folder an evaluation is named for what it is"),  # another phantom
        ("eval_p1_50trials.json", "in the run's folder an evaluation is named for what it is"),  # other trials
        ("report.md", "it is one of the run's own records, never overwritten"),
        ("status.json", "it is one of the run's own records, never overwritten"),
    ],
)
def test_evaluate_never_overwrites_a_runs_own_records_even_when_told_to(trained_run, tmp_path, no_work, name, why):
    run = _copy(trained_run, tmp_path)
    before = _digests(run)
    message = _refusal([f"checkpoint={run}", "env=p1", f"out={run / name}", "overwrite=true"])
    assert f"out={str(run / name)!r} is not allowed: {why}" in message
    assert _digests(run) == before


def test_evaluate_cli_refuses_the_runs_own_evaluation_in_one_line(trained_run, tmp_path):
    run = _copy(trained_run, tmp_path)
    before = _digests(run)
    result = _evaluate(f"checkpoint={run}", "env=p1", f"out={run / 'eval_p1.json'}")
    assert result.returncode != 0 and not result.stdout
    seed = records.config(run)["eval_seed"]
    assert result.stderr.strip().splitlines() == [
        f"invalid evaluation arguments: out={str(run / 'eval_p1.json')!r} is not allowed: in the run's folder an "
        f"evaluation is named for what it is (eval_p1_10trials.json or eval_p1_10trials_seed{seed}.json for this "
        "one; eval_p1.json is the run's own)"
    ]
    assert _digests(run) == before


BAD_ARGUMENTS = [  # argv, the refusal ({run}: the run folder, {tmp}: the test's folder)
    (["checkpoint={tmp}/none"], "checkpoint='{tmp}/none' is not allowed: a checkpoint file or a run folder"),
    ([], "checkpoint=PATH is required"),
    (["checkpoint={run}", "env=p9"], "env='p9' is not allowed: one of ['p0', 'p1']"),
    (["checkpoint={run}", "trials=0"], "trials=0 is not allowed: an integer >= 1"),
    (["checkpoint={run}", "trials=abc"], "trials='abc' is not allowed: an integer >= 1"),
    (["checkpoint={run}", "steps=-5"], "steps=-5 is not allowed: an integer >= 1"),
    (["checkpoint={run}", "eval_seed=-1"], "eval_seed=-1 is not allowed: null (the checkpoint's own) or an integer"),
    (["checkpoint={run}", "eval_seed=4294967296"], "eval_seed=4294967296 is not allowed: null (the checkpoint's"),
    (["checkpoint={run}", "eval_seed=1.5"], "eval_seed='1.5' is not allowed: null (the checkpoint's own) or an"),
    (["checkpoint={run}", "overwrite=maybe"], "overwrite='maybe' is not allowed: true or false"),
    (["checkpoint={run}", "trails=3"], "'trails' is not an argument: one of ['checkpoint', 'env', 'trials'"),
    (["checkpoint={run}", "out={tmp}/none/eval.json"], "out='{tmp}/none/eval.json' is not allowed: a file in an"),
    (["checkpoint={run}", "steps=20"], "steps=20 is not allowed without out=PATH"),
]


@pytest.mark.parametrize(
    "argv, message", BAD_ARGUMENTS, ids=[a[-1] if a else "no_checkpoint" for a, _ in BAD_ARGUMENTS]
)
def test_evaluate_refuses_a_bad_argument_in_one_line_before_any_work(trained_run, tmp_path, no_work, argv, message):
    run = _copy(trained_run, tmp_path)
    before = _digests(run)
    names = {"run": run, "tmp": tmp_path}
    refusal = _refusal([arg.format(**names) for arg in argv])
    assert message.format(**names) in refusal
    assert _digests(run) == before and sorted(p.name for p in tmp_path.iterdir()) == ["run"]
