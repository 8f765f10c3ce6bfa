"""Run records: every run folder keeps its resolved config, and no record holds an absolute path."""

import re
from pathlib import Path

from omegaconf import OmegaConf

from rus_coach.analysis import records
from rus_coach.config import saved_config
from rus_coach.storage.checkpoint import load_checkpoint

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

ABSOLUTE = re.compile(r"(?<![\w.])/(tmp|work|home|root|Users|private|var|mnt)/")


def test_a_run_folder_keeps_its_resolved_config_without_absolute_paths(trained_run):
    run = trained_run  # trained with seed=3 resume=auto (tests/conftest.py)
    text = (run / records.CONFIG).read_text()
    assert str(run.parent) not in text and not ABSOLUTE.search(text)
    own = OmegaConf.to_container(OmegaConf.structured(saved_config(load_checkpoint(run))))
    assert records.config(run) == own
    assert records.config(run)["seed"] == 3 and records.config(run)["total_steps"] == 96
    assert records.config(run)["resume"] == "auto"
    assert records.status(run)["report"] == "report.md"


def test_evaluation_files_are_named_by_phantom_trials_seed_and_policy(tmp_path):
    assert records.evaluation_path(tmp_path, "p0").name == "eval_p0.json"
    assert records.evaluation_path(tmp_path, "p1", trials=50).name == "eval_p1_50trials.json"
    assert records.evaluation_path(tmp_path, "p0", trials=50, eval_seed=4242).name == "eval_p0_50trials_seed4242.json"
    assert records.evaluation_path(tmp_path, "p0", policy="expert").name == "eval_expert_p0.json"


def test_recorded_runs_keep_their_config_and_no_absolute_paths():
    # the recorded comparisons' runs, packed (rus_coach.analysis.pack) beside their reports
    runs = [
        run
        for index in sorted(RESULTS.rglob("runs.jsonl"))
        for by_seed in records.runs_in(index.parent / records.RUNS).values()
        for run in by_seed.values()
    ]
    assert len(runs) >= 40 and all(isinstance(run, records.PackedRun) for run in runs)
    for run in runs:
        cfg = records.config(run)
        assert {"seed", "total_steps", "env"} <= set(cfg), run
        assert cfg["seed"] == run.seed, run
    for path in RESULTS.rglob("*"):
        if path.is_file() and path.suffix in (".json", ".md", ".csv", ".log", ".yaml", ".txt", ".jsonl"):
            assert not ABSOLUTE.search(path.read_text()), path
