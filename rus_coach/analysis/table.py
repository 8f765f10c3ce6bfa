"""The paper's Table I from training-run folders, beside the paper's own numbers.

Each run folder is one (policy, seed) of ``python -m rus_coach.train`` and holds
``eval_p0.json`` and ``eval_p1.json`` (the evaluation protocol of
:mod:`rus_coach.evaluate`). A table cell is the mean +- standard deviation over
all trials of all seeds of a policy (the paper: "mean +- standard deviation" of
10 trials). HQI counts and first-HQI steps use the ground-truth rating; errors
are those at the best-reward step. ``err_p`` is in metres everywhere in the data
(the paper's table prints it in m x 10^-1, and so do the markdown and LaTeX tables).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from rus_coach.analysis import records

POLICIES = ("none", "every_20k", "every_10k", "every_5k")
"""Table I's rows, by the paper's names (also at quick scale, where the schedules are scaled down)."""
PHANTOMS = ("p0", "p1")
METRICS = {"n_hqi": "n_hqi_gt", "first_hqi": "first_hqi_step_gt", "err_p": "err_p", "err_o": "err_o", "err_f": "err_f"}
"""Table column -> per-trial key of the evaluation JSON."""
COLUMNS = ("phantom", "policy", *(f"{m}_{s}" for m in METRICS for s in ("mean", "std")), "n_seeds")
LABELS = {
    "none": "No coaching",
    "every_20k": "Coached every 20k",
    "every_10k": "Coached every 10k",
    "every_5k": "Coached every 5k",
}


def collect(runs: dict[str, list[records.Run]]) -> list[dict]:
    """Table rows (phantom x policy, in Table I's order) from ``{policy: [runs, one per seed]}`` (run folders or
    packed runs)."""
    unknown = sorted(set(runs) - set(POLICIES))
    if unknown:
        raise ValueError(f"unknown policies {unknown}; valid: {list(POLICIES)}")
    rows = []
    for phantom in PHANTOMS:
        for policy in (p for p in POLICIES if p in runs):
            folders = runs[policy]
            if not folders:
                raise ValueError(f"policy {policy!r} has no run folders")
            trials = {m: [] for m in METRICS}
            for folder in folders:
                per_trial = records.evaluation(folder, phantom)["trials"]
                for column, key in METRICS.items():
                    trials[column].extend(per_trial[key])
            row = {"phantom": phantom, "policy": policy, "n_seeds": len(folders)}
            for column, values in trials.items():
                row[f"{column}_mean"] = float(np.mean(values))
                row[f"{column}_std"] = float(np.std(values))
            rows.append(row)
    return rows


def write_csv(rows: list[dict], path: Path) -> Path:
    """``table1.csv`` with :data:`COLUMNS`."""
    path = Path(path)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row.get(k, "") for k in COLUMNS})
    return path


def read_csv(path: Path) -> list[dict]:
    """Rows of a table CSV (ours or ``benchmarks/paper_table1.csv``), numbers as floats, NaN where empty."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    missing = set(COLUMNS) - set(rows[0] if rows else {})
    if missing:
        raise ValueError(f"{path}: missing columns {sorted(missing)}; expected {list(COLUMNS)}")
    return [
        {k: (v if k in ("phantom", "policy") else (float(v) if v != "" else math.nan)) for k, v in row.items()}
        for row in rows
    ]


def _index(rows: list[dict]) -> dict[tuple[str, str], dict]:
    return {(r["phantom"], r["policy"]): r for r in rows}


def _cell(
    row: dict | None,
    column: str,
    scale: float = 1.0,
    digits: int = 1,
    *,
    form: str = "{mean} +- {std}",
    empty: str = "-",
) -> str:
    if row is None or math.isnan(row[f"{column}_mean"]):
        return empty
    return form.format(
        mean=f"{row[f'{column}_mean'] * scale:.{digits}f}", std=f"{row[f'{column}_std'] * scale:.{digits}f}"
    )


_FORMAT = (("n_hqi", 1.0, 1), ("first_hqi", 1.0, 1), ("err_p", 10.0, 2), ("err_o", 1.0, 2), ("err_f", 1.0, 1))


