"""Reproduce the paper's Table I and learning-curve figure: train, evaluate, report.

    python benchmarks/reproduce.py --scale quick|full [--seeds 3] [--launcher local|submitit_local|slurm]

Trains the paper's four policies (no coaching; coached every 20k, 10k, 5k env
steps) on P0 for each seed as one Hydra multirun of ``python -m rus_coach.train``
(each run also evaluates its policy on P0 and on the unseen P1), then writes
``benchmarks/results/<scale>/``: ``table1.{md,tex,csv}``, ``learning_curves.png``
and ``README.md``. ``full`` is the paper's 200k steps; ``quick`` scales the steps
and the schedules down together (20k steps; coaching every 2k / 1k / 500 steps
stand for every 20k / 10k / 5k). Rerunning skips finished runs and continues
killed ones (``resume=auto``); each run's ``status.json`` says it finished.
``--report-only`` rebuilds the report from the runs' folders or from their packed
record (``python -m rus_coach.analysis.pack``; the quick scale's runs are packed in
``benchmarks/results/quick/``).

Launchers are Hydra's: ``local`` (joblib, two jobs at a time, one thread each),
``submitit_local`` (submitit local processes) and ``slurm`` (submitit on a SLURM
cluster; fields documented in ``conf/hydra/launcher/slurm.yaml``, override them
as extra arguments, e.g. ``hydra.launcher.partition=cpu``). Extra ``key=value``
arguments go to every training run.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rus_coach.analysis import records  # noqa: E402
from rus_coach.analysis.curves import PAPER_CONVERGENCE, plot_learning_curves  # noqa: E402
from rus_coach.analysis.table import (  # noqa: E402
    LABELS,
    PHANTOMS,
    POLICIES,
    claims_markdown,
    collect,
    latex,
    markdown,
    read_csv,
    write_csv,
)

SCALES = {
    "quick": {
        "total_steps": 20_000,
        "step_scale": 0.1,
        "schedules": {"none": "none", "every_20k": "every_2k", "every_10k": "every_1k", "every_5k": "every_500"},
    },
    "full": {
        "total_steps": 200_000,
        "step_scale": 1.0,
        "schedules": {"none": "none", "every_20k": "every_20k", "every_10k": "every_10k", "every_5k": "every_5k"},
    },
}
"""Per scale: training steps, the factor from the paper's steps to ours, and policy -> conf/schedule file."""
LAUNCHERS = {"local": "local", "submitit_local": "local_submitit", "slurm": "slurm"}
"""--launcher -> conf/hydra/launcher/<file>.yaml."""
PAPER_TABLE = ROOT / "benchmarks" / "paper_table1.csv"
VERSIONS = ("torch", "torchrl", "tensordict", "mujoco", "numpy", "numba", "hydra-core")


def run_dir(out: Path, scale: str, policy: str, seed: int) -> Path:
    return out / "runs" / SCALES[scale]["schedules"][policy] / f"seed{seed}"


def run_finished(run: Path) -> bool:
    """Whether the run at ``run`` (its folder or its packed record's) has finished."""
    return records.finished(records.run_at(run))


def sweep(
    scale: str, policies: list[str], seeds: list[int], launcher: str, out: Path, steps: int, extra: list[str]
) -> None:
    """One Hydra multirun over policies x seeds; finished runs return at once (resume=auto)."""
    schedules = ",".join(SCALES[scale]["schedules"][p] for p in policies)
    command = [
        sys.executable,
        "-m",
        "rus_coach.train",
        "-m",
        f"+schedule={schedules}",
        f"seed={','.join(str(s) for s in seeds)}",
        f"total_steps={steps}",
        "resume=auto",
        "logger.video=false",
        "logger.wandb.mode=disabled",
        f"hydra/launcher={LAUNCHERS[launcher]}",
        f"hydra.sweep.dir={out / 'runs'}",
        "hydra.sweep.subdir=${hydra.runtime.choices.schedule}/seed${seed}",
    ]
    if launcher != "slurm":  # jobs share this machine's cores
        command.append("num_threads=1")
    subprocess.run([*command, *extra], cwd=ROOT, check=True)


def machine() -> dict:
    import os

    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "versions": {name: metadata.version(name) for name in VERSIONS},
    }


