"""benchmarks/throughput.py: its projection on known costs, its summary of the record, its pieces at tiny size."""

import json
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import throughput  # noqa: E402


def test_full_run_projection_weighs_each_cost_as_a_200k_step_run():
    # 1,000 steps with 200 of warm-up: 1 ms per step of collection, 10 ms per update-step
    uncoached = {
        "wall_s": 9.0,
        "env_s": 0.5,
        "sessions": 0,
        "phase_s": {"collect": 0.8, "store": 0.1, "logging": 0.1, "update": 8.0},
    }
    plain = throughput.full_run(uncoached, steps=1000, warmup=200)
    assert plain["hours"] * 3600 == pytest.approx(0.001 * 200_000 + 0.010 * 198_000)
    assert plain["env_share"] == pytest.approx(0.0005 * 200_000 / (plain["hours"] * 3600))
    # coached: 12 ms updates (relabelled), 2 ms of coach steps per env step, 3 s per session, 4 sessions
    coached = {
        "wall_s": 23.6,
        "env_s": 0.5,
        "sessions": 4,
        "phase_s": {"collect": 0.8, "store": 0.1, "logging": 0.1, "update": 9.6, "coach_update": 1.6, "coaching": 12.0},
    }
    full = throughput.full_run(coached, steps=1000, warmup=200, uncoached_update_ms=10.0)
    expected = 0.001 * 200_000 + 0.010 * 3_000 + (0.012 + 0.002) * 195_000 + 3.0 * 40
    assert full["hours"] * 3600 == pytest.approx(expected) and full["session_s"] == pytest.approx(3.0)
    sb3 = throughput.full_run({"wall_s": 10.0, "train_s": 8.0, "env_s": 1.5}, steps=1000, warmup=200)
    assert sb3["hours"] * 3600 == pytest.approx(0.002 * 200_000 + 0.010 * 198_000)


def test_coaching_costs_alone_weigh_the_coached_runs_steps_and_sessions_against_the_uncoached_run():
    # the uncoached run: 0.5 h; the coached run's 2 ms of coach steps per env step from the first session on,
    # 3 s per session at every 5k; its own (drifting) hours play no part
    full = {
        "ours": [{"hours": 0.5}, {"hours": 0.25}],
        "ours_coached": [
            {"hours": 9.0, "coach_update_ms": 2.0, "session_s": 3.0},
            {"hours": 0.1, "coach_update_ms": 0.0, "session_s": 0.0},
        ],
    }
    extra = 0.002 * 195_000 + 3.0 * 40
    assert throughput.coaching_cost_rounds(full) == pytest.approx([1 + extra / 1800, 1.0])


def test_recorded_rounds_rebuild_the_recorded_summary_and_table():
    """The summary and the markdown table are a function of the measured rounds: the record rebuilds exactly."""
    results = ROOT / "benchmarks" / "results"
    recorded = json.loads((results / "throughput.json").read_text())
    rebuilt = throughput.summarise(
        recorded["all_rounds"],
        recorded["env"],
        recorded["update"],
        recorded["steps"],
        recorded["warmup"],
        date=recorded["date"],
        machine=recorded["machine"],
    )
    rebuilt.update({key: recorded[key] for key in ("commit", "dirty", "before")})
    assert json.loads(json.dumps(rebuilt)) == recorded
    table = (results / "throughput.md").read_text()
    command = table.split("Command: `", 1)[1].split("`", 1)[0]
    assert throughput.markdown(rebuilt, command) == table
    for key in (*throughput.TARGETS, "coached_over_uncoached", "env_share"):
        assert f"| `{key}`" in table and f"| {rebuilt[key]:.3f} |" in table
    for key, values in rebuilt["target_rounds"].items():  # each round's value, the median the record's figure
        assert len(values) == recorded["rounds"] and min(values) <= rebuilt[key] <= max(values)
        assert key not in throughput.TARGETS or f"| {min(values):.3f}-{max(values):.3f} |" in table


