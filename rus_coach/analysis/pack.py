"""A recorded comparison's run folders packed into a handful of files, and unpacked again.

    python -m rus_coach.analysis.pack RECORD [--remove-runs]    # RECORD/runs/<arm>/seed<k>/ -> RECORD/runs.jsonl ...
    python -m rus_coach.analysis.pack RECORD --unpack OUT        # RECORD's runs -> OUT/<arm>/seed<k>/

The packed files are :mod:`rus_coach.analysis.records`' (its docstring gives their layout); reports read them
through it as they read run folders. Packing reads every run of ``RECORD/runs/`` and every run already packed in
RECORD through ``records``, writes the packed files and reads them back: every packed run must give the records it
was packed from, or nothing is written. Unpacking renders a run's files from its records (:func:`run_files`):
byte for byte a folder that ``rus_coach.train`` wrote (packing names any file it would write differently). A run
both packed and in a folder must be the same run in both.

Of a run folder, the record keeps ``config.yaml``, ``metrics.csv``, ``coaching.csv``, ``status.json``, every
``eval_*.json``, ``corrections.jsonl``, its other ``*.json`` records, ``.hydra/overrides.yaml`` and the lines of
``train.log`` where the run was started; it drops (:data:`DROPPED`) what repeats the rest or that no report reads,
and leaves in place the outputs never committed (:data:`LEFT`: weights, figures, videos). Any other file stops the
packing, named. ``--remove-runs`` then deletes from the run folders what the record holds or drops, and the
folders left empty.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import re
import shutil
import tempfile
from collections import Counter
from fnmatch import fnmatch
from pathlib import Path

from rus_coach.analysis import records
from rus_coach.analysis.records import PACKED, RUNS, TABLES, PackedRun, Run

KEPT = (
    "config.yaml",
    "metrics.csv",
    "coaching.csv",
    "eval_curve.csv",
    "status.json",
    "eval_*.json",
    "corrections.jsonl",
    "*.json",
    "train.log",
    ".hydra/overrides.yaml",
)
"""The files of a run folder that the packed record holds; of ``train.log`` only the lines where the run was
started (its other lines are progress lines that repeat ``metrics.csv`` and the evaluations)."""
DROPPED = {
    "report.md": "the end-of-training summary of the records kept; nothing reads it",
    ".hydra/config.yaml": "the config before resolution; config.yaml is the same config resolved",
    ".hydra/hydra.yaml": "Hydra's own settings of the run",
}
"""What packing drops, and why."""
LEFT = ("checkpoint.pt", "*.png", "*.mp4", "wandb/*", "events.out.tfevents.*", "*.tmp")
"""Outputs never committed (.gitignore): packing leaves them in the run folders."""
CONFIGS_HEADER = (
    "# Each run's config.yaml as written, after a '--- # <arm>/seed<k>' line: the packed record of\n"
    "# rus_coach.analysis.pack, read by rus_coach.analysis.records.\n"
)


def pack(record: Path) -> dict[str, Counter]:
    """Pack every run of ``record`` (its ``runs/`` folders and the runs already packed there) into ``record``'s
    packed files; returns what was packed, dropped and left, per file name, and which files unpacking will write
    with other bytes (the same records: JSON written by hand rather than with ``indent=2``, say)."""
    record = Path(record)
    folders = _folders(record / RUNS)
    runs = records.runs_in(record / RUNS)
    if not runs:
        raise FileNotFoundError(f"{record / RUNS} holds no run folder <arm>/seed<k>/ and {record} no packed run")
    report = {"packed": Counter(), "dropped": Counter(), "left": Counter(), "reformatted": Counter()}
    for (arm, seed), folder in folders.items():
        kinds = _inventory(folder)
        if not isinstance(runs[arm][seed], PackedRun):
            for name, kind in kinds.items():
                report[kind]["eval_*.json" if kind == "packed" and name.startswith("eval_") else name] += 1
        elif "packed" in kinds.values() and _rendered(folder) != _rendered(runs[arm][seed]):
            # a run packed before and unpacked again must be the same run (a folder of weights alone is no run)
            raise ValueError(f"{folder} is not the run packed as {arm}/seed{seed} in {record}: remove one of them")
    texts = _serialise([(arm, seed, run) for arm, by_seed in runs.items() for seed, run in by_seed.items()])
    with tempfile.TemporaryDirectory(dir=record, prefix=".pack-") as scratch:
        for name, text in texts.items():
            (Path(scratch) / name).write_text(text)
        for arm, by_seed in runs.items():
            for seed, run in by_seed.items():
                report["reformatted"].update(_verify(run, PackedRun(Path(scratch), arm, seed)))
        for name in PACKED.values():
            if (Path(scratch) / name).is_file():
                shutil.move(Path(scratch) / name, record / name)
            elif (record / name).is_file():
                (record / name).unlink()
    return report


def run_files(run: Run) -> dict[str, bytes]:
    """The files of ``run`` as its folder holds them, rendered from what ``records`` reads of it (``train.log``:
    its start lines only)."""
    files = {}
    try:
        files[records.CONFIG] = records.config_text(run)
    except FileNotFoundError:
        pass
    for table in TABLES:
        rows = _table(run, table)
        if rows:
            out = io.StringIO()
            writer = csv.DictWriter(out, fieldnames=list(rows[0]))  # as rus_coach.run_logger writes them
            writer.writeheader()
            writer.writerows(rows)
            files[f"{table}.csv"] = out.getvalue()
    status = _status(run)
    if status is not None:
        files["status.json"] = json.dumps(status, indent=2)
    for name, value in {**records.evaluations(run), **records.json_files(run)}.items():
        files[name] = json.dumps(value, indent=2)
    corrections = records.corrections(run)
    if corrections:
        files["corrections.jsonl"] = "".join(json.dumps(correction) + "\n" for correction in corrections)
    overrides = records.overrides(run)
    if overrides is not None:
        from omegaconf import OmegaConf

        files[".hydra/overrides.yaml"] = OmegaConf.to_yaml(OmegaConf.create(overrides))
    starts = records.starts(run)
    if starts:
        files["train.log"] = "".join(line + "\n" for line in starts)
    return {name: text.encode() for name, text in files.items()}


def unpack(record: Path, out: Path) -> list[Path]:
    """Write every run packed in ``record`` as a run folder ``out/<arm>/seed<k>/``; refuses to write over a file."""
    runs = [
        run
        for by_seed in records.runs_in(Path(record) / RUNS).values()
        for run in by_seed.values()
        if isinstance(run, PackedRun)
    ]
    if not runs:
        raise FileNotFoundError(f"{record} holds no packed run ({PACKED['runs']})")
    planned = {
        Path(out) / run.arm / f"seed{run.seed}" / name: data for run in runs for name, data in run_files(run).items()
    }
    existing = [str(path) for path in planned if path.exists()]
    if existing:
        raise FileExistsError(f"unpacking would write over {existing[:3]}{' ...' if len(existing) > 3 else ''}")
    for path, data in planned.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    return [Path(out) / run.arm / f"seed{run.seed}" for run in runs]


def remove_runs(record: Path) -> list[Path]:
    """Delete from ``record``'s run folders of packed runs what the record holds or drops, then the folders left
    empty; returns the folders that are gone. Weights, figures and videos (:data:`LEFT`) stay."""
    record = Path(record)
    gone = []
    for folder in _folders(record / RUNS).values():
        if not isinstance(records.run_at(folder), PackedRun):
            continue  # not packed: nothing of it is in the record
        for name, kind in _inventory(folder).items():
            if kind != "left":
                (folder / name).unlink()
        for directory in sorted((p for p in folder.rglob("*") if p.is_dir()), reverse=True):
            if not any(directory.iterdir()):
                directory.rmdir()
        if not any(folder.iterdir()):
            folder.rmdir()
            gone.append(folder)
    for directory in (*(p for p in (record / RUNS).glob("*") if p.is_dir()), record / RUNS):
        if directory.is_dir() and not any(directory.iterdir()):
            directory.rmdir()
    return gone


def _folders(runs_dir: Path) -> dict[tuple[str, int], Path]:
    """Every run folder ``<arm>/seed<k>/`` under ``runs_dir``, packed or not."""
    return {
        (folder.parent.name, int(folder.name[4:])): folder
        for folder in sorted(Path(runs_dir).glob("*/seed*"))
        if folder.is_dir() and re.fullmatch(r"seed\d+", folder.name)
    }


def _inventory(folder: Path) -> dict[str, str]:
    """Each file of a run folder (relative, POSIX) -> "packed", "dropped" or "left"; an unknown file stops it."""
    kinds, unknown = {}, []
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        name = path.relative_to(folder).as_posix()
        if any(fnmatch(name, pattern) for pattern in LEFT):
            kinds[name] = "left"
        elif name in DROPPED:
            kinds[name] = "dropped"
        elif name in KEPT or ("/" not in name and any(fnmatch(name, pattern) for pattern in KEPT)):
            kinds[name] = "packed"
        else:
            unknown.append(name)
    if unknown:
        raise ValueError(
            f"{folder}: cannot pack {unknown}: not a file of a training run (packed: {list(KEPT)}, "
            f"dropped: {list(DROPPED)}, left in place: {list(LEFT)})"
        )
    return kinds


def _table(run: Run, table: str) -> list[dict[str, str]]:
    if table == "metrics":
        try:
            return records.metrics(run)
        except FileNotFoundError:
            return []
    return {"coaching": records.coaching, "eval_curve": records.eval_curve}[table](run)


def _status(run: Run) -> dict | None:
    try:
        return records.status(run)
    except FileNotFoundError:
        return None


def _rendered(run: Run) -> dict[str, bytes]:
    return {name: data for name, data in run_files(run).items() if name != "train.log"}


def _serialise(runs: list[tuple[str, int, Run]]) -> dict[str, str]:
    """The packed files' texts (by file name) of ``runs``; a packed file with no content is left out."""
    index, configs, corrections = [], [CONFIGS_HEADER], []
    tables, evaluations = io.StringIO(), io.StringIO()
    table_rows, evaluation_rows = csv.writer(tables, lineterminator="\n"), csv.writer(evaluations, lineterminator="\n")
    table_rows.writerow(records.METRICS_COLUMNS)
    evaluation_rows.writerow(records.EVALUATIONS_COLUMNS)
    for arm, seed, run in runs:
        columns = {}
        for table in TABLES:
            rows = _table(run, table)
            if not rows:
                continue
            columns[table] = list(rows[0])
            for steps, row in _keyed_rows(run, table, rows).items():
                table_rows.writerows(
                    [arm, seed, table, steps, metric, value] for metric, value in row.items() if metric != "env_steps"
                )
        try:
            text = records.config_text(run)
            if not text.endswith("\n"):
                raise ValueError(f"{run}: {records.CONFIG} does not end with a newline")
            configs.append(f"--- # {arm}/seed{seed}\n{text}")
        except FileNotFoundError:
            pass
        for name, result in records.evaluations(run).items():
            key = records.evaluation_key(name)
            head = [arm, seed, key["policy"] or "", key["phantom"], _blank(key["trials"]), _blank(key["eval_seed"])]
            evaluation_rows.writerows(
                [*head, trial, field, json.dumps(value)]
                for field, trial, value in _flatten(result, "", f"{run}/{name}")
            )
        for correction in records.corrections(run):
            if {"arm", "seed"} & set(correction):
                raise ValueError(f"{run}: a correction with its own 'arm' or 'seed': {correction}")
            corrections.append(json.dumps({"arm": arm, "seed": seed, **correction}) + "\n")
        index.append(
            json.dumps(
                {
                    "arm": arm,
                    "seed": seed,
                    "status": _status(run),
                    "columns": columns,
                    "starts": records.starts(run),
                    "overrides": records.overrides(run),
                    "json_files": records.json_files(run),
                }
            )
            + "\n"
        )
    texts = {
        PACKED["runs"]: "".join(index),
        PACKED["configs"]: "".join(configs),
        PACKED["metrics"]: tables.getvalue(),
        PACKED["evaluations"]: evaluations.getvalue(),
        PACKED["corrections"]: "".join(corrections),
    }
    empty = {
        PACKED["configs"]: CONFIGS_HEADER,
        PACKED["corrections"]: "",
        PACKED["metrics"]: ",".join(records.METRICS_COLUMNS) + "\n",
        PACKED["evaluations"]: ",".join(records.EVALUATIONS_COLUMNS) + "\n",
    }
    return {name: text for name, text in texts.items() if text != empty.get(name)}


