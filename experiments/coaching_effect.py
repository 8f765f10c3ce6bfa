"""Does coaching help? No coaching vs coaching every n steps, scaled down, over seeds, on P0.

    python experiments/coaching_effect.py [--scale quick|medium|speed_tuning|speed] [--steps N] [--seeds 0 1 2]
        [--schedules ARM ...] [--jobs 2] [--report-only]

An arm is a schedule of conf/schedule/ (``none``, or ``every_1250``: the paper's recipe at that schedule) or
``<recipe>@<schedule>``, a recipe of conf/coaching/ at a schedule (``rlpd@every_1250``).

``--scale medium`` is the pre-registered comparison of ``benchmarks/results/medium/PLAN.md``: 50k env steps,
none vs coaching every 5k / 2.5k / 1.25k, seeds 0-4, two runs at a time on one thread each, every run
then evaluated with 50 trials on P0 and P1 from the plan's final eval seed (the policy and, for coached runs,
its approximate expert), in ``benchmarks/results/medium/runs/<schedule>/seed<k>/``.

``--scale speed_tuning`` is the recipes' tuning screen (``benchmarks/results/speed_tuning/PLAN.md``), and
``--scale speed`` the pre-registered learning-speed comparison it chose the recipes of
(``benchmarks/results/speed/PLAN.md``): 30k env steps, none, ``paper`` and the two chosen recipes every 1,250
and the first of them every 500, seeds 201-208, paired, with issue 40's target judged in its report.

Each (schedule, seed) is one ``python -m rus_coach.train`` run in
``benchmarks/results/quick/runs/<schedule>/seed<k>/``, the folders of the
quick-scale Table I reproduction (``benchmarks/reproduce.py --scale quick``
trains exactly these runs, so the two reports share them); finished runs
(``status.json``) are skipped and killed ones continued. The report gives, per
schedule, the evaluation's number of high-quality images (ground truth) and
first HQI step on P0 (mean +- std over seeds of the per-seed means over 10
trials), written to ``benchmarks/results/coaching_effect/summary.{json,md}``.
``--report-only`` rebuilds the summary from the recorded runs without launching any: their run folders, or their
packed record (``python -m rus_coach.analysis.pack``: the recorded quick and medium runs are packed in
``benchmarks/results/quick/`` and ``benchmarks/results/medium/``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from rus_coach.analysis import records
from rus_coach.analysis.compare import holm, seed_statistics
from rus_coach.analysis.curves import plot_speed_curves
from rus_coach.analysis.learning_speed import learning_speed

ROOT = Path(__file__).resolve().parents[1]
METRICS = ("n_hqi_gt", "first_hqi_step_gt", "n_hqi_pred", "err_p", "err_o", "err_f")
RESULTS = ROOT / "benchmarks" / "results"
FINAL_EVAL_SEED = 60417
"""The medium comparison's final evaluation seed (benchmarks/results/medium/PLAN.md): used for nothing else."""
TUNING_CURVE_SEED = 3031
"""The learning-speed evaluations' seed while recipes are tuned (benchmarks/results/speed_tuning/PLAN.md): not
the default curve seed, nor any final evaluation's."""
RECIPE_ARMS = ["paper", "rlpd", "rlif", "bc", "gated_kl", "whole_trajectory", "rlpd_bc", "rlpd_trajectory", "bc_strong"]
"""The recipes the speed tuning screens, each at the paper's every_1250 budget (conf/coaching/); the last three were
added after looks at its first seeds (benchmarks/results/speed_tuning/PLAN.md)."""
SPEED_RECIPES = ["bc", "rlpd_trajectory"]
"""The two recipes the speed tuning screen chose by its plan's rule (benchmarks/results/speed_tuning/README.md), for
the pre-registered speed comparison (benchmarks/results/speed/PLAN.md); the first is the better one."""
SPEED_SEEDS = list(range(201, 209))
"""The speed comparison's eight training seeds: none used in tuning (101-103) nor in any earlier record."""
SPEED_CURVE_SEED = 4051
"""The speed comparison's learning-speed evaluations' seed: not the tuning one, nor the default, nor a final one's."""
SPEED_EVAL_SEED = 80233
"""The speed comparison's final evaluation seed (its runs' own ``eval_seed``): never used before its runs."""
SCALES = {
    "quick": {
        "steps": 20000,
        "seeds": [0, 1, 2],
        "schedules": ["none", "every_2k", "every_1k", "every_500"],
        "runs": RESULTS / "quick" / "runs",
        "out": RESULTS / "coaching_effect",
        "final_trials": None,
    },
    "medium": {
        "steps": 50000,
        "seeds": [0, 1, 2, 3, 4],
        "schedules": ["none", "every_5k", "every_2500", "every_1250"],
        "runs": RESULTS / "medium" / "runs",
        "out": RESULTS / "medium",
        "final_trials": 50,
    },
    "speed_tuning": {
        "steps": 25000,
        "seeds": [101],
        "schedules": ["none", *(f"{recipe}@every_1250" for recipe in RECIPE_ARMS)],
        "runs": RESULTS / "speed_tuning" / "runs",
        "out": RESULTS / "speed_tuning",
        "final_trials": None,
        "overrides": [f"logger.curve_seed={TUNING_CURVE_SEED}"],
    },
    "speed": {
        "steps": 30000,
        "seeds": SPEED_SEEDS,
        "schedules": [
            "none",
            "paper@every_1250",
            *(f"{recipe}@every_1250" for recipe in SPEED_RECIPES),  # the paper's budget: same sessions, corrections
            f"{SPEED_RECIPES[0]}@every_500",  # secondary: 2.5x the coach's effort
        ],
        "runs": RESULTS / "speed" / "runs",
        "out": RESULTS / "speed",
        "final_trials": None,  # each run's own final evaluation, 50 trials from the plan's eval seed
        "overrides": [f"logger.curve_seed={SPEED_CURVE_SEED}", f"eval_seed={SPEED_EVAL_SEED}", "logger.eval_trials=50"],
    },
}
"""Per scale: steps, seeds, arms (``schedules``), run folders, report folder, final-evaluation trials, and the
overrides of every run (before the command line's)."""


