"""The one reader of training-run records: a run folder, or a run of a packed record.

A run folder is what ``python -m rus_coach.train`` and ``rus_coach.evaluate`` write: ``config.yaml`` (the resolved
config), ``metrics.csv`` (one row per logging window), ``coaching.csv`` (one row per coaching session, coached
runs), ``corrections.jsonl`` (every correction of a coached run), ``status.json`` (written when the run has
finished, evaluated and reported), ``train.log``, and evaluations ``eval_<phantom>.json`` (the paper's protocol at
the end of training) and ``eval_[<policy>_]<phantom>[_<n>trials][_seed<e>].json`` (later ones: ``rus_coach.evaluate
trials=50`` writes ``eval_<phantom>_50trials.json``, never the run's own; the approximate expert's
``eval_expert_p0.json``).

A packed record (``python -m rus_coach.analysis.pack RECORD``) holds the run folders ``RECORD/runs/<arm>/seed<k>/``
of a recorded comparison in a handful of files beside its report:

* ``runs.jsonl``: one line per run: ``arm``, ``seed``, ``status`` (``status.json``; null where the run has not
  finished), ``columns`` (each CSV table's header), ``starts`` (``train.log``'s lines where the run was started),
  ``overrides`` (Hydra's ``.hydra/overrides.yaml``; null where the run has none) and ``json_files`` (its other
  JSON records by file name, e.g. ``coaching_diagnostics.json``);
* ``configs.yaml``: each run's ``config.yaml`` as written, after a ``--- # <arm>/seed<k>`` line;
* ``metrics.csv``: ``metrics.csv`` and ``coaching.csv`` in long format: arm, seed, table, env_steps, metric,
  value (values as written; empty where the table's row has no value);
* ``evaluations.csv``: every evaluation in long format: arm, seed, then policy, phantom, trials and eval_seed as
  its file name gives them (empty where the name has none), then trial (the index in a per-trial list, empty for
  a single value), field (the JSON key, dotted: ``trials.n_hqi_gt``, ``mean.err_p``, ``steps``) and value (JSON);
* ``corrections.jsonl``: every run's corrections, each line with the run's ``arm`` and ``seed`` first.

A packed run is a :class:`PackedRun`, named by the folder it was; every reader below takes a run folder or a packed
run, and :func:`run_at` gives the run at a path. Records hold no absolute paths.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import re
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

CONFIG = "config.yaml"
"""The resolved config of the run, written by ``rus_coach.train`` at its start (``run_logger.write_config``)."""
CODE = "code"
"""The block of ``config.yaml`` beside the config's fields: the git commits the run ran under
(``rus_coach.runtime.provenance``); absent in runs recorded before it."""
RUNS = "runs"
"""The folder of a recorded comparison that holds its run folders, ``<arm>/seed<k>/``."""
TABLES = ("metrics", "coaching", "eval_curve")
"""A run's CSV tables, ``<table>.csv`` (``rus_coach.run_logger.TABLES``)."""
PACKED = {
    "runs": "runs.jsonl",
    "configs": "configs.yaml",
    "metrics": "metrics.csv",
    "evaluations": "evaluations.csv",
    "corrections": "corrections.jsonl",
}
"""The files of a packed record (only ``runs.jsonl`` is always there)."""
METRICS_COLUMNS = ("arm", "seed", "table", "env_steps", "metric", "value")
EVALUATIONS_COLUMNS = ("arm", "seed", "policy", "phantom", "trials", "eval_seed", "trial", "field", "value")
CONFIG_MARK = re.compile(r"--- # (?P<arm>[^/\s]+)/seed(?P<seed>\d+)")
"""The line before each run's config in ``configs.yaml``."""
EVALUATION_NAME = re.compile(
    r"eval_(?:(?P<policy>[a-z]+)_)?(?P<phantom>p\d+)(?:_(?P<trials>\d+)trials)?"
    r"(?:_seed(?P<eval_seed>\d+))?\.json"
)
STARTS = ("] - training ", "] - resuming ")
"""What marks a line of ``train.log`` where the run was started from nothing or from a checkpoint."""