def _keyed_rows(run: Run, table: str, rows: list[dict[str, str]]) -> dict[str, dict[str, str]]:
    keyed = {}
    for row in rows:
        steps = row.get("env_steps", "")
        if steps == "" or steps in keyed:
            raise ValueError(
                f"{run}: {table}.csv has a row {'without env_steps' if steps == '' else 'twice'}"
                f"{'' if steps == '' else f' at env_steps {steps}'}: its rows are keyed by env_steps"
            )
        keyed[steps] = row
    return keyed


def _blank(value: int | None) -> str | int:
    return "" if value is None else value


def _flatten(value, prefix: str, where: str):
    """(dotted field, trial index or "", value) of every scalar of an evaluation's JSON."""
    if isinstance(value, dict):
        for key, item in value.items():
            if not key or "." in key:
                raise ValueError(f"{where}: key {key!r} cannot be a dotted field")
            yield from _flatten(item, f"{prefix}.{key}" if prefix else key, where)
    elif isinstance(value, list) and prefix:
        for index, item in enumerate(value):
            if isinstance(item, (dict, list)):
                raise ValueError(f"{where}: {prefix} holds a nested {type(item).__name__}: not a per-trial list")
            yield prefix, index, item
    elif prefix:
        yield prefix, "", value
    else:
        raise ValueError(f"{where}: an evaluation is a JSON object, got {type(value).__name__}")