def arm_overrides(arm: str) -> list[str]:
    """The training overrides of a comparison arm: ``<schedule>`` (conf/schedule/; the default recipe) or
    ``<recipe>@<schedule>`` (a recipe of conf/coaching/ at that schedule)."""
    recipe, _, schedule = arm.rpartition("@")
    return [*([f"coaching={recipe}"] if recipe else []), f"+schedule={schedule}"]


def arm_error(arm: str) -> str | None:
    """What is wrong with an arm's name, naming the valid choices (None: nothing)."""
    recipe, at, schedule = arm.rpartition("@")
    if at and not recipe:
        return f"arm {arm!r} names no recipe before '@' (an arm: SCHEDULE or RECIPE@SCHEDULE)"
    for group, name in (("coaching", recipe), ("schedule", schedule)):
        valid = sorted(p.stem for p in (ROOT / "conf" / group).glob("*.yaml"))
        if (name or group == "schedule") and name not in valid:
            return f"unknown {group} {name!r} in arm {arm!r}; valid: {valid} (an arm: SCHEDULE or RECIPE@SCHEDULE)"
    return None


def run_one(schedule: str, seed: int, steps: int, out: Path, extra: list[str], final_trials: int | None = None) -> Path:
    """Train one run of arm ``schedule`` (``arm_overrides``; resume=auto: a finished run is skipped, a killed one
    continued from its checkpoint) and, with ``final_trials``, evaluate it and its expert on P0 and P1 from
    ``FINAL_EVAL_SEED``."""
    run_dir = out / schedule / f"seed{seed}"
    inside = Path(os.path.relpath(run_dir, ROOT)) if run_dir.resolve().is_relative_to(ROOT) else run_dir
    # the run folder as the run's own records name it: relative to the repository, no absolute paths
    overrides = [
        *arm_overrides(schedule),
        f"total_steps={steps}",
        f"seed={seed}",
        "logger.video=false",
        "logger.wandb.mode=disabled",
        "resume=auto",
        f"hydra.run.dir={inside}",
        "hydra.output_subdir=null",
        *extra,
        *(["coaching.every=0"] if schedule.rpartition("@")[2] == "none" else []),  # uncoached, whatever extra says
    ]  # config.yaml is the run's config record; Hydra's copy holds cwd
    one_thread = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-m", "rus_coach.train", *overrides], cwd=ROOT, check=True, env=one_thread)
    for phantom in ("p0", "p1") if final_trials else ():
        which = {"trials": final_trials, "eval_seed": FINAL_EVAL_SEED}
        path = records.evaluation_path(run_dir, phantom, **which)
        if not path.is_file():
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "rus_coach.evaluate",
                    f"checkpoint={run_dir}",
                    f"env={phantom}",
                    f"trials={final_trials}",
                    f"eval_seed={FINAL_EVAL_SEED}",
                    f"out={path}",
                ],
                cwd=ROOT,
                check=True,
                env=one_thread,
                stdout=subprocess.DEVNULL,
            )
        evaluate_expert(run_dir, phantom, **which)
    return run_dir


def evaluate_expert(
    run_dir: records.Run, phantom: str = "p0", *, trials: int | None = None, eval_seed: int | None = None
) -> dict | None:
    """The run's final approximate expert policy under the protocol (the run's own trials and eval seed unless
    given; None without coaching).

    A diagnostic: if the expert scans better than the actor, the coach's knowledge reached
    pi(a | s, theta_hat*) but not the policy it is meant to pull.
    """
    which = {"trials": trials, "eval_seed": eval_seed, "policy": "expert"}
    if records.has_evaluation(run_dir, phantom, **which):
        return records.evaluation(run_dir, phantom, **which)
    if not records.coaching(run_dir):  # an uncoached run has no expert (and needs no checkpoint to say so)
        return None
    path = records.evaluation_path(run_dir, phantom, **which)
    if isinstance(run_dir, records.PackedRun):
        raise FileNotFoundError(f"{path} is missing, and a packed run keeps no checkpoint to evaluate its expert")
    import rus_coach.runtime.rendering  # noqa: F401  (GL backend before mujoco)
    from rus_coach.storage.checkpoint import load_checkpoint
    from rus_coach.config import saved_config
    from rus_coach.evaluate import policy_from_checkpoint
    from rus_coach.coaching.expert_policy import make_expert_policy
    from rus_coach.evaluate import evaluate_policy

    payload = load_checkpoint(run_dir)
    if not payload.get("coaching"):
        return None
    cfg = saved_config(payload)
    expert = make_expert_policy(policy_from_checkpoint(payload), cfg.coaching.expert.min_scale)
    expert.load_state_dict(payload["coaching"]["expert"])
    result = evaluate_policy(
        expert,
        phantom,
        trials=trials or cfg.logger.eval_trials,
        eval_seed=cfg.eval_seed if eval_seed is None else eval_seed,
        env=cfg.env,
    )
    path.write_text(json.dumps(result, indent=2))
    return result


MEDIUM_AS_PAPER = {"none": "none", "every_5k": "every_20k", "every_2500": "every_10k", "every_1250": "every_5k"}
"""The medium arms as the paper's policies (its schedules at a quarter of its steps)."""
MEDIUM_LABELS = {
    "none": "No coaching",
    "every_20k": "Coached every 5k (the paper's 20k)",
    "every_10k": "Coached every 2.5k (the paper's 10k)",
    "every_5k": "Coached every 1.25k (the paper's 5k)",
}
"""The figure's legend: each medium arm's own schedule, the paper's policy it stands for."""
MEDIUM_TARGET = ("every_1250", "none")
"""The plan's primary comparison: coached every 1.25k against no coaching, on P0."""


COLUMNS = {
    "n_hqi_gt": ("HQIs per trial", 1.0, 1),
    "first_hqi_step_gt": ("first HQI step (51: none)", 1.0, 1),
    "err_p": ("err_p (mm)", 1e3, 2),
    "err_o": ("err_o (rad)", 1.0, 3),
    "err_f": ("err_f (N)", 1.0, 2),
}
"""Per-trial measure -> (column title, unit scale, decimals) of the report's tables."""
ERRORS = ("err_p", "err_o", "err_f")
LATE_TRAINING = 20000
"""Env steps after which the seed table's training HQI rate is averaged (past every arm's rise)."""