@dataclass(frozen=True)
class PackedRun:
    """One run of the packed record in folder ``record``: what was ``record/runs/<arm>/seed<seed>/``."""

    record: Path
    arm: str
    seed: int

    @property
    def path(self) -> Path:
        """The run folder this run was (its name in reports and messages)."""
        return Path(self.record) / RUNS / self.arm / f"seed{self.seed}"

    def __str__(self) -> str:
        return str(self.path)


Run = Path | PackedRun
"""A run folder or a packed run."""


def run_at(path: Path | str) -> Run:
    """The run at ``path``: the packed run where ``path`` is ``RECORD/runs/<arm>/seed<k>`` and RECORD's packed record
    holds that run, else the folder ``path`` (which may not exist: the readers then name the file missing)."""
    path = Path(path)
    packed = _packed_run(path)
    return packed if packed is not None else path


def runs_in(runs_dir: Path) -> dict[str, dict[int, Run]]:
    """Every run under ``runs_dir`` (a comparison's ``runs/``): its run folders ``<arm>/seed<k>/`` and the runs
    packed in ``runs_dir``'s parent (the packed run where a run is both), by arm and seed, both sorted."""
    runs_dir = Path(runs_dir)
    found: dict[str, dict[int, Run]] = defaultdict(dict)
    if runs_dir.is_dir():
        for arm in (path for path in runs_dir.iterdir() if path.is_dir()):
            for folder in (path for path in arm.iterdir() if path.is_dir()):
                match = re.fullmatch(r"seed(\d+)", folder.name)
                if match:
                    found[arm.name][int(match.group(1))] = folder
    if (runs_dir.parent / PACKED["runs"]).is_file():
        for arm, seed in _packed(runs_dir.parent).runs:
            found[arm][seed] = PackedRun(runs_dir.parent, arm, seed)
    return {arm: dict(sorted(found[arm].items())) for arm in sorted(found)}


def _file(run: Path, name: str, what: str) -> Path:
    path = Path(run) / name
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: {what}")
    return path


def _missing(run: PackedRun, name: str, what: str) -> FileNotFoundError:
    return FileNotFoundError(f"{run.path / name} is missing (packed in {run.record}): {what}")


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def metrics(run: Run) -> list[dict[str, str]]:
    """The rows of ``metrics.csv`` (values as written; an empty string where a column has no value yet)."""
    if isinstance(run, PackedRun):
        if "metrics" not in _entry(run)["columns"]:
            raise _missing(run, "metrics.csv", "not a training run")
        return _table(run, "metrics")
    return _csv(_file(run, "metrics.csv", "not a training-run folder"))


def coaching(run: Run) -> list[dict[str, str]]:
    """The rows of ``coaching.csv``, one per coaching session; empty for an uncoached run."""
    if isinstance(run, PackedRun):
        return _table(run, "coaching")
    path = Path(run) / "coaching.csv"
    return _csv(path) if path.is_file() else []


def eval_curve(run: Run) -> list[dict[str, str]]:
    """The rows of ``eval_curve.csv``, one per learning-speed evaluation; empty for a run recorded without them."""
    if isinstance(run, PackedRun):
        return _table(run, "eval_curve")
    path = Path(run) / "eval_curve.csv"
    return _csv(path) if path.is_file() else []


def column(rows: list[dict[str, str]], name: str) -> tuple[np.ndarray, np.ndarray]:
    """(env steps, values) of the rows where column ``name`` has a value."""
    if rows and name not in rows[0]:
        raise ValueError(f"no column {name!r} in the rows; columns: {list(rows[0])}")
    kept = [r for r in rows if r.get(name, "") != ""]
    return (
        np.array([int(r["env_steps"]) for r in kept], dtype=int),
        np.array([float(r[name]) for r in kept], dtype=float),
    )


def curve(run: Run, name: str = "normalized_avg_reward") -> tuple[np.ndarray, np.ndarray]:
    """(env steps, values) of one ``metrics.csv`` column of a run."""
    rows = metrics(run)
    if not rows:
        raise ValueError(f"{Path(str(run)) / 'metrics.csv'} has no rows")
    return column(rows, name)


def status(run: Run) -> dict:
    """``status.json``: the finished run's counters and wall times."""
    if isinstance(run, PackedRun):
        if _entry(run)["status"] is None:
            raise _missing(run, "status.json", "the run has not finished")
        return copy.deepcopy(_entry(run)["status"])
    return json.loads(_file(run, "status.json", "the run has not finished").read_text())