def test_measured_runs_report_their_rates_time_split_and_sessions(tmp_path, monkeypatch):
    """One round's pieces at the smallest settings: our coached run, SB3's, and the update timing with its profile;
    SB3's runs leave nothing in the temp directory (its default logger makes a folder there per run)."""
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    ours = throughput.ours(512, 256, True, 0, tmp_path)
    assert ours["sessions"] == 2 and 0 < ours["env_s"] < ours["wall_s"] and ours["env_steps_per_s"] > 0
    assert {"collect", "update", "coach_update", "coaching"} <= set(ours["phase_s"])
    parts = ours["session_parts_s"]  # the sessions' parts, from coaching.csv: within the coaching phase's time
    assert set(parts) == set(throughput.SESSION_PARTS) and min(parts.values()) >= 0
    assert 0 < sum(parts.values()) * ours["sessions"] <= ours["phase_s"]["coaching"]
    sb3 = throughput.sb3(512, 256, 1, 0)
    assert sb3["updates"] == 256 and 0 < sb3["env_s"] < sb3["wall_s"] and sb3["train_s"] > 0
    update = throughput.update_benchmark(1)
    assert update["batched"] and "baddbmm" in update["profile"]  # the default path batches the critics
    assert all(update[f"{name}_{kind}_ms"] > 0 for name in ("ours", "torchrl") for kind in ("regular", "coach"))
    assert update["sb3_regular_ms"] > 0 and update["ours_over_torchrl"] > 0
    assert not list(scratch.glob("SB3-*"))


@pytest.mark.parametrize(
    "args, message",
    [
        (["--steps", "100"], "--steps"),
        (["--warmup", "100"], "--warmup"),
        (["--rounds", "0"], "--rounds"),
        (["--threads", "0"], "--threads"),
        (["--threads", "4096"], "--threads"),
    ],
)
def test_throughput_script_rejects_bad_arguments_before_any_work(tmp_path, monkeypatch, capsys, args, message):
    out = tmp_path / "out"
    monkeypatch.setattr(sys, "argv", ["benchmarks/throughput.py", *args, "--out", str(out)])
    with pytest.raises(SystemExit) as stopped:
        throughput.main()
    assert stopped.value.code == 2 and message in capsys.readouterr().err and not out.exists()


def test_busy_machine_warning_names_the_load_it_judged(tmp_path, monkeypatch, capsys):
    """The load is measured once: the warning names the load that left too few cores (it changes from call to call)."""
    loads = iter([0.6, 0.0, 0.0])
    monkeypatch.setattr(throughput, "machine_load", lambda: next(loads))
    monkeypatch.setattr(throughput, "machine_cores", lambda: 2)

    def stop(threads):
        raise KeyboardInterrupt  # the benchmark's work starts here

    monkeypatch.setattr(throughput, "use_threads", stop)
    monkeypatch.setattr(sys, "argv", ["benchmarks/throughput.py", "--threads", "2", "--out", str(tmp_path / "out")])
    with pytest.raises(KeyboardInterrupt):
        throughput.main()
    assert "(load 0.6)" in capsys.readouterr().err


def test_an_earlier_commits_record_is_shown_beside_this_runs_figures(tmp_path):
    """``--before``: the figures of another commit's throughput.json, as it wrote them, in the table's last column."""
    results = ROOT / "benchmarks" / "results"
    recorded = json.loads((results / "throughput.json").read_text())
    earlier = {
        "date": "2026-01-01 00:00",
        "ratio_vs_sb3": 2.345,
        "coaching_costs_over_uncoached": 1.111,
        "coached_over_uncoached": 1.2,
        "env_share": 0.15,
        "env": {"1": 99.0, "16": 461.0},
        "update": {"fused_regular_ms": 10.8, "sb3_regular_ms": 20.5, "other": 1},
    }
    (tmp_path / "throughput.json").write_text(json.dumps(earlier))
    before = throughput.read_before(tmp_path / "throughput.json")
    assert before["file"] == "throughput.json" and before["commit"] is None and "other" not in before["update"]
    table = throughput.markdown({**recorded, "before": {**before, "commit": "88672cbdeadbeef"}}, "cmd")
    current = throughput.read_before(results / "throughput.json")  # a record of today's format reads as well
    assert current["update"]["default_regular_ms"] == recorded["update"]["ours_regular_ms"]
    assert "| `ratio_vs_sb3` |" in table and "| 2.345 |" in table and "`88672cb`" in table and "| 10.80 |" in table