def _mean_sd(values, decimals: int, scale: float = 1.0) -> str:
    """Mean +- the sample sd (n - 1) over seeds, in fixed decimals."""
    values = np.asarray(values, dtype=float) * scale
    sd = float(np.std(values, ddof=1)) if values.size > 1 else 0.0
    return f"{np.mean(values):.{decimals}f} +- {sd:.{decimals}f}"


def _test_cell(test: dict, decimals: int, scale: float = 1.0) -> str:
    low, high = (scale * x for x in test["ci"])
    return (
        f"{scale * test['difference']:+.{decimals}f} [{low:+.{decimals}f}, {high:+.{decimals}f}], p = {test['p']:.3f}"
    )


def medium_report(
    runs_dir: Path, out: Path, schedules: list[str], seeds: list[int], trials: int = SCALES["medium"]["final_trials"]
) -> Path:
    """``out/README.md`` and ``summary.json`` of the pre-registered medium comparison (PLAN.md): per arm and
    phantom the seed means, each coached arm's difference to none with its exact permutation p and seed-bootstrap
    CI, the secondary tests, pi_hat's figures, the sessions, the learning curves with seed bands, and the plan's
    target judged."""
    from rus_coach.analysis.curves import plot_learning_curves

    which = {"trials": trials, "eval_seed": FINAL_EVAL_SEED}
    runs = {arm: [records.run_at(runs_dir / arm / f"seed{k}") for k in seeds] for arm in schedules}
    missing = [str(run) for group in runs.values() for run in group if not records.has_evaluation(run, "p1", **which)]
    if missing:
        raise SystemExit(
            f"these runs have not finished their final evaluation (rerun the same command to continue them): {missing}"
        )
    summary: dict = {"seeds": seeds, "eval_seed": FINAL_EVAL_SEED, "trials": which["trials"], "arms": {}}
    lines = [
        "# Coaching at 50k env steps: the pre-registered comparison",
        "",
        "Plan (written before the runs): [PLAN.md](PLAN.md), copied at the end of this page. Command: "
        "`python experiments/coaching_effect.py --scale medium --jobs 2`. "
        f"{len(seeds)} seeds per arm; each run's {which['trials']} trials from eval seed {FINAL_EVAL_SEED} "
        "reduced to their mean; a cell is the mean +- sd (n - 1) of the seed means. Differences to `none` are "
        "tested on the seed means: one-sided exact permutation p in the direction that favours coaching (more "
        "HQIs, an earlier first HQI, smaller errors) and a seed-bootstrap 95 % CI of the difference.",
        "",
    ]
    lines += arm_tables(runs, which, summary)
    lines += seed_table(runs, summary)
    lines += expert_section(runs, which, summary)
    curves = plot_learning_curves(
        {MEDIUM_AS_PAPER[arm]: group for arm, group in runs.items()},
        out / "learning_curves.png",
        step_scale=0.25,
        labels=MEDIUM_LABELS,
        title="50k steps on P0, mean +- std over seeds\n(dashed: the paper's convergence steps at a quarter)",
    )
    summary["convergence_step"] = curves
    lines += [
        *coaching_sessions(runs, summary),
        "## Learning curves",
        "",
        "![learning curves](learning_curves.png)",
        "",
        *training_hqi_windows(runs, summary),
        *reference_policies(runs),
        "## The plan's target",
        "",
    ]
    coached, none = MEDIUM_TARGET
    if coached in runs and none in runs:
        p0 = summary["arms"][coached]["p0"]
        ratio = np.mean(p0["seed_means"]["n_hqi_gt"]) / max(
            np.mean(summary["arms"][none]["p0"]["seed_means"]["n_hqi_gt"]), 1e-12
        )
        order = [
            np.mean(summary["arms"][a]["p0"]["seed_means"]["n_hqi_gt"])
            for a in ("every_1250", "every_2500", "every_5k", "none")
            if a in runs
        ]
        checks = {
            "HQIs >= 2x none": bool(ratio >= 2),
            "HQIs p < 0.05": p0["tests"]["n_hqi_gt"]["p"] < 0.05,
            "first HQI earlier, p < 0.05": p0["tests"]["first_hqi_step_gt"]["p"] < 0.05,
            "means ordered 1.25k >= 2.5k >= 5k >= none": all(x >= y for x, y in zip(order, order[1:])),
        }
        # a trial holds one image per step: 2x none's mean beyond that is out of reach whatever coaching does
        trial_steps = records.evaluation(runs[none][0], "p0", **which)["steps"]
        none_mean = float(np.mean(summary["arms"][none]["p0"]["seed_means"]["n_hqi_gt"]))
        summary["target"] = {
            "ratio_to_none": float(ratio),
            "trial_steps": trial_steps,
            "two_x_none_reachable": bool(2 * none_mean <= trial_steps),
            **checks,
        }
        lines += [f"- {name}: {'met' if ok else 'missed'}" for name, ok in checks.items()]
        lines.append(f"- every_1250 / none HQIs per trial on P0: {ratio:.2f}")
        lines.append(
            f"- a trial has {trial_steps} steps, one image each, so at most {trial_steps} HQIs: 2x none's "
            f"{none_mean:.3g} is {2 * none_mean:.3g}, "
            + ("within reach" if 2 * none_mean <= trial_steps else "beyond any policy at this scale")
        )
    lines += ["", *configurations_run(runs_dir)]
    discussion, plan = out / "discussion.md", out / "PLAN.md"
    if discussion.is_file():  # written by hand once the numbers are in: why they came out as they did
        lines += ["", "## Discussion", "", discussion.read_text()]
    if plan.is_file():  # the plan itself, as written before the runs, its headings one level down
        lines += [
            "",
            "## The plan, as written before the runs",
            "",
            *(f"##{line}" if line.startswith("#") else line for line in plan.read_text().splitlines()),
        ]
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "README.md").write_text("\n".join(lines) + "\n")
    return out / "README.md"