def finished(run: Run) -> bool:
    """Whether the run has finished (trained, evaluated, reported: its ``status.json`` says so)."""
    try:
        return bool(status(run).get("finished"))
    except FileNotFoundError:
        return False


def evaluation_path(
    run: Run, phantom: str, *, trials: int | None = None, eval_seed: int | None = None, policy: str | None = None
) -> Path:
    """Where an evaluation of the run lies (or lay, for a packed run): ``eval_p0.json`` (the run's own),
    ``eval_p0_50trials.json``, ``eval_p0_50trials_seed4242.json``, ``eval_expert_p0.json`` ..."""
    name = "eval_" + (f"{policy}_" if policy else "") + phantom
    name += f"_{trials}trials" if trials is not None else ""
    name += f"_seed{eval_seed}" if eval_seed is not None else ""
    return Path(str(run)) / f"{name}.json"


def evaluation_key(name: str) -> dict:
    """An evaluation's file name as :func:`evaluation_path`'s arguments (``phantom``, ``trials``, ``eval_seed``,
    ``policy``); a ValueError for a name it does not give."""
    match = EVALUATION_NAME.fullmatch(name)
    if match is None:
        raise ValueError(f"{name!r} is not an evaluation's name: eval_[<policy>_]<phantom>[_<n>trials][_seed<e>].json")
    key = {
        "phantom": match["phantom"],
        "policy": match["policy"],
        **{k: int(match[k]) if match[k] is not None else None for k in ("trials", "eval_seed")},
    }
    if evaluation_path(Path(), **key).name != name:  # e.g. a leading zero: not a name the evaluations are given
        raise ValueError(f"{name!r} is not an evaluation's name as evaluation_path gives it")
    return key


def evaluations(run: Run) -> dict[str, dict]:
    """Every evaluation of the run by file name, sorted."""
    if isinstance(run, PackedRun):
        return copy.deepcopy(dict(sorted(_packed(run.record).evaluations.get((run.arm, run.seed), {}).items())))
    found = {}
    for path in sorted(Path(run).glob("eval_*.json")):
        evaluation_key(path.name)
        found[path.name] = json.loads(path.read_text())
    return found


def has_evaluation(run: Run, phantom: str, **which) -> bool:
    """Whether the run has this evaluation (``which``: :func:`evaluation_path`'s ``trials``, ``eval_seed``,
    ``policy``)."""
    path = evaluation_path(run, phantom, **which)
    if isinstance(run, PackedRun):
        return path.name in _packed(run.record).evaluations.get((run.arm, run.seed), {})
    return path.is_file()


def evaluation(run: Run, phantom: str, **which) -> dict:
    """One evaluation JSON (``phantom``, ``trials_n``, ``trials`` per-trial lists, ``mean``, ``std``, ...);
    ``which``: :func:`evaluation_path`'s ``trials``, ``eval_seed`` and ``policy``."""
    path = evaluation_path(run, phantom, **which)
    if isinstance(run, PackedRun):
        if not has_evaluation(run, phantom, **which):
            raise _missing(run, path.name, "the run has not been evaluated so")
        return copy.deepcopy(_packed(run.record).evaluations[run.arm, run.seed][path.name])
    return json.loads(_file(path.parent, path.name, "the run has not been evaluated so").read_text())


def trials(run: Run, phantom: str, key: str, **which) -> np.ndarray:
    """One per-trial column (``n_hqi_gt``, ``first_hqi_step_gt``, ``err_p`` ...) of an evaluation."""
    return np.asarray(evaluation(run, phantom, **which)["trials"][key], dtype=float)


def config_text(run: Run) -> str:
    """The run's ``config.yaml`` as written."""
    if isinstance(run, PackedRun):
        text = _packed(run.record).configs.get((run.arm, run.seed))
        if text is None:
            raise _missing(run, CONFIG, "the run keeps no resolved config")
        return text
    return _file(run, CONFIG, "the run keeps no resolved config").read_text()


def config(run: Run) -> dict:
    """The run's resolved config as a plain dict (from ``config.yaml``, without its ``code`` block)."""
    from omegaconf import OmegaConf

    config = OmegaConf.to_container(OmegaConf.load(io.StringIO(config_text(run))))
    config.pop(CODE, None)
    return config


