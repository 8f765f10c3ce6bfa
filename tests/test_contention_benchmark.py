"""benchmarks/contention.py: its summary of given rounds, its argument checks, and a tiny run end to end (the
record's structure, not its timings: those are the benchmark's, on an idle machine)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import contention  # noqa: E402


def scenario(*walls: float, stopped: tuple[bool, ...] = (), digest: str = "same") -> dict:
    """A scenario's record as ``run_scenario`` gives it, from its runs' wall times (``stopped``: at --cap)."""
    stopped = stopped or (False,) * len(walls)
    runs = [
        {"wall_s": wall, "stopped": stop}
        | (
            {}
            if stop
            else {"metrics_sha256": digest, "threads_at_start": 2, "threads_at_end": 1, "changes": [[1.5, 1]]}
        )
        for wall, stop in zip(walls, stopped)
    ]
    return {"wall_s": max(walls), "censored": any(stopped), "runs": runs}


def rounds(following_later: float = 13.0, digest: str = "same") -> list[dict]:
    """Three rounds: ``start_only`` 2-2.5x slower beside a busy process and stopped at 3x beside a twin,
    ``following`` 1.2-1.45x (``following_later``: its busy_later time, alone 10 s)."""
    return [
        {
            "start_only": {
                "alone": scenario(10.0 + i),
                "busy_start": scenario(2 * (10.0 + i)),
                "busy_later": scenario(2.5 * (10.0 + i)),
                "twin": scenario(30.0 + 3 * i, 30.0 + 3 * i, stopped=(True, True)),
            },
            "following": {
                "alone": scenario(10.0),
                "busy_start": scenario(12.0),
                "busy_later": scenario(following_later, digest=digest if i == 2 else "same"),
                "twin": scenario(12.0, 14.5 - i),
            },
        }
        for i in range(3)
    ]


ARMS, SCENARIOS = ["start_only", "following"], ["alone", "busy_start", "busy_later", "twin"]


def test_the_summary_is_per_round_ratios_medians_and_the_targets_on_the_following_arm():
    summary = contention.summarise(rounds(), ARMS, SCENARIOS)
    following = summary["contended_over_alone"]["following"]
    assert following["busy_later"]["median"] == pytest.approx(1.3) and not following["busy_later"]["lower_bound"]
    assert following["twin"]["rounds"] == pytest.approx([1.45, 1.35, 1.25])  # the slower of the two runs
    before = summary["contended_over_alone"]["start_only"]
    assert before["busy_start"]["median"] == pytest.approx(2.0)
    assert before["twin"]["lower_bound"] and before["twin"]["median"] == pytest.approx(3.0)  # stopped at --cap
    alone = summary["alone_over_first_arm"]["following"]
    assert alone["median"] == pytest.approx(10 / 11) and alone["rounds"] == pytest.approx([1.0, 10 / 11, 10 / 12])
    targets = summary["targets"]
    assert targets["contended_over_alone"] == {"value": pytest.approx(1.35), "scenario": "twin", "met": True}
    assert targets["alone_over_baseline"]["met"] and summary["same_metrics"]


def test_a_miss_and_other_numbers_are_said():
    summary = contention.summarise(rounds(following_later=16.0, digest="other"), ARMS, SCENARIOS)
    target = summary["targets"]["contended_over_alone"]
    assert target["scenario"] == "busy_later" and target["value"] == pytest.approx(1.6) and not target["met"]
    assert not summary["same_metrics"]  # one run's metrics.csv differs from the others'
    # without start_only first there is no cost alone to judge; without following, no target at all
    assert "alone_over_baseline" not in contention.summarise(rounds(), ARMS[::-1], SCENARIOS)["targets"]
    only_before = [{"start_only": r["start_only"]} for r in rounds()]
    assert contention.summarise(only_before, ["start_only"], SCENARIOS)["targets"] == {}


def test_the_markdown_leads_with_the_targets_and_marks_lower_bounds():
    result = {
        "machine": {key: "x" for key in ("processor", "cpu_model", "cpu_capability", "cpus", "torch", "numba")}
        | {"python": "3", "platform": "p"},
        "summary": contention.summarise(rounds(following_later=16.0), ARMS, SCENARIOS),
        "arms": ARMS,
        "scenarios": SCENARIOS,
        "records": rounds(following_later=16.0),
        "rounds": 3,
        "steps": 640,
        "warmup": 256,
        "tiny": False,
        "lead_s": 2.0,
        "later": 0.3,
        "cap": 3.0,
        "date": "2026-12-22 08:00",
        "commit": "abcdef0123",
        "dirty": False,
    }
    text = contention.markdown(result, "python benchmarks/contention.py")
    targets = text.index("## Targets")
    assert "MISSED" in text[targets : text.index("## Time beside")]
    assert "| `start_only` | 11.0 | 1.000 (1.000-1.000) | 2.00 (2.00-2.00) | 2.50 (2.50-2.50) | >= 3.00" in text
    assert "stopped at --cap" in text and "`abcdef0`" in text


@pytest.mark.parametrize(
    "arguments, named",
    [
        (["--arms", "start_only,nope"], "--arms"),
        (["--arms", "following,following"], "--arms"),
        (["--scenarios", "busy_start"], "--scenarios"),  # no alone time to compare with
        (["--warmup", "100"], "--warmup"),
        (["--steps", "256", "--warmup", "256"], "--steps"),
        (["--cap", "1"], "--cap"),
        (["--later", "1.5"], "--later"),
    ],
)
def test_bad_arguments_are_refused_before_any_run(monkeypatch, capsys, arguments, named):
    monkeypatch.setattr(sys, "argv", ["benchmarks/contention.py", *arguments])
    with pytest.raises(SystemExit) as stopped:
        contention.main()
    assert stopped.value.code == 2 and named in capsys.readouterr().err


def test_a_tiny_benchmark_writes_its_record(tmp_path):
    out = tmp_path / "out"
    command = [
        sys.executable,
        str(ROOT / "benchmarks" / "contention.py"),
        "--tiny",
        "--steps",
        "32",
        "--warmup",
        "16",
        "--rounds",
        "1",
        "--arms",
        "following",
        "--scenarios",
        "alone,busy_later",
        "--out",
        str(out),
    ]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    record = json.loads((out / "contention.json").read_text())
    assert record["arms"] == ["following"] and record["scenarios"] == ["alone", "busy_later"] and record["tiny"]
    cell = record["summary"]["contended_over_alone"]["following"]["busy_later"]
    assert set(cell) == {"median", "min", "max", "rounds", "lower_bound"} and len(cell["rounds"]) == 1
    run = record["records"][0]["following"]["alone"]["runs"][0]
    assert run["following"] and run["env"] == {} and run["updates"] == 16  # the suite's OMP_NUM_THREADS not passed
    assert run["threads_at_start"] >= 1 and len(run["metrics_sha256"]) == 64
    assert record["summary"]["same_metrics"] and set(record["machine"]) >= {"cpu_model", "cpus", "torch"}
    text = (out / "contention.md").read_text()
    assert text.startswith("# A training run on a shared machine") and "## Targets" in text
    assert str(tmp_path) not in text and "--out out" in text  # no absolute paths in the record