def _verify(source: Run, packed: PackedRun) -> list[str]:
    """``packed`` gives back ``source``: the same records, so the same files; returns the files of a source folder
    whose bytes are not what its records render to (the same records written differently, e.g. JSON by hand)."""
    rendered, back = run_files(source), run_files(packed)
    if back != rendered:
        different = sorted(set(rendered) ^ set(back) | {name for name in back if rendered.get(name) != back[name]})
        raise ValueError(f"{source}: {different} do not come back from the packed files")
    if records.starts(packed) != records.starts(source):
        raise ValueError(f"{source}: train.log's start lines do not come back from the packed files")
    if isinstance(source, PackedRun):
        return []
    reformatted = []
    for name, kind in _inventory(source).items():
        data = (source / name).read_bytes()
        if kind != "packed" or name == "train.log" or rendered.get(name) == data:
            continue
        if name not in rendered and data.strip():
            raise ValueError(f"{source / name} cannot be packed: no reader of records gives what it holds")
        reformatted.append(name)
    return reformatted


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("record", type=Path, help="a recorded comparison's folder (its run folders in runs/)")
    action = parser.add_mutually_exclusive_group()
    action.add_argument(
        "--remove-runs",
        action="store_true",
        help="after packing, delete from the run folders what the record holds or drops",
    )
    action.add_argument("--unpack", type=Path, metavar="OUT", help="write the packed runs as OUT/<arm>/seed<k>/")
    args = parser.parse_args(argv)
    if not args.record.is_dir():
        parser.error(f"{args.record} is not a folder")
    try:
        if args.unpack is not None:
            folders = unpack(args.record, args.unpack)
            print(f"unpacked {len(folders)} runs into {args.unpack}")
            return
        report = pack(args.record)
    except (FileNotFoundError, FileExistsError, ValueError) as error:
        raise SystemExit(f"pack: {error}") from None
    written = [name for name in PACKED.values() if (args.record / name).is_file()]
    print(
        f"packed {sum(len(s) for s in records.runs_in(args.record / RUNS).values())} runs into "
        f"{', '.join(written)} in {args.record}"
    )
    for kind, counts in report.items():
        if counts:
            print(f"  {kind}: " + ", ".join(f"{name} x{n}" for name, n in sorted(counts.items())))
    if args.remove_runs:
        print(f"removed {len(remove_runs(args.record))} run folders")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
