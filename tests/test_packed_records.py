"""Packed records (rus_coach.analysis.pack): a comparison's run folders in a handful of files, read by
rus_coach.analysis.records as the folders were, unpacked again byte for byte; the recorded comparisons' reports
rebuild from their packed files exactly as committed."""

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "experiments"), str(ROOT / "benchmarks")]

import coaching_effect  # noqa: E402
import reproduce  # noqa: E402
from test_medium_report import HQIS, _records as medium_records  # noqa: E402

from rus_coach.analysis import pack, records  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
RECORDS = ("informative_state", "medium", "pilot_50k", "quick")
"""The recorded comparisons kept as packed records."""
READERS = ("metrics", "coaching", "status", "evaluations", "config", "corrections", "starts", "overrides", "json_files")


def _csv(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:  # as rus_coach.run_logger writes its tables
        writer = csv.DictWriter(f, fieldnames=list(dict.fromkeys(k for row in rows for k in row)))
        writer.writeheader()
        writer.writerows(rows)


def _json(path: Path, value) -> None:
    path.write_text(json.dumps(value, indent=2))


def _evaluation(hqis: list[int], eval_seed: int) -> dict:
    return {
        "phantom": "p0",
        "trials_n": len(hqis),
        "steps": 50,
        "eval_seed": eval_seed,
        "first_hqi_when_none": 51,
        "trials": {"n_hqi_gt": hqis, "err_p": [0.01 * (k + 1) for k in range(len(hqis))]},
        "mean": {"n_hqi_gt": sum(hqis) / len(hqis), "err_p": float("nan")},
        "std": {"n_hqi_gt": 0.5},
    }


def _run(folder: Path, seed: int, *, coached: bool, finished: bool = True) -> Path:
    """A run folder as ``rus_coach.train`` leaves it, with its Hydra files, report, weights and an extra record."""
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(
        f"# resolved from overrides: seed={seed}\nseed: {seed}\ntotal_steps: 96\n"
        "env:\n  phantom: p0\nagent:\n  hidden_sizes:\n  - 32\n  - 32\n"
    )
    _csv(
        folder / "metrics.csv",
        [
            {
                "env_steps": 16 * k,
                "normalized_avg_reward": 0.02 + 0.001 * k,
                **({"loss_qvalue": 1.5 / k} if k > 1 else {}),
                "hqi_rate_gt": 0.0,
            }
            for k in range(1, 6)
        ],
    )
    (folder / "train.log").write_text(
        f"[t0][rus_coach.train][INFO] - training {folder}: 96 env steps\n"
        "[t1][rus_coach.train][INFO] - step 16: normalised reward 0.02\n"
        f"[t2][rus_coach.train][INFO] - resuming {folder}: 96 env steps\n"
    )
    (folder / "report.md").write_text("# report\n")
    (folder / "checkpoint.pt").write_bytes(b"weights")
    (folder / ".hydra").mkdir()
    (folder / ".hydra" / "overrides.yaml").write_text(f"- seed={seed}\n- agent.hidden_sizes=[32,32]\n")
    (folder / ".hydra" / "config.yaml").write_text(f"seed: {seed}\n")
    if coached:
        _csv(
            folder / "coaching.csv",
            [
                {"env_steps": 48, "w_c": 0.02, "coach_quality_after": 4},
                {"env_steps": 96, "w_c": 0.03, "coach_quality_after": 3},
            ],
        )
        (folder / "corrections.jsonl").write_text(
            "".join(
                json.dumps({"training_step": 48, "t_c": t, "a_c": [0.1, -0.2], "group": "position"}) + "\n"
                for t in (3, 9)
            )
        )
        _json(folder / "coaching_diagnostics.json", {"q_by_rating": {"1": 42.0, "4": 50.5}})
        _json(folder / "eval_expert_p0_50trials_seed7.json", _evaluation([2, 3, 4], 7))
    if finished:
        _json(folder / "eval_p0.json", _evaluation([0, 1], 2024))
        _json(folder / "eval_p0_50trials.json", _evaluation([1, 1, 2], 2024))
        _json(folder / "status.json", {"finished": True, "train_wall_s": 12.5, "report": "report.md"})
    return folder


def _record(root: Path) -> Path:
    runs = root / "runs"
    _run(runs / "none" / "seed0", 0, coached=False)
    _run(runs / "every_1k" / "seed0", 0, coached=True)
    _run(runs / "every_1k" / "seed1", 1, coached=True, finished=False)  # killed before its evaluations
    (root / "README.md").write_text("# the report\n")
    return root


def _read(run, name):
    try:
        return json.dumps(getattr(records, name)(run))  # JSON: NaN equals NaN
    except FileNotFoundError as missing:
        return f"missing {Path(str(missing).split()[0]).name}"


def _files(folder: Path) -> dict[str, bytes]:
    return {path.relative_to(folder).as_posix(): path.read_bytes() for path in folder.rglob("*") if path.is_file()}


def test_a_packed_record_reads_as_its_run_folders_and_unpacks_to_their_files(tmp_path):
    record = _record(tmp_path / "record")
    folders = {
        (arm, seed): run for arm, by_seed in records.runs_in(record / "runs").items() for seed, run in by_seed.items()
    }
    before = {key: _files(folder) for key, folder in folders.items()}
    reading = {key: {name: _read(folder, name) for name in READERS} for key, folder in folders.items()}
    report = pack.pack(record)
    assert report["dropped"] == {"report.md": 3, ".hydra/config.yaml": 3} and report["left"] == {"checkpoint.pt": 3}
    assert report["packed"]["eval_*.json"] == 6 and not report["reformatted"]
    assert sorted(p.name for p in record.iterdir()) == [
        "README.md",
        "configs.yaml",
        "corrections.jsonl",
        "evaluations.csv",
        "metrics.csv",
        "runs",
        "runs.jsonl",
    ]
    for (arm, seed), folder in folders.items():
        packed = records.run_at(folder)
        assert packed == records.PackedRun(record, arm, seed) and str(packed) == str(folder)
        assert {name: _read(packed, name) for name in READERS} == reading[arm, seed]
    # the long tables: one row per value, a row's empty cells included; evaluations by their file names' keys
    long = list(csv.DictReader(open(record / "metrics.csv")))
    assert {
        "arm": "none",
        "seed": "0",
        "table": "metrics",
        "env_steps": "16",
        "metric": "loss_qvalue",
        "value": "",
    } in long
    evaluations = list(csv.DictReader(open(record / "evaluations.csv")))
    assert {
        "arm": "every_1k",
        "seed": "0",
        "policy": "expert",
        "phantom": "p0",
        "trials": "50",
        "eval_seed": "7",
        "trial": "2",
        "field": "trials.n_hqi_gt",
        "value": "4",
    } in evaluations
    corrections = [json.loads(line) for line in (record / "corrections.jsonl").read_text().splitlines()]
    assert [(c["arm"], c["seed"], c["t_c"]) for c in corrections] == [
        ("every_1k", 0, 3),
        ("every_1k", 0, 9),
        ("every_1k", 1, 3),
        ("every_1k", 1, 9),
    ]
    configs = (record / "configs.yaml").read_text()
    for (arm, seed), folder in folders.items():  # each run's config.yaml as written, comments included
        assert f"--- # {arm}/seed{seed}\n{(folder / 'config.yaml').read_text()}" in configs

    gone = pack.remove_runs(record)
    assert len(gone) == 0 and _files(record / "runs" / "none" / "seed0") == {"checkpoint.pt": b"weights"}
    assert isinstance(records.run_at(record / "runs" / "none" / "seed0"), records.PackedRun)  # weights are no run
    assert pack.pack(record)["packed"] == {}  # packing again: the same packed runs, nothing left to pack

    out = tmp_path / "unpacked"
    assert pack.unpack(record, out) == [out / "every_1k" / "seed0", out / "every_1k" / "seed1", out / "none" / "seed0"]
    for (arm, seed), files in before.items():
        again = _files(out / arm / f"seed{seed}")
        kept = {
            name: data
            for name, data in files.items()
            if name not in ("report.md", "checkpoint.pt", ".hydra/config.yaml", "train.log")
        }
        assert {name: data for name, data in again.items() if name != "train.log"} == kept
        assert again["train.log"].decode().splitlines() == [
            line
            for line in files["train.log"].decode().splitlines()
            if "] - training " in line or "] - resuming " in line
        ]
    with pytest.raises(FileExistsError, match="write over"):
        pack.unpack(record, out)


def test_runs_as_rus_coach_train_writes_them_unpack_byte_for_byte(trained_run, coached_run, tmp_path):
    record = tmp_path / "record"  # copies: the shared runs are read by other tests
    folders = {
        ("none", 3): Path(shutil.copytree(trained_run, record / "runs" / "none" / "seed3")),
        ("every_10k", 5): Path(shutil.copytree(coached_run, record / "runs" / "every_10k" / "seed5")),
    }
    kept = {
        key: {
            name: (folder / name).read_bytes()
            for name, kind in pack._inventory(folder).items()
            if kind == "packed" and name != "train.log"
        }
        for key, folder in folders.items()
    }
    assert {"corrections.jsonl", "coaching.csv", "eval_p1.json", "config.yaml"} <= set(kept["every_10k", 5])
    report = pack.pack(record)
    assert not report["reformatted"] and report["left"]["checkpoint.pt"] == 2 and report["dropped"]["report.md"] == 2
    pack.remove_runs(record)
    pack.unpack(record, tmp_path / "out")
    for (arm, seed), files in kept.items():
        again = _files(tmp_path / "out" / arm / f"seed{seed}")
        assert {name: data for name, data in again.items() if name != "train.log"} == files
        assert records.starts(tmp_path / "out" / arm / f"seed{seed}") == records.starts(
            trained_run if seed == 3 else coached_run
        )


def test_packing_refuses_what_it_cannot_keep_and_writes_nothing(tmp_path):
    record = _record(tmp_path / "record")
    (record / "runs" / "none" / "seed0" / "notes.txt").write_text("by hand\n")
    with pytest.raises(ValueError, match=r"cannot pack \['notes.txt'\]"):
        pack.pack(record)
    (record / "runs" / "none" / "seed0" / "notes.txt").unlink()
    metrics = record / "runs" / "none" / "seed0" / "metrics.csv"
    metrics.write_bytes(metrics.read_bytes().replace(b"\r\n48,", b"\r\n32,", 1))  # two rows at env step 32
    with pytest.raises(ValueError, match="a row twice at env_steps 32"):
        pack.pack(record)
    assert sorted(p.name for p in record.iterdir()) == ["README.md", "runs"]
    empty = tmp_path / "empty"
    (empty / "runs").mkdir(parents=True)
    with pytest.raises(FileNotFoundError, match="holds no run folder"):
        pack.pack(empty)


def test_hand_written_json_packs_with_its_records_and_is_named(tmp_path):
    record = _record(tmp_path / "record")
    status = record / "runs" / "none" / "seed0" / "status.json"
    status.write_text(json.dumps(json.loads(status.read_text())))  # one line, not indent=2
    report = pack.pack(record)
    assert report["reformatted"] == {"status.json": 1}
    assert records.status(records.run_at(status.parent)) == json.loads(status.read_text())


def test_a_packed_run_names_what_it_lacks_as_its_folder_did(tmp_path):
    record = _record(tmp_path / "record")
    pack.pack(record)
    pack.remove_runs(record)
    killed = records.run_at(record / "runs" / "every_1k" / "seed1")
    assert not records.finished(killed) and records.finished(records.run_at(record / "runs" / "none" / "seed0"))
    with pytest.raises(FileNotFoundError, match="every_1k/seed1/status.json is missing .*not finished"):
        records.status(killed)
    with pytest.raises(FileNotFoundError, match="eval_p0.json is missing"):
        records.evaluation(killed, "p0")
    assert not records.has_evaluation(killed, "p0") and records.has_evaluation(
        killed, "p0", trials=50, eval_seed=7, policy="expert"
    )
    assert records.run_at(record / "runs" / "none" / "seed9") == record / "runs" / "none" / "seed9"  # not packed
    assert list(records.runs_in(record / "runs")) == ["every_1k", "none"]
    (record / "metrics.csv").write_text((record / "metrics.csv").read_text() + "other,0,metrics,16,x,1\n")
    with pytest.raises(ValueError, match="run other/seed0 is not in runs.jsonl"):
        records.metrics(killed)


def test_a_report_is_the_same_from_run_folders_and_from_their_packed_record(tmp_path):
    runs = medium_records(tmp_path)  # test_medium_report's hand-made records of a medium comparison
    readme = coaching_effect.medium_report(runs, tmp_path, list(HQIS), [0, 1, 2]).read_bytes()
    summary = (tmp_path / "summary.json").read_bytes()
    assert pack.pack(tmp_path)["reformatted"]["status.json"] == 12  # written there without indent=2
    pack.remove_runs(tmp_path)
    assert not runs.exists()
    assert coaching_effect.medium_report(runs, tmp_path, list(HQIS), [0, 1, 2]).read_bytes() == readme
    assert (tmp_path / "summary.json").read_bytes() == summary
    assert "| none | seed2 | yes | 1x | 0x | 0.50 |" in readme.decode()  # train.log's start lines packed


def test_the_packer_is_a_command(tmp_path):
    record = _record(tmp_path / "record")
    command = [sys.executable, "-m", "rus_coach.analysis.pack"]
    packed = subprocess.run(
        [*command, str(record), "--remove-runs"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert packed.returncode == 0, packed.stderr
    files = "runs.jsonl, configs.yaml, metrics.csv, evaluations.csv, corrections.jsonl"
    assert f"packed 3 runs into {files}" in packed.stdout
    assert "dropped: .hydra/config.yaml x3, report.md x3" in packed.stdout
    unpacked = subprocess.run(
        [*command, str(record), "--unpack", str(tmp_path / "out")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert unpacked.returncode == 0 and "unpacked 3 runs" in unpacked.stdout
    refused = subprocess.run(
        [*command, str(tmp_path / "nowhere")], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert refused.returncode == 2 and "is not a folder" in refused.stderr


# --- the recorded comparisons ---


def _copy_record(name: str, to: Path, *extra: str) -> Path:
    """The packed files of a recorded comparison (and the hand-written inputs of its report) in ``to``: no run
    folder, nothing else."""
    to.mkdir(parents=True)
    for file in (*records.PACKED.values(), *extra):
        if (RESULTS / name / file).is_file():
            shutil.copy(RESULTS / name / file, to / file)
    return to


@pytest.mark.parametrize("name", RECORDS)
def test_recorded_comparisons_are_packed_records(name):
    folder = RESULTS / name
    assert not (folder / "runs").exists()
    runs = records.runs_in(folder / "runs")
    assert runs and all(
        isinstance(run, records.PackedRun)
        and records.finished(run)
        and records.metrics(run)
        and records.evaluations(run)
        for by_seed in runs.values()
        for run in by_seed.values()
    )


def test_the_medium_report_rebuilds_from_its_packed_record(tmp_path):
    out = _copy_record("medium", tmp_path / "medium", "PLAN.md", "discussion.md")
    scale = coaching_effect.SCALES["medium"]
    coaching_effect.medium_report(out / "runs", out, scale["schedules"], scale["seeds"])
    for name in ("README.md", "summary.json"):
        assert (out / name).read_bytes() == (RESULTS / "medium" / name).read_bytes(), name
    assert (out / "learning_curves.png").stat().st_size > 10_000


def test_the_quick_table_and_the_coaching_effect_summary_rebuild_from_their_packed_record(tmp_path):
    out = _copy_record("quick", tmp_path / "quick", "discussion.md", "summary.json")
    recorded = json.loads((out / "summary.json").read_text())  # what --report-only keeps: the sweep's machine
    reproduce.report(
        "quick",
        recorded["policies"],
        recorded["seeds"],
        out,
        recorded["command"],
        recorded["sweep_wall_s_this_invocation"],
        recorded["steps"],
        recorded["machine"],
    )
    for name in ("README.md", "summary.json", "table1.csv", "table1.md", "table1.tex"):
        assert (out / name).read_bytes() == (RESULTS / "quick" / name).read_bytes(), name
    summary = tmp_path / "coaching_effect"
    built = subprocess.run(
        [
            sys.executable,
            "experiments/coaching_effect.py",
            "--scale",
            "quick",
            "--report-only",
            "--runs",
            str(out / "runs"),
            "--out",
            str(summary),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert built.returncode == 0, built.stderr
    for name in ("summary.json", "summary.md"):
        assert (summary / name).read_bytes() == (RESULTS / "coaching_effect" / name).read_bytes(), name


def _mean(run, phantom: str, key: str, **which) -> float:
    return float(records.trials(run, phantom, key, **which).mean())


def test_the_informative_state_tables_come_from_its_packed_record():
    """Its README is written by hand: every seed's row of its two tables is what the packed evaluations give."""
    folder = RESULTS / "informative_state"
    text = (folder / "README.md").read_text()
    for arm, eval_seeds in (("none", (4242, 2024)), ("ln_per_optimizer", (9001, 2024))):
        for eval_seed in eval_seeds:
            for seed in (0, 1):
                run = records.run_at(folder / "runs" / arm / f"seed{seed}")
                which = {"trials": 50, "eval_seed": eval_seed}
                cells = []
                for phantom in ("p0", "p1"):
                    hqis = records.trials(run, phantom, "n_hqi_gt", **which)
                    cells += [
                        f"{hqis.mean():.2f}",
                        str(int((hqis > 0).sum())),
                        f"{_mean(run, phantom, 'first_hqi_step_gt', **which):.1f}",
                    ]
                    if phantom == "p0":
                        cells.append(
                            f"{1e3 * _mean(run, 'p0', 'err_p', **which):.1f} / "
                            f"{_mean(run, 'p0', 'err_o', **which):.3f} / "
                            f"{_mean(run, 'p0', 'err_f', **which):.2f}"
                        )
                shown = f"**{eval_seed}**" if eval_seed != 2024 else str(eval_seed)
                assert f"| {seed} | {shown} | " + " | ".join(cells) + " |" in text, (arm, seed, eval_seed)


def test_the_pilot_comparison_comes_from_its_packed_record():
    """The pilot README is written by hand: its round-4 comparison is pilot_summary.py's on the packed runs."""
    runs = RESULTS / "pilot_50k" / "runs"
    groups = [
        ",".join(str(runs / arm / f"seed{k}") for k in range(4))
        for arm in ("every_1k_v2_noterm_mixed_kl0.125_ln", "none_noterm_ln")
    ]
    result = subprocess.run(
        [sys.executable, "experiments/pilot_summary.py", "--compare", *groups],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    comparison = json.loads(result.stdout)
    first, count = comparison["first_hqi_step_gt"], comparison["n_hqi_gt"]
    assert (round(first["p"], 3), round(first["difference"], 1)) == (0.029, -1.9)  # "p = 0.029 ... -1.9 steps"
    assert round(count["p"], 2) == 0.21 and count["pooled_trials_with_hqi"] == [30, 16]  # "30 of 200 ... 16"
    assert [round(m, 3) for m in count["pooled_mean"]] == [0.515, 0.335]
    text = (RESULTS / "pilot_50k" / "README.md").read_text()
    assert "0.80 / 0.24; 1.60 / 0.32; 0.20 / 0.62; 0.00 / 0.88" in text  # the table's HQIs per trial, 10 / 50
    ten = [
        _mean(records.run_at(runs / "every_1k_v2_noterm_mixed_kl0.125_ln" / f"seed{k}"), "p0", "n_hqi_gt")
        for k in range(4)
    ]
    assert [f"{v:.2f}" for v in ten] == ["0.80", "1.60", "0.20", "0.00"]