def arm_tables(runs: dict[str, list[records.Run]], which: dict, summary: dict) -> list[str]:
    """The report's P0 and P1 tables (every arm's seed means, the primary tests against none) and the secondary
    table of the errors against none; the seed means and tests also go into ``summary``."""
    from rus_coach.analysis.compare import MEASURES, seed_means, seed_statistics

    alternatives = {**MEASURES, **{key: "less" for key in ERRORS}}  # the direction that favours coaching
    trials_per_arm = {arm: len(group) * which["trials"] for arm, group in runs.items()}
    lines, error_rows, errors = (
        [],
        [],
        [
            "## Secondary: the errors against none",
            "",
            "The pose and force errors at each trial's best-reward step, coached arm - none on the seed "
            "means, [95 % CI], one-sided p (smaller errors); named secondary in the plan, not corrected "
            "for multiplicity.",
            "",
            "| arm | phantom | " + " | ".join(f"{COLUMNS[key][0]} - none" for key in ERRORS) + " |",
            "|---|---|---|---|---|",
        ],
    )
    for phantom in ("p0", "p1"):
        lines += [
            f"## {phantom.upper()}",
            "",
            "| arm | " + " | ".join(title for title, _, _ in COLUMNS.values()) + " | trials with an HQI | "
            "HQIs - none [95 % CI], p (more) | first HQI - none [95 % CI], p (earlier) |",
            "|---|" + "---|" * (len(COLUMNS) + 3),
        ]
        baseline = {key: seed_means(runs["none"], phantom, key, **which) for key in COLUMNS} if "none" in runs else {}
        for arm, group in runs.items():
            means = {key: seed_means(group, phantom, key, **which) for key in COLUMNS}
            with_hqi = sum(int((records.trials(run, phantom, "n_hqi_gt", **which) > 0).sum()) for run in group)
            tests = {
                key: seed_statistics(means[key], baseline[key], alternative)
                for key, alternative in alternatives.items()
                if arm != "none" and baseline
            }
            summary["arms"].setdefault(arm, {})[phantom] = {
                "seed_means": {k: v.tolist() for k, v in means.items()},
                "trials_with_hqi": with_hqi,
                "tests": tests,
            }
            primary = [_test_cell(tests[key], 2) for key in MEASURES] if tests else ["-", "-"]
            lines.append(
                f"| {arm} | "
                + " | ".join(_mean_sd(means[key], decimals, scale) for key, (_, scale, decimals) in COLUMNS.items())
                + f" | {with_hqi} / {trials_per_arm[arm]} | "
                + " | ".join(primary)
                + " |"
            )
            if tests:
                error_rows.append(
                    f"| {arm} | {phantom.upper()} | "
                    + " | ".join(_test_cell(tests[key], COLUMNS[key][2], COLUMNS[key][1]) for key in ERRORS)
                    + " |"
                )
        lines.append("")
    return lines + ([*errors, *error_rows, ""] if error_rows else [])


def seed_table(runs: dict[str, list[records.Run]], summary: dict) -> list[str]:
    """The report's table of each seed's HQIs per trial (the values the tests run on) and its training HQI rate
    past ``LATE_TRAINING`` env steps (``metrics.csv``'s ground-truth ``hqi_rate_gt``)."""
    lines = [
        "## Each seed",
        "",
        "HQIs per trial of each seed (seed 0 first), the values the tests above run on, and each seed's "
        f"training HQI rate after {LATE_TRAINING // 1000}k env steps (the share of its collected steps at "
        "ground-truth q >= 4, `metrics.csv`).",
        "",
        "| arm | P0 | P1 | training HQI rate after 20k |",
        "|---|---|---|---|",
    ]
    for arm, group in runs.items():
        late = []
        for run in group:
            steps, rate = records.curve(run, "hqi_rate_gt")
            late.append(float(rate[steps > LATE_TRAINING].mean()) if (steps > LATE_TRAINING).any() else None)
        summary["arms"][arm]["training_hqi_rate_late"] = late
        hqis = [", ".join(f"{v:.1f}" for v in summary["arms"][arm][p]["seed_means"]["n_hqi_gt"]) for p in ("p0", "p1")]
        rates = ", ".join("-" if v is None else f"{v:.2f}" for v in late)
        lines.append(f"| {arm} | {hqis[0]} | {hqis[1]} | {rates} |")
    return lines + [""]


EXPERT_WINDOW = 10000
"""Env steps per window of pi_hat's short evaluations in the report."""


def _window_table(per_arm: dict[str, np.ndarray], window: int, decimals: int) -> list[str]:
    """A markdown table of per-window values ([seeds, windows] per arm): a column per window, seed mean +- sd."""
    width = max(values.shape[1] for values in per_arm.values())
    return [
        "| arm | " + " | ".join(f"{k * window // 1000}-{(k + 1) * window // 1000}k" for k in range(width)) + " |",
        "|---|" + "---|" * width,
        *(
            f"| {arm} | " + " | ".join(_mean_sd(column, decimals) for column in values.T) + " |"
            for arm, values in per_arm.items()
        ),
    ]