def code(run: Run) -> dict | None:
    """The git commits the run ran under (``config.yaml``'s ``code`` block: ``commit``, ``dirty``, ``resumed``);
    None where the run keeps no config or recorded none."""
    from omegaconf import OmegaConf

    try:
        text = config_text(run)
    except FileNotFoundError:
        return None
    return OmegaConf.to_container(OmegaConf.load(io.StringIO(text))).get(CODE)


def corrections(run: Run) -> list[dict]:
    """The run's corrections (``corrections.jsonl``, one per executed correction); empty for an uncoached run."""
    if isinstance(run, PackedRun):
        return copy.deepcopy(_packed(run.record).corrections.get((run.arm, run.seed), []))
    path = Path(run) / "corrections.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.is_file() else []


def starts(run: Run) -> list[str]:
    """The lines of ``train.log`` where the run was started: ``... - training <run>: ...`` from nothing,
    ``... - resuming <run>: ...`` from a checkpoint, in order; empty without a log."""
    if isinstance(run, PackedRun):
        return list(_entry(run)["starts"])
    path = Path(run) / "train.log"
    lines = path.read_text().splitlines() if path.is_file() else []
    return [line for line in lines if any(mark in line for mark in STARTS)]


def overrides(run: Run) -> list[str] | None:
    """The command line's overrides as Hydra kept them (``.hydra/overrides.yaml``); None where it kept none."""
    if isinstance(run, PackedRun):
        return copy.deepcopy(_entry(run)["overrides"])
    path = Path(run) / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return None
    from omegaconf import OmegaConf

    return list(OmegaConf.to_container(OmegaConf.load(path)))


def json_files(run: Run) -> dict[str, object]:
    """The run's other JSON records by file name (``coaching_diagnostics.json`` ...): neither its status nor an
    evaluation."""
    if isinstance(run, PackedRun):
        return copy.deepcopy(_entry(run)["json_files"])
    return {
        path.name: json.loads(path.read_text())
        for path in sorted(Path(run).glob("*.json"))
        if path.name != "status.json" and not path.name.startswith("eval_")
    }


# --- the packed record's files, read once per process (again when one of them changes) ---


@dataclass
class _Record:
    runs: dict[tuple[str, int], dict] = field(default_factory=dict)
    configs: dict[tuple[str, int], str] = field(default_factory=dict)
    tables: dict[tuple[str, int, str], list[dict[str, str]]] = field(default_factory=dict)
    evaluations: dict[tuple[str, int], dict[str, dict]] = field(default_factory=dict)
    corrections: dict[tuple[str, int], list[dict]] = field(default_factory=dict)


_LOADED: dict[Path, tuple[tuple, _Record]] = {}


def _packed_run(path: Path) -> PackedRun | None:
    match = re.fullmatch(r"seed(\d+)", path.name)
    if match is None or path.parent.parent.name != RUNS:
        return None
    record = path.parent.parent.parent
    if not (record / PACKED["runs"]).is_file():
        return None
    key = (path.parent.name, int(match.group(1)))
    return PackedRun(record, *key) if key in _packed(record).runs else None


def _entry(run: PackedRun) -> dict:
    try:
        return _packed(run.record).runs[run.arm, run.seed]
    except KeyError:
        raise FileNotFoundError(f"{run.record / PACKED['runs']} holds no run {run.arm}/seed{run.seed}") from None


def _table(run: PackedRun, table: str) -> list[dict[str, str]]:
    return [dict(row) for row in _packed(run.record).tables.get((run.arm, run.seed, table), [])]