def markdown(ours: list[dict], paper: list[dict]) -> str:
    """Table I as markdown: our cell and, beneath it in the same column, the paper's."""
    ours_by, paper_by = _index(ours), _index(paper)
    lines = [
        "| phantom | policy | | No. of HQI | First HQI step | p (m x 10^-1) | o (rad) | fz (N) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for phantom in PHANTOMS:
        for policy in POLICIES:
            mine = ours_by.get((phantom, policy))
            if mine is None:
                continue
            theirs = paper_by.get((phantom, policy))
            lines.append(
                f"| {phantom.upper()} | {LABELS[policy]} | ours | "
                + " | ".join(_cell(mine, c, s, d) for c, s, d in _FORMAT)
                + " |"
            )
            lines.append("| | | paper | " + " | ".join(_cell(theirs, c, s, d) for c, s, d in _FORMAT) + " |")
    return "\n".join(lines) + "\n"


def latex(ours: list[dict], paper: list[dict]) -> str:
    """Table I in the paper's LaTeX layout, our numbers with the paper's in parentheses."""
    ours_by, paper_by = _index(ours), _index(paper)

    def cell(row, column, scale, digits):
        return _cell(row, column, scale, digits, form="${mean}\\pm{std}$", empty="--")

    body = []
    for phantom in PHANTOMS:
        policies = [p for p in POLICIES if (phantom, p) in ours_by]
        for i, policy in enumerate(policies):
            head = f"\\multirow{{{2 * len(policies)}}}{{*}}{{\\textbf{{{phantom.upper()}}}}}" if i == 0 else ""
            mine, theirs = ours_by[(phantom, policy)], paper_by.get((phantom, policy))
            body.append(f"{head} & {LABELS[policy]} & " + " & ".join(cell(mine, *f) for f in _FORMAT) + r" \\")
            body.append(" & \\quad\\textit{paper} & " + " & ".join(cell(theirs, *f) for f in _FORMAT) + r" \\")
        body.append(r"\midrule")
    body[-1] = r"\bottomrule"
    return "\n".join(
        [
            r"\begin{tabular}{ll|ccccc}",
            r"\toprule",
            r" & \textbf{Policy} & \textbf{No. of HQI} & \textbf{First HQI step} & "
            r"$\boldsymbol{p}$ (m) $\times10^{-1}$ & $\boldsymbol{o}$ (rad.) & $f_z$ (N) \\",
            r"\midrule",
            *body,
            r"\end{tabular}",
            "",
        ]
    )


def _relative(new: float, base: float) -> float:
    return (new - base) / base if base and not math.isnan(base) else math.nan


def derived_claims(rows: list[dict]) -> dict[str, dict[str, float]]:
    """The paper's derived claims, recomputed on ``rows``, per phantom.

    * ``hqi_increase_20k``: (HQI_20k - HQI_none) / HQI_20k, the paper's formula
      ((8.2 - 2.1) / 8.2 = 74.4 % on P0, (5.9 - 1.5) / 5.9 = 74.6 % on P1);
      NaN when the coached policy has no HQI.
    * ``error_reduction_20k``: mean over p, o, fz of (err_none - err_20k) / err_none
      (the paper's 31.6 %, 26.6 %, 59.0 %, "about 40 %", on P1).
    * the per-error reductions ``err_p_reduction_20k`` and so on.
    """
    by = _index(rows)
    claims = {}
    for phantom in PHANTOMS:
        none, coached = by.get((phantom, "none")), by.get((phantom, "every_20k"))
        if none is None or coached is None:
            continue
        c, n = coached["n_hqi_mean"], none["n_hqi_mean"]
        entry = {"hqi_increase_20k": (c - n) / c if c > 0 else math.nan}
        reductions = []
        for column in ("err_p", "err_o", "err_f"):
            reduction = -_relative(coached[f"{column}_mean"], none[f"{column}_mean"])
            entry[f"{column}_reduction_20k"] = reduction
            reductions.append(reduction)
        entry["error_reduction_20k"] = float(np.mean(reductions))
        claims[phantom] = entry
    return claims


def claims_markdown(ours: list[dict], paper: list[dict]) -> str:
    """The derived claims, ours beside the paper's (recomputed from its table)."""
    mine, theirs = derived_claims(ours), derived_claims(paper)
    names = {
        "hqi_increase_20k": "HQI increase, coached every 20k vs none, (c - n) / c",
        "err_p_reduction_20k": "p error reduction, every 20k vs none",
        "err_o_reduction_20k": "o error reduction, every 20k vs none",
        "err_f_reduction_20k": "fz error reduction, every 20k vs none",
        "error_reduction_20k": "mean motion-error reduction, every 20k vs none",
    }
    lines = ["| claim | phantom | ours | paper |", "|---|---|---|---|"]
    for phantom in PHANTOMS:
        for key, label in names.items():
            if phantom not in mine:
                continue
            ours_value = mine[phantom][key]
            paper_value = theirs.get(phantom, {}).get(key, math.nan)
            lines.append(f"| {label} | {phantom.upper()} | {_percent(ours_value)} | {_percent(paper_value)} |")
    return "\n".join(lines) + "\n"


def _percent(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{100 * value:.1f} %"