def expert_section(runs: dict[str, list[records.Run]], which: dict, summary: dict) -> list[str]:
    """The report's pi_hat figures: under the final protocol on P0 and P1, against its own run's actor (paired
    by seed, two-sided), and its per-session short evaluation (``coaching.csv``) per ``EXPERT_WINDOW``."""
    from rus_coach.analysis.compare import seed_means, seed_statistics
    from rus_coach.analysis.summary import reward_windows

    logs = {arm: [records.coaching(run) for run in group] for arm, group in runs.items()}
    coached = {arm: group for arm, group in runs.items() if all(logs[arm])}
    if not coached:
        return []
    seeds = len(next(iter(coached.values())))
    lines = [
        "## pi_hat, the approximate expert",
        "",
        "pi_hat after the last session under the final protocol, and against the actor of the same run "
        "(pi_hat - actor on P0, paired by seed: exact sign-flip permutation test, two-sided, and a seed "
        f"bootstrap; with {seeds} seeds the smallest two-sided p is {2 / 2**seeds:.3f}); its short "
        "evaluation after each session (5 trials x 50 steps, its own eval seed).",
        "",
        "| arm | HQIs per trial, P0 | first HQI step, P0 | HQIs per trial, P1 | pi_hat - actor, P0 HQIs "
        "[95 % CI], p | short evaluation, mean over sessions | at the last session |",
        "|---|---|---|---|---|---|---|",
    ]
    windows = {}
    for arm, group in coached.items():
        expert = {
            (p, key): seed_means(group, p, key, policy="expert", **which)
            for p in ("p0", "p1")
            for key in ("n_hqi_gt", "first_hqi_step_gt")
        }
        actor = np.array(summary["arms"][arm]["p0"]["seed_means"]["n_hqi_gt"])
        against = (
            seed_statistics(expert["p0", "n_hqi_gt"], actor, "two-sided", paired=True) if len(group) > 1 else None
        )  # one seed: nothing to permute
        sessions = [records.column(rows, "expert_hqi_per_trial") for rows in logs[arm]]
        last = np.array([hqis[-1] for _, hqis in sessions])
        windows[arm] = np.array([reward_windows(steps, hqis, window=EXPERT_WINDOW) for steps, hqis in sessions])
        summary["arms"][arm]["expert"] = {
            "p0": expert["p0", "n_hqi_gt"].tolist(),
            "p1": expert["p1", "n_hqi_gt"].tolist(),
            "first_hqi_step_p0": expert["p0", "first_hqi_step_gt"].tolist(),
            "against_actor_p0": against,
            "per_session": [float(v) for _, hqis in sessions for v in hqis],
            "last_session": last.tolist(),
            "per_window": windows[arm].mean(axis=0).tolist(),
        }
        lines.append(
            f"| {arm} | {_mean_sd(expert['p0', 'n_hqi_gt'], 1)} | {_mean_sd(expert['p0', 'first_hqi_step_gt'], 1)}"
            f" | {_mean_sd(expert['p1', 'n_hqi_gt'], 1)} | {_test_cell(against, 1) if against else '-'} | "
            f"{np.mean(np.concatenate([h for _, h in sessions])):.1f} | {_mean_sd(last, 1)} |"
        )
    lines += [
        "",
        f"pi_hat's short evaluation per {EXPERT_WINDOW // 1000}k env steps (the sessions after lo and "
        "up to hi env steps), HQIs per trial, seed mean +- sd:",
        "",
        *_window_table(windows, EXPERT_WINDOW, 1),
    ]
    return lines + [""]