def _packed(record: Path) -> _Record:
    """The packed record in folder ``record``, loaded (or from the cache, where its files have not changed)."""
    paths = {name: Path(record) / file for name, file in PACKED.items()}
    if not paths["runs"].is_file():
        raise FileNotFoundError(f"{paths['runs']} is missing: not a packed record")
    stamp = tuple((p.stat().st_mtime_ns, p.stat().st_size) if p.is_file() else None for p in paths.values())
    key = paths["runs"].resolve()
    if key in _LOADED and _LOADED[key][0] == stamp:
        return _LOADED[key][1]
    loaded = _Record()
    for number, line in enumerate(paths["runs"].read_text().splitlines(), 1):
        entry = json.loads(line)
        run = (entry["arm"], entry["seed"])
        if run in loaded.runs:
            raise ValueError(f"{paths['runs']}:{number}: run {run[0]}/seed{run[1]} twice")
        loaded.runs[run] = entry
    if paths["configs"].is_file():
        loaded.configs = _configs(paths["configs"], loaded.runs)
    if paths["metrics"].is_file():
        loaded.tables = _tables(paths["metrics"], loaded.runs)
    if paths["evaluations"].is_file():
        loaded.evaluations = _evaluations(paths["evaluations"], loaded.runs)
    if paths["corrections"].is_file():
        for number, line in enumerate(paths["corrections"].read_text().splitlines(), 1):
            correction = json.loads(line)
            run = _known(loaded.runs, correction.pop("arm"), correction.pop("seed"), paths["corrections"], number)
            loaded.corrections.setdefault(run, []).append(correction)
    _LOADED[key] = (stamp, loaded)
    return loaded


def _known(runs: dict, arm: str, seed: int | str, path: Path, line: int) -> tuple[str, int]:
    run = (arm, int(seed))
    if run not in runs:
        raise ValueError(f"{path}:{line}: run {arm}/seed{seed} is not in {PACKED['runs']}")
    return run


def _configs(path: Path, runs: dict) -> dict[tuple[str, int], str]:
    configs: dict[tuple[str, int], list[str]] = {}
    current = None
    for number, line in enumerate(path.read_text().splitlines(keepends=True), 1):
        mark = CONFIG_MARK.fullmatch(line.rstrip("\n"))
        if mark:
            current = _known(runs, mark["arm"], mark["seed"], path, number)
            configs[current] = []
        elif current is not None:
            configs[current].append(line)
        elif line.strip() and not line.startswith("#"):
            raise ValueError(f"{path}:{number}: a config before the first '--- # <arm>/seed<k>' line")
    return {run: "".join(lines) for run, lines in configs.items()}


def _rows(path: Path, columns: tuple[str, ...]):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != columns:
            raise ValueError(f"{path}: columns {reader.fieldnames}, expected {list(columns)}")
        yield from enumerate(reader, 2)


def _tables(path: Path, runs: dict) -> dict[tuple[str, int, str], list[dict[str, str]]]:
    cells: dict[tuple[str, int, str], dict[str, dict[str, str]]] = defaultdict(dict)
    for number, row in _rows(path, METRICS_COLUMNS):
        run = _known(runs, row["arm"], row["seed"], path, number)
        if row["table"] not in runs[run]["columns"]:
            raise ValueError(f"{path}:{number}: run {run[0]}/seed{run[1]} has no table {row['table']!r}")
        cells[(*run, row["table"])].setdefault(row["env_steps"], {})[row["metric"]] = row["value"]
    tables = {}
    for (arm, seed, table), by_step in cells.items():
        columns = runs[arm, seed]["columns"][table]
        unknown = {metric for cell in by_step.values() for metric in cell} - set(columns)
        if unknown:
            raise ValueError(f"{path}: {arm}/seed{seed}'s {table} has metrics {sorted(unknown)} not in its columns")
        tables[arm, seed, table] = [
            {c: step if c == "env_steps" else cell.get(c, "") for c in columns} for step, cell in by_step.items()
        ]
    return tables


def _evaluations(path: Path, runs: dict) -> dict[tuple[str, int], dict[str, dict]]:
    found: dict[tuple[str, int], dict[str, dict]] = defaultdict(dict)
    for number, row in _rows(path, EVALUATIONS_COLUMNS):
        run = _known(runs, row["arm"], row["seed"], path, number)
        key = {
            "policy": row["policy"] or None,
            "phantom": row["phantom"],
            **{k: int(row[k]) if row[k] else None for k in ("trials", "eval_seed")},
        }
        node = found[run].setdefault(evaluation_path(Path(), **key).name, {})
        *parents, leaf = row["field"].split(".")
        for name in parents:
            node = node.setdefault(name, {})
        value = json.loads(row["value"])
        if row["trial"] == "":
            node[leaf] = value
        else:
            values = node.setdefault(leaf, [])
            if int(row["trial"]) != len(values):
                raise ValueError(f"{path}:{number}: trial {row['trial']} of {row['field']} after {len(values)}")
            values.append(value)
    return found