def report(
    scale: str, policies: list[str], seeds: list[int], out: Path, command: str, sweep_s: float, steps: int, info: dict
) -> Path:
    """table1.{csv,md,tex}, learning_curves.png and README.md in ``out``; ``info``: the machine that trained the
    runs and ``sweep_s`` its sweep's wall time."""
    runs = {p: [records.run_at(run_dir(out, scale, p, s)) for s in seeds] for p in policies}
    rows = collect(runs)
    paper = read_csv(PAPER_TABLE)
    write_csv(rows, out / "table1.csv")
    (out / "table1.md").write_text(markdown(rows, paper))
    (out / "table1.tex").write_text(latex(rows, paper))
    step_scale = SCALES[scale]["step_scale"]
    converged = plot_learning_curves(
        runs,
        out / "learning_curves.png",
        step_scale=step_scale,
        title=f"{scale} scale: normalised average reward, mean +- std over seeds",
    )
    statuses = {p: [records.status(run) for run in runs[p]] for p in policies}
    run_hours = sum(s["train_wall_s"] for group in statuses.values() for s in group) / 3600
    trials = records.evaluation(runs[policies[0]][0], "p0")["trials_n"]
    summary = {
        "scale": scale,
        "steps": steps,
        "seeds": seeds,
        "policies": policies,
        "command": command,
        "machine": info,
        "sweep_wall_s_this_invocation": sweep_s,
        "sum_train_wall_h": run_hours,
        "convergence_step": converged,
        "table": rows,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))

    conv_lines = ["| policy | our convergence step | paper's (x scale) |", "|---|---|---|"]
    for policy in policies:
        paper_step = PAPER_CONVERGENCE[policy]
        conv_lines.append(
            f"| {LABELS[policy]} | {converged[policy] if converged[policy] is not None else 'not converged'}"
            f" | {'not within 200k' if paper_step is None else int(paper_step * step_scale)} |"
        )
    schedules = ", ".join(f"{LABELS[p]} = `conf/schedule/{SCALES[scale]['schedules'][p]}.yaml`" for p in policies)
    notes = out / "discussion.md"
    lines = [
        f"# Table I reproduction, {scale} scale",
        "",
        f"Command: `{command}`",
        "",
        f"{len(seeds)} seeds ({', '.join(map(str, seeds))}) x {len(policies)} policies, "
        f"{steps} env steps each on P0; "
        f"{schedules}. Evaluation: {trials} trials x 50 steps per run on P0 and on the unseen P1 "
        "(`rus_coach/evaluate.py`); a cell is mean +- std over all trials of all seeds; HQI by the ground-truth "
        "rating (q >= 4); a trial without HQI counts first-HQI step 51.",
        "",
        f"Machine: {info['platform']}, {info['cpu_count']} CPUs, Python {info['python']}; "
        + ", ".join(f"{k} {v}" for k, v in info["versions"].items())
        + ".",
        "",
        f"Wall time: {run_hours:.2f} h of training summed over runs (plus evaluation); "
        f"this invocation {sweep_s / 60:.1f} min.",
        "",
        *full_scale_lines(scale, statuses, steps),
        "## Table I (ours, with the paper's beneath)",
        "",
        (out / "table1.md").read_text(),
        "## The paper's derived claims, recomputed",
        "",
        claims_markdown(rows, paper),
        "## Learning curves",
        "",
        "![learning curves](learning_curves.png)",
        "",
        "Convergence step: the first step from which the 5-log moving average of the seed-mean curve stays at "
        "or above 90 % of the way from its start to its plateau (mean of the last 10 % of training); not "
        "converged if the plateau is less than 0.05 above the start (`rus_coach/analysis/curves.py`).",
        "",
        *conv_lines,
        "",
        "## Does our ordering match the paper's?",
        "",
        *ordering_lines(rows, policies),
        "",
    ]
    if notes.is_file():  # the human-written discussion (why), kept beside the generated report
        lines += ["## Discussion", "", notes.read_text()]
    (out / "README.md").write_text("\n".join(lines) + "\n")
    return out / "README.md"


def full_scale_lines(scale: str, statuses: dict[str, list[dict]], steps: int) -> list[str]:
    """The expected wall time of a full-scale run, from the measured per-run times of this one."""
    per_run = {p: sum(s["train_wall_s"] for s in group) / len(group) for p, group in statuses.items()}
    factor = SCALES["full"]["total_steps"] / steps
    total = sum(s["train_wall_s"] for group in statuses.values() for s in group)
    n_runs = sum(len(group) for group in statuses.values())
    longest = max(s["train_wall_s"] for group in statuses.values() for s in group)
    if scale == "full":
        return []
    lines = [
        f"Expected full scale ({SCALES['full']['total_steps']:,} steps per run), from these runs' measured "
        f"training time x {factor:g} on the same machine and thread setting: "
        + ", ".join(f"{LABELS[p]} {factor * t / 3600:.1f} h" for p, t in per_run.items())
        + f" per run; all {n_runs} runs on 2 cores (2 jobs at a time): "
        f"{factor * max(total / 2, longest) / 3600:.0f} h. Coaching sessions are as many as here "
        "(the schedules scale with the steps). On a GPU (`device=cuda`) only the SAC update moves off the "
        "CPU; the env, imaging and quality network stay on it: not measured yet.",
        "",
    ]
    return lines