def coaching_sessions(runs: dict[str, list[records.Run]], summary: dict) -> list[str]:
    """The report's table of each coached arm's sessions from ``coaching.csv``: how many, the share that ended
    at q >= 4, and at the last session R^c's rows and their q >= 4 share, the learnt weights w_c and w_pi of
    eq. 6 (seed mean +- sd), and a session's wall time; also into ``summary``."""
    lines = [
        "## Coaching sessions",
        "",
        "From each run's `coaching.csv`: sessions ending at the coach's q >= 4, and at the last session R^c's "
        "rows, their share at q >= 4 and the learnt weights of eq. 6 (seed mean +- sd; w_c and w_pi start at their "
        "prior 0.02 and are bounded by 0.2, `rus_coach/coaching/reward.py`); a session's wall time is "
        "the median over all sessions (a few sessions ran while the sweep was paused for timings).",
        "",
        "| arm | sessions | ending at q >= 4 | R^c rows | R^c q >= 4 share | w_c | w_pi | session (s, median) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    rows = []
    for arm, group in runs.items():
        sessions = [records.coaching(run) for run in group]
        if not all(sessions):
            continue
        after = np.array([float(row["coach_quality_after"]) for rows in sessions for row in rows])
        last = {
            key: np.array([float(rows[-1][key]) for rows in sessions])
            for key in ("coach_buffer_rows", "coach_buffer_hqi_share", "w_c", "w_pi")
        }
        seconds = np.array([float(row["coach_session_s"]) for rows in sessions for row in rows])
        summary["arms"][arm]["sessions"] = {
            "count": int(after.size),
            "ending_q4": float((after >= 4).mean()),
            **{k: v.tolist() for k, v in last.items()},
        }
        rows.append(
            f"| {arm} | {after.size} | {(after >= 4).mean():.1%} | {_mean_sd(last['coach_buffer_rows'], 0)} | "
            f"{_mean_sd(last['coach_buffer_hqi_share'], 2)} | {_mean_sd(last['w_c'], 3)} | "
            f"{_mean_sd(last['w_pi'], 3)} | {np.median(seconds):.1f} |"
        )
    return [*lines, *rows, ""] if rows else []


HQI_WINDOW = 5000
"""Env steps per window of the report's training HQI rates."""


def training_hqi_windows(runs: dict[str, list[records.Run]], summary: dict) -> list[str]:
    """The report's table of each arm's training HQI rate (``metrics.csv``'s ``hqi_rate_gt``: the share of
    collected steps rated q >= 4 by the ground truth) per ``HQI_WINDOW`` env steps, seed mean +- sd; the seed
    means also go into ``summary``. It shows when each arm learnt to scan, not only where it ended."""
    from rus_coach.analysis.summary import reward_windows

    per_arm = {
        arm: np.array([reward_windows(*records.curve(run, "hqi_rate_gt"), window=HQI_WINDOW) for run in group])
        for arm, group in runs.items()
    }
    for arm, per_seed in per_arm.items():
        summary["arms"][arm]["training_hqi_rate"] = per_seed.mean(axis=0).tolist()
    return [
        "## Training HQI rate per 5k env steps",
        "",
        "The share of the collected steps with ground-truth q >= 4 (`metrics.csv`'s `hqi_rate_gt`), mean per "
        f"{HQI_WINDOW}-step window, seed mean +- sd.",
        "",
        *_window_table(per_arm, HQI_WINDOW, 2),
        "",
    ]


def reference_policies(runs: dict[str, list[records.Run]]) -> list[str]:
    """The report's lines on the fixed policies each run evaluates beside its own at the end of training (its
    default protocol, ``eval_scripted_<p>.json`` and ``eval_random_<p>.json``): the scripted coach scanning on its
    own, the skill the corrections come from, and random actions. Left out where no run has them."""
    lines = []
    for policy, what in (
        ("scripted", "the scripted coach scanning on its own (the expert whose corrections the coached arms get)"),
        ("random", "random actions"),
    ):
        found = [run for group in runs.values() for run in group if records.has_evaluation(run, "p1", policy=policy)]
        if not found:
            continue
        first = records.evaluation(found[0], "p0", policy=policy)
        figures = [
            tuple(records.evaluation(run, p, policy=policy)["mean"]["n_hqi_gt"] for p in ("p0", "p1")) for run in found
        ]
        hqis = {p: float(np.mean([f[i] for f in figures])) for i, p in enumerate(("p0", "p1"))}
        lines.append(
            f"- {what}: {hqis['p0']:.3g} HQIs per trial on P0, {hqis['p1']:.3g} on P1 ({first['trials_n']} "
            f"trials from eval seed {first['eval_seed']}, each run's end-of-training evaluation; "
            + (
                f"the same figure in all {len(found)} runs)"
                if len(set(figures)) == 1
                else f"mean over {len(found)} runs)"
            )
        )
    return ["## Reference policies", "", *lines, ""] if lines else []


MEDIUM_CONFIGURATIONS = (
    "No other configuration was trained for this comparison: every arm is the shipped default but for "
    "its schedule, and nothing was tuned on these runs (the plan, below). The "
    "configurations tried before it, while the coaching was developed (four pilot rounds at 50k steps, "
    "failures included), are in [../pilot_50k/README.md](../pilot_50k/README.md), and the uncoached "
    "state's in [../informative_state/README.md](../informative_state/README.md)."
)
"""What the medium report says of the configurations behind it."""


def configurations_run(runs_dir: Path, behind: str = MEDIUM_CONFIGURATIONS) -> list[str]:
    """The report's section listing every run under ``runs_dir`` (any arm, planned or not; folders or packed):
    finished or not, how often it was started again (its ``train.log`` has a line per start), its wall time;
    ``behind``: what else was (not) tried for the comparison."""
    lines = [
        "## Every configuration run for this comparison",
        "",
        "Every run folder under the comparison's `runs/`, planned arm or not. The sweep's command was "
        "started again after each working session that ended it (a session's end kills its jobs): a run killed "
        "mid-way continued from its last checkpoint (`resume=auto`, counted as resumed), one killed before its "
        "first checkpoint started over, a finished one only re-checked its evaluation (counted in neither). " + behind,
        "",
        "| arm | run | finished | resumed from a checkpoint | started over | training wall time (h) | CPU |",
        "|---|---|---|---|---|---|---|",
    ]
    for arm, by_seed in records.runs_in(runs_dir).items():
        for seed, run in by_seed.items():
            starts = records.starts(run)
            resumed = sum("] - resuming " in line for line in starts)  # a line per start from a checkpoint
            over = max(0, sum("] - training " in line for line in starts) - 1)  # from nothing, after the first
            try:
                wall, done = f"{records.status(run)['train_wall_s'] / 3600:.2f}", True
            except FileNotFoundError:
                wall, done = "-", False
            cpus = ", ".join(sorted(cpu_kinds(run)))
            lines.append(f"| {arm} | seed{seed} | {'yes' if done else 'no'} | {resumed}x | {over}x | {wall} | {cpus} |")
    return lines


def cpu_kinds(run: records.Run) -> set[str]:
    """The kinds of CPU a run trained on, one per start and resume (``code.machine`` of its config.yaml, from
    ``rus_coach.runtime.provenance.machine``); ``unrecorded`` for a start from before runs named their machine."""
    code = records.code(run) or {}
    return {
        f"{m['cpu']} ({m['torch_kernels']})" if (m := entry.get("machine")) else "unrecorded"
        for entry in (code, *code.get("resumed", []))
    }


def pairing_lines(runs: dict[str, list[records.Run]], seeds: list[int]) -> list[str]:
    """The report's word on where the arms of each seed trained: they share their random streams until coaching
    first acts only on one kind of CPU (elsewhere float rounding parts them from the first update, as another
    seed would), so a seed whose arms ran on several kinds, or on unrecorded ones, is named."""
    kinds = {seed: {arm: cpu_kinds(group[i]) for arm, group in runs.items()} for i, seed in enumerate(seeds)}
    every = set().union(*(k for by_arm in kinds.values() for k in by_arm.values()))
    if every == {"unrecorded"}:
        return ["", "No run here names its CPU (all were recorded before runs named their machine)."]
    if len(every) == 1:
        return ["", f"Every run trained on one kind of CPU, {every.pop()}: each seed's arms share their streams."]
    lines = [
        "",
        "Seeds whose arms did not all train on one recorded kind of CPU (still paired by seed, but their streams "
        "part from the first update, as another seed's would; every run's CPU is in the last table):",
    ]
    for seed, by_arm in kinds.items():
        seen = set().union(*by_arm.values())
        if len(seen) > 1 or "unrecorded" in seen:
            lines.append(f"- seed {seed}: " + "; ".join(f"{arm} {', '.join(sorted(k))}" for arm, k in by_arm.items()))
    return lines


SPEED_MEASURES = {
    "steps_to_50": ("env steps to 50 % of the scripted coach", "less", 0),
    "steps_to_80": ("env steps to 80 %", "less", 0),
    "auc": ("area under the curve per step (HQIs per trial)", "greater", 2),
    "final_n_hqi_gt": ("last evaluated HQIs per trial", "greater", 1),
    "p0_n_hqi_gt": ("final evaluation on P0 (HQIs per trial)", "greater", 1),
    "p1_n_hqi_gt": ("final evaluation on P1 (HQIs per trial)", "greater", 1),
}
"""The learning-speed figures a speed report tests (``rus_coach.analysis.learning_speed``) -> (what it is, the
alternative under which a coached arm is better, decimals)."""


def speed_figures(run: records.Run) -> dict:
    """One run's learning-speed figures, its final evaluation on P0 and P1 (the run's own) and the coach's effort."""
    speed = learning_speed(run)
    if speed is None:
        raise SystemExit(f"{run} has no learning-speed evaluations (eval_curve.csv): run it with logger.eval_every > 0")
    figures = {**speed, **{f"{p}_n_hqi_gt": records.evaluation(run, p)["mean"]["n_hqi_gt"] for p in ("p0", "p1")}}
    sessions = records.coaching(run)
    judged = [float(row["expert_hqi_per_trial"]) for row in sessions if row.get("expert_hqi_per_trial")]
    figures["expert_hqi_per_trial_last"] = judged[-1] if judged else None
    return figures


def speed_report(
    runs_dir: Path, out: Path, arms: list[str], seeds: list[int], title: str, targets: bool = False
) -> Path:
    """``out/README.md`` and ``summary.json`` of a learning-speed comparison: per arm and seed the figures of
    ``speed_figures``, and with two seeds or more each coached arm's paired difference to ``none`` (exact
    sign-flip permutation over the seeds, seed-bootstrap CI; censored crossings enter at their censoring step, a
    bound that favours none), the curves with seed bands, and every configuration run."""
    runs = {arm: [records.run_at(runs_dir / arm / f"seed{k}") for k in seeds] for arm in arms}
    missing = [str(run) for group in runs.values() for run in group if not records.has_evaluation(run, "p1")]
    if missing:
        raise SystemExit(f"these runs have not finished (rerun the same command to continue them): {missing}")
    figures = {arm: [speed_figures(run) for run in group] for arm, group in runs.items()}
    summary = {"title": title, "arms": arms, "seeds": seeds, "figures": figures, "tests": {}}
    lines = [f"# {title}", "", "Per arm and seed (`≥`: censored, the level not reached by the run's end):", ""]
    lines += [
        "| arm | seed | steps to 50 % | steps to 80 % | AUC | last curve | P0 | P1 | corrections | pi_hat |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for arm, group in figures.items():
        for seed, f in zip(seeds, group):
            cells = [("≥" if f[f"censored_{key}"] else "") + f"{f[f'steps_to_{key}']:.0f}" for key in (50, 80)]
            effort = f.get("effort", {}).get("corrections")
            expert = f["expert_hqi_per_trial_last"]
            lines.append(
                f"| {arm} | {seed} | {cells[0]} | {cells[1]} | {f['auc']:.2f} | {f['final_n_hqi_gt']:.1f} | "
                f"{f['p0_n_hqi_gt']:.1f} | {f['p1_n_hqi_gt']:.1f} | {'-' if effort is None else f'{effort:.0f}'} | "
                f"{'-' if expert is None else f'{expert:.1f}'} |"
            )
    if len(seeds) >= 2 and "none" in figures:
        lines += ["", "Each arm against `none`, paired by seed (difference of means [95 % CI], one-sided p):", ""]
        lines += ["| arm | " + " | ".join(label for label, _, _ in SPEED_MEASURES.values()) + " | Holm p, 50 % |"]
        lines += ["|---" * (len(SPEED_MEASURES) + 2) + "|"]
        for arm in (a for a in arms if a != "none"):
            tests = {}
            for key, (_, alternative, _) in SPEED_MEASURES.items():
                a = [f[key] for f in figures[arm]]
                b = [f[key] for f in figures["none"]]
                tests[key] = seed_statistics(a, b, alternative, paired=True)
            summary["tests"][arm] = tests
        coached = list(summary["tests"])  # Holm's correction across the recipes, on the primary measure
        for arm, p in zip(coached, holm([summary["tests"][arm]["steps_to_50"]["p"] for arm in coached])):
            summary["tests"][arm]["steps_to_50"]["p_holm"] = p
        for arm in coached:
            tests = summary["tests"][arm]
            cells = [_test_cell(tests[key], decimals) for key, (_, _, decimals) in SPEED_MEASURES.items()]
            lines.append(f"| {arm} | " + " | ".join(cells) + f" | {tests['steps_to_50']['p_holm']:.3f} |")
        if targets:  # the pre-registered comparison's verdict (a screen's figures are read as a screen)
            lines += speed_targets(figures, summary)
    out.mkdir(parents=True, exist_ok=True)
    figure = plot_speed_curves(runs, out / "speed_curves.png")
    behind = "Each arm is the shipped default but for its recipe and schedule (the plan in PLAN.md beside this file)."
    lines += pairing_lines(runs, seeds)
    lines += ["", f"![learning speed]({figure.name})", "", *configurations_run(runs_dir, behind)]
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    readme = out / "README.md"
    readme.write_text("\n".join(lines) + "\n")
    return readme


SPEED_TARGET = {"steps_ratio": 0.5, "p_holm": 0.05, "p0_margin": 1.0, "auc_ratio": 1.5, "p1_p": 0.05}
"""Issue 40's target for a coached arm against ``none``: mean env steps to 50 % at most ``steps_ratio`` times none's,
with a Holm-corrected paired p below ``p_holm``, and its final P0 evaluation not below none's by more than
``p0_margin`` (the one-sided 95 % seed-bootstrap bound); the stretch: an AUC of ``auc_ratio`` times none's, and a
final P1 evaluation above none's with paired p below ``p1_p``."""


def _ratio(a: float, b: float) -> float:
    """a / b, nan where both are 0 (no ratio) and inf where only b is (comparisons with nan are false)."""
    return a / b if b else (float("inf") if a else float("nan"))


def speed_targets(figures: dict[str, list[dict]], summary: dict) -> list[str]:
    """The report's verdict on ``SPEED_TARGET`` per coached arm (also in ``summary["targets"]``)."""
    lines = ["", "Issue 40's target per arm (mean over seeds against `none`'s; censored crossings at their bound):", ""]
    lines += [
        "| arm | steps to 50 % / none's | Holm p | P0 - none, one-sided 95 % bound | target | AUC / none's | P1 p "
        "| stretch |",
        "|---|---|---|---|---|---|---|---|",
    ]
    none = figures["none"]
    base = {key: float(np.mean([f[key] for f in none])) for key in ("steps_to_50", "auc")}
    summary["targets"] = {}
    for arm, tests in summary["tests"].items():
        mean = {key: float(np.mean([f[key] for f in figures[arm]])) for key in ("steps_to_50", "auc")}
        p0 = [f["p0_n_hqi_gt"] for f in figures[arm]], [f["p0_n_hqi_gt"] for f in none]
        bound = seed_statistics(*p0, "greater", paired=True, confidence=0.90)["ci"][0]  # one-sided 95 %
        verdict = {
            "steps_ratio": _ratio(mean["steps_to_50"], base["steps_to_50"]),
            "p_holm": tests["steps_to_50"]["p_holm"],
            "p0_bound": bound,
            "auc_ratio": _ratio(mean["auc"], base["auc"]),
            "p1_p": tests["p1_n_hqi_gt"]["p"],
        }
        verdict["target"] = bool(
            verdict["steps_ratio"] <= SPEED_TARGET["steps_ratio"]
            and verdict["p_holm"] < SPEED_TARGET["p_holm"]
            and bound >= -SPEED_TARGET["p0_margin"]
        )
        verdict["stretch"] = bool(
            verdict["auc_ratio"] >= SPEED_TARGET["auc_ratio"] and verdict["p1_p"] < SPEED_TARGET["p1_p"]
        )
        summary["targets"][arm] = verdict
        lines.append(
            f"| {arm} | {verdict['steps_ratio']:.2f} | {verdict['p_holm']:.3f} | {bound:+.1f} | "
            f"{'met' if verdict['target'] else 'missed'} | {verdict['auc_ratio']:.2f} | {verdict['p1_p']:.3f} | "
            f"{'met' if verdict['stretch'] else 'missed'} |"
        )
    return lines


def summarise(out: Path, schedules: list[str], seeds: list[int]) -> dict:
    summary = {}
    for schedule in schedules:
        runs = [records.run_at(out / schedule / f"seed{s}") for s in seeds]
        per_seed = [records.evaluation(run, "p0")["mean"] for run in runs]
        summary[schedule] = {
            m: {"mean": float(np.mean([r[m] for r in per_seed])), "std": float(np.std([r[m] for r in per_seed]))}
            for m in METRICS
        }
        status = [records.status(run) for run in runs]
        summary[schedule]["per_seed_n_hqi_gt"] = [r["n_hqi_gt"] for r in per_seed]
        experts = [evaluate_expert(run) for run in runs]
        if all(e is not None for e in experts):
            summary[schedule]["expert"] = {
                m: float(np.mean([e["mean"][m] for e in experts])) for m in ("n_hqi_gt", "first_hqi_step_gt")
            }
        summary[schedule]["train_wall_s"] = float(np.mean([s["train_wall_s"] for s in status]))
        summary[schedule]["coaching_wall_s"] = float(np.mean([s["coaching_wall_s"] for s in status]))
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", choices=sorted(SCALES), default="quick", help="the presets of the options below")
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--seeds", type=int, nargs="+", default=None)
    parser.add_argument("--schedules", nargs="+", default=None)
    parser.add_argument("--runs", type=Path, default=None, help="where the run folders are (and go)")
    parser.add_argument("--out", type=Path, default=None, help="where the summary goes")
    parser.add_argument(
        "--final-trials", type=int, default=None, help="trials of the final evaluations (medium: the plan's 50)"
    )
    parser.add_argument("--jobs", type=int, default=1, help="runs at a time, one thread each (at most one per core)")
    parser.add_argument("--report-only", action="store_true", help="rebuild the summary from the recorded runs")
    parser.add_argument("overrides", nargs="*", help="extra key=value overrides for every run")
    args = parser.parse_args()
    preset = SCALES[args.scale]
    for name in ("steps", "seeds", "schedules", "runs", "out"):
        if getattr(args, name) is None:
            setattr(args, name, preset[name])
    if args.steps < 1 or not args.seeds:
        parser.error("--steps must be >= 1 and --seeds non-empty")
    if args.final_trials is None:
        args.final_trials = preset["final_trials"]
    elif preset["final_trials"] is None or args.final_trials < 1:
        parser.error(
            f"--final-trials must be >= 1, and only where the scale has final evaluations (medium), got "
            f"{args.final_trials} with --scale {args.scale}"
        )
    if not 1 <= args.jobs <= (os.cpu_count() or 1):
        parser.error(f"--jobs must be between 1 and the {os.cpu_count()} cores, got {args.jobs}")
    for arm in args.schedules:
        if error := arm_error(arm):
            parser.error(error)
    args.overrides = [*preset.get("overrides", []), *args.overrides]
    pending = (
        []
        if args.report_only
        else [
            (schedule, seed)
            for seed in args.seeds
            for schedule in args.schedules  # a packed run is a finished record
            if not isinstance(records.run_at(args.runs / schedule / f"seed{seed}"), records.PackedRun)
        ]
    )
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:  # each job a subprocess on one thread
        for done in [
            pool.submit(run_one, schedule, seed, args.steps, args.runs, args.overrides, args.final_trials)
            for schedule, seed in pending
        ]:
            done.result()
    if args.scale.startswith("speed"):  # its report: learning speed, paired by seed
        title = f"Learning speed: {args.steps} env steps on P0, seeds {args.seeds}"
        readme = speed_report(args.runs, args.out, args.schedules, args.seeds, title, targets=args.scale == "speed")
        print(f"report: {readme}")
        return
    if args.scale == "medium":  # its report: tests on seed means, once every run has finished
        args.out.mkdir(parents=True, exist_ok=True)
        print(f"report: {medium_report(args.runs, args.out, args.schedules, args.seeds, args.final_trials)}")
        return
    summary = summarise(args.runs, args.schedules, args.seeds)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps({"steps": args.steps, "seeds": args.seeds, **summary}, indent=2))
    lines = [
        f"{args.steps} env steps on P0, seeds {args.seeds}; evaluation on P0 (10 trials x 50 steps)",
        "",
        "| schedule | " + " | ".join(METRICS) + " | n_hqi_gt per seed | train s (coaching s) |",
        "|---" * (len(METRICS) + 3) + "|",
    ]
    for schedule, values in summary.items():
        lines.append(
            f"| {schedule} | "
            + " | ".join(f"{values[m]['mean']:.3g} +- {values[m]['std']:.2g}" for m in METRICS)
            + f" | {', '.join(f'{n:.1f}' for n in values['per_seed_n_hqi_gt'])}"
            + f" | {values['train_wall_s']:.0f} ({values['coaching_wall_s']:.0f}) |"
        )
    lines += [
        "",
        "The approximate expert policy pi(a | s, theta_hat*) of each coached run, same protocol on P0 "
        "(mean over seeds):",
        "",
        "| schedule | expert n_hqi_gt | expert first_hqi_step_gt |",
        "|---|---|---|",
    ]
    for schedule, values in summary.items():
        if "expert" in values:
            lines.append(
                f"| {schedule} | {values['expert']['n_hqi_gt']:.3g} | {values['expert']['first_hqi_step_gt']:.3g} |"
            )
    (args.out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