def ordering_lines(rows: list[dict], policies: list[str]) -> list[str]:
    """For each phantom and metric, whether more coaching is strictly better in our table (the paper's ordering)."""
    by = {(r["phantom"], r["policy"]): r for r in rows}
    order = [p for p in POLICIES if p in policies]  # none, then less to more coaching
    better_high = {"n_hqi": True, "first_hqi": False, "err_p": False, "err_o": False, "err_f": False}
    lines = [
        "| phantom | metric | none -> " + " -> ".join(order[1:]) + " | paper's ordering holds |",
        "|---|---|---|---|",
    ]
    for phantom in PHANTOMS:
        for metric, high in better_high.items():
            values = [by[(phantom, p)][f"{metric}_mean"] for p in order]
            pairs = list(zip(values, values[1:]))
            holds = all((b > a) if high else (b < a) for a, b in pairs)  # strictly better with more coaching
            vs_none = all((v > values[0]) if high else (v < values[0]) for v in values[1:])
            verdict = "yes" if holds else ("coaching beats none, not monotone" if vs_none else "no")
            lines.append(
                f"| {phantom.upper()} | {metric} | " + " -> ".join(_fmt(v) for v in values) + f" | {verdict} |"
            )
    return lines


def _fmt(value: float) -> str:
    return "nan" if math.isnan(value) else f"{value:.3g}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", choices=sorted(SCALES), required=True)
    parser.add_argument("--seeds", type=int, default=3, help="number of seeds (0 .. n-1)")
    parser.add_argument("--launcher", choices=sorted(LAUNCHERS), default="local")
    parser.add_argument("--policies", nargs="+", default=list(POLICIES), help=f"subset of {list(POLICIES)}")
    parser.add_argument("--steps", type=int, default=None, help="env steps per run (default: the scale's)")
    parser.add_argument("--out", type=Path, default=None, help="default: benchmarks/results/<scale>")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="rebuild the report from finished runs (machine and sweep time as recorded)",
    )
    parser.add_argument("overrides", nargs="*", help="key=value overrides for every training run")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    unknown = [p for p in args.policies if p not in POLICIES]
    if unknown or len(set(args.policies)) != len(args.policies):
        parser.error(f"--policies must be distinct names from {list(POLICIES)}, got {args.policies}")
    steps = args.steps if args.steps is not None else SCALES[args.scale]["total_steps"]
    if steps < 1:
        parser.error(f"--steps must be >= 1, got {steps}")
    bad = [o for o in args.overrides if "=" not in o]
    if bad:
        parser.error(f"overrides must be key=value, got {bad}")
    out = args.out if args.out is not None else ROOT / "benchmarks" / "results" / args.scale
    out.mkdir(parents=True, exist_ok=True)
    seeds = list(range(args.seeds))
    policies = [p for p in POLICIES if p in args.policies]
    given = [a for a in (sys.argv[1:] if argv is None else argv) if a != "--report-only"]
    command = "python benchmarks/reproduce.py " + " ".join(given)  # what trains these runs (and reports)
    started = time.perf_counter()
    if not args.report_only:
        pending = [(p, s) for p in policies for s in seeds if not run_finished(run_dir(out, args.scale, p, s))]
        print(f"{len(policies) * len(seeds) - len(pending)} runs finished, {len(pending)} to run", flush=True)
        if pending:
            sweep(args.scale, policies, seeds, args.launcher, out, steps, args.overrides)
    missing = [
        str(run_dir(out, args.scale, p, s))
        for p in policies
        for s in seeds
        if not run_finished(run_dir(out, args.scale, p, s))
    ]
    if missing:
        raise SystemExit(f"these runs did not finish (rerun to continue them): {missing}")
    sweep_s, info = time.perf_counter() - started, machine()
    recorded = out / "summary.json"
    if args.report_only and recorded.is_file():  # the report describes the sweep that trained the runs, not this one
        previous = json.loads(recorded.read_text())
        sweep_s, info = previous["sweep_wall_s_this_invocation"], previous["machine"]
    readme = report(args.scale, policies, seeds, out, command, sweep_s, steps, info)
    print(f"report: {readme}")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
