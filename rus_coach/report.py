"""End-of-run outputs: learning-curve PNG, evaluation video and a markdown report."""

from __future__ import annotations

import warnings
from pathlib import Path

import cv2
import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from rus_coach.analysis import records
from rus_coach.analysis.learning_speed import FRACTIONS, effort_at, figures, learning_speed
from rus_coach.evaluate import METRICS
from rus_coach.runtime.rendering import offscreen_renderer


def learning_curve(rows: list[dict], path: Path, title: str = "") -> Path:
    """Normalised average reward and HQI rate over env steps (the paper's learning-curve figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r["env_steps"] for r in rows]
    marker = "o" if len(rows) == 1 else None  # a run shorter than logger.log_every: one row, a line of no length
    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=120)
    ax.plot(steps, [r["normalized_avg_reward"] for r in rows], label="normalised average reward", marker=marker)
    ax.plot(steps, [r["hqi_rate"] for r in rows], label="HQI rate (predicted q >= 4)", alpha=0.7, marker=marker)
    ax.set_xlabel("env steps")
    ax.set_ylim(bottom=0)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def speed_curve(
    rows: list[dict],
    path: Path,
    title: str = "",
    coaching_rows: list[dict] | None = None,
    beside: tuple[str, list[dict]] | None = None,
) -> Path:
    """The learning-speed evaluations (``eval_curve.csv``): HQIs per trial over env steps, with the scripted
    sonographer's level and the 50 % / 80 % marks the steps-to figures are read at; beside it, for a coached run
    (``coaching_rows``, its ``coaching.csv``), the same curve over the corrections the coach had given.
    ``beside``: (label, rows) of another run's curve, drawn over env steps with this one's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    reference = float(rows[0]["scripted_n_hqi_gt"])
    steps, hqi = records.column(rows, "n_hqi_gt")
    axes_x = {"env steps": steps}
    if coaching_rows and "effort_corrections" in coaching_rows[0]:
        axes_x["corrections given"] = effort_at(coaching_rows, steps)["corrections"]
    fig, axes = plt.subplots(1, len(axes_x), figsize=(6 * len(axes_x), 3.5), dpi=120, squeeze=False)
    for ax, (label, x) in zip(axes[0], axes_x.items()):
        ax.plot(x, hqi, marker="o", label="policy (ground truth)")
        if beside and label == "env steps":
            ax.plot(*records.column(beside[1], "n_hqi_gt"), marker="s", color="tab:grey", label=beside[0])
        ax.axhline(reference, color="k", linestyle="--", linewidth=1, label="scripted sonographer")
        for fraction in FRACTIONS:
            ax.axhline(fraction * reference, color="grey", linestyle=":", linewidth=1)
        ax.set_xlabel(label)
        ax.set_ylabel("HQIs per trial")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def speed_lines(cfg, speed: dict) -> list[str]:
    """The report's paragraph on the learning-speed figures (``rus_coach.analysis.learning_speed.figures``)."""

    def reached(key: int) -> str:
        steps = f"{speed[f'steps_to_{key}']:.0f} env steps"
        return f"not by {steps} (censored)" if speed[f"censored_{key}"] else f"at {steps}"

    logger = cfg.logger
    effort = []
    if "effort" in speed:  # a coached run: what the coach gave, and the crossings in corrections
        given = speed["effort"]

        def in_corrections(key: int) -> str:
            at = speed[f"corrections_to_{key}"]
            return f"{key} %: not reached" if at is None else f"{key} % after {at:.0f} corrections"

        effort = [
            f"The coach gave {given['sessions']:.0f} sessions ({given['skipped']:.0f} more skipped), "
            f"{given['corrections']:.0f} corrections, {given['rows']:.0f} corrected steps into R^c and "
            f"{given['answer_s']:.1f} s of answering (a person's time at the console; a scripted or replayed "
            f"coach's own). In corrections given: {in_corrections(50)}, {in_corrections(80)}.",
            "",
        ]
    return [
        f"Learning speed (`eval_curve.csv`: the protocol with {logger.curve_trials} trials on {cfg.env.phantom} from "
        f"initial-pose seed {logger.curve_seed}, at step 0, every {logger.eval_every} env steps and at the end): "
        f"the scripted sonographer finds {speed['scripted_n_hqi_gt']:.1f} HQIs per trial; the policy reached 50 % "
        f"of that {reached(50)} and 80 % {reached(80)}; area under its curve over the run "
        f"{speed['auc']:.2f} HQIs per trial, {speed['final_n_hqi_gt']:.1f} at the end.",
        "",
        *effort,
        "![learning speed](eval_curve.png)",
        "",
    ]


def compared_run(cfg, curve: list[dict]) -> dict:
    """``logger.compare_to`` read for the report beside this run's ``curve`` (its ``eval_curve.csv`` rows): its
    label (uncoached, or coached every N env steps), its learning-speed rows and both runs' figures over the env
    steps both evaluated (each curve cut at the shorter one's last evaluation); ``{"error": ...}`` where it can no
    longer be read (moved since the run's start)."""
    run = records.run_at(cfg.logger.compare_to)
    try:
        every = records.config(run).get("coaching", {}).get("every", 0)
        other = records.eval_curve(run)
        last = min(float(curve[-1]["env_steps"]), float(other[-1]["env_steps"]))
        rows, mine = ([row for row in table if float(row["env_steps"]) <= last] for table in (other, curve))
        both = {"other": figures(rows), "this": figures(mine)}
    except (FileNotFoundError, KeyError, IndexError, ValueError) as error:
        return {"error": f"{type(error).__name__}: {error}"}
    return {"label": "uncoached" if not every else f"coached every {every} env steps", "rows": rows, **both}


def compared_lines(cfg, compared: dict) -> list[str]:
    """The report's sentence on ``logger.compare_to`` (``compared_run``), the curve ``eval_curve.png`` draws beside."""
    if "error" in compared:
        return [f"The run to compare with (`{cfg.logger.compare_to}`) could not be read: {compared['error']}.", ""]
    other, this = compared["other"], compared["this"]

    def reached(result: dict, key: int) -> str:
        steps = result[f"steps_to_{key}"]
        return f"not by {steps:.0f} (censored)" if result[f"censored_{key}"] else f"at {steps:.0f}"

    return [
        f"Beside it in the figure, {compared['label']} from the same seed (`{cfg.logger.compare_to}`), over the "
        f"{this['last_step']} env steps both evaluated: 50 % {reached(other, 50)} env steps against this run's "
        f"{reached(this, 50)}; area under the curve {other['auc']:.2f} HQIs per trial against {this['auc']:.2f}; "
        f"{other['final_n_hqi_gt']:.1f} at step {other['last_step']} against {this['final_n_hqi_gt']:.1f}.",
        "",
    ]


def evaluation_video(policy, cfg, path: Path, phantom: str = "p0", steps: int = 50) -> Path:
    """MP4 of one deterministic evaluation trial: the ultrasound image beside a render of the robot.

    The robot view needs an offscreen GL backend (OSMesa on CPU, EGL on GPU machines);
    without one it is left out with a warning and the video shows the ultrasound alone.
    """
    from rus_coach.envs import make_env

    env = make_env(
        phantom,
        batch_size=1,
        seed=cfg.eval_seed,
        state=cfg.env.state,
        reward_source=cfg.env.reward_source,
        eta=cfg.env.eta,
        terminate_quality=None,
        max_episode_steps=steps,
    )
    cell = env.physics(0)
    renderer = None
    try:
        renderer = offscreen_renderer(cell.model, 256, 320)
    except Exception as error:  # no GL context on this machine
        warnings.warn(f"no offscreen GL for the robot view ({error}); the video shows the ultrasound only")
    frames = []
    td = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for step in range(steps + 1):
            image = cv2.resize(td["image"][0, 0].numpy(), (256, 256), interpolation=cv2.INTER_LINEAR)
            panel = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
            q_pred = int(td["quality"][0, 0]) if "quality" in td.keys() else -1
            text = f"{phantom.upper()} step {step}  q_net={q_pred} q_gt={int(td['quality_gt'][0, 0])}"
            cv2.putText(panel, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 255, 255), 1, cv2.LINE_AA)
            if renderer is not None:
                renderer.update_scene(cell.data, camera="overview")
                panel = np.hstack([cv2.cvtColor(renderer.render(), cv2.COLOR_RGB2BGR), panel])
            frames.append(panel)
            if step < steps:
                td = env.step(policy(td))["next"]
    if renderer is not None:
        renderer.close()
    height, width = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (width, height))
    for frame in frames:
        writer.write(frame)
    writer.release()
    return path


UNITS = {
    "n_hqi_gt": "images",
    "n_hqi_pred": "images",
    "first_hqi_step_gt": "step",
    "first_hqi_step_pred": "step",
    "err_p": "m",
    "err_o": "rad",
    "err_f": "N",
}
"""The unit of each evaluation metric (``rus_coach.evaluate.METRICS``)."""
REFERENCE_LABELS = {
    "scripted": "scripted sonographer (knows the optimum: the ceiling)",
    "random": "random actions (the floor)",
    "expert": "approximate expert pi_hat (fitted to the coach's actions)",
}


def table_rows(evaluations: dict, references: dict | None = None) -> list[str]:
    """Markdown rows of mean +- std per metric: the trained policy on each phantom, then the reference policies."""
    lines = [
        "| policy | phantom | " + " | ".join(f"{m} ({UNITS[m]})" for m in METRICS) + " |",
        "|---|---" + "|---" * len(METRICS) + "|",
    ]
    groups = {"trained": evaluations, **{REFERENCE_LABELS.get(k, k): v for k, v in (references or {}).items()}}
    for name, results in groups.items():
        for phantom, result in results.items():
            cells = [f"{result['mean'][m]:.3g} +- {result['std'][m]:.2g}" for m in METRICS]
            lines.append(f"| {name} | {phantom} | " + " | ".join(cells) + " |")
    return lines


def write_report(
    run_dir: Path,
    cfg,
    rows: list[dict],
    evaluations: dict,
    policy,
    references: dict | None = None,
    status: dict | None = None,
) -> Path:
    """``report.md``: what the run was (steps, updates, coaching sessions), the evaluation table with the
    reference policies' rows, the learning curve, the learning-speed figures (where the run has
    ``eval_curve.csv``) and the video."""
    run_dir = Path(run_dir)
    figure = learning_curve(rows, run_dir / "learning_curve.png", f"SAC on {cfg.env.phantom}") if rows else None
    speed = learning_speed(run_dir)
    curve = records.eval_curve(run_dir) if speed else []
    compared = compared_run(cfg, curve) if speed and cfg.logger.compare_to else None
    if speed:
        title = f"SAC on {cfg.env.phantom}: learning speed"
        beside = (f"{compared['label']}, same seed", compared["rows"]) if compared and "rows" in compared else None
        speed_curve(curve, run_dir / "eval_curve.png", title, records.coaching(run_dir), beside)
    video = evaluation_video(policy, cfg, run_dir / "evaluation.mp4") if cfg.logger.video else None
    status = status or {}
    lines = [
        f"# Run report: {run_dir.name}",
        "",
        f"{status.get('env_steps', cfg.total_steps)} env steps on {cfg.env.phantom} "
        f"({cfg.collector.init_random_frames} of them random warm-up), {status.get('updates', '?')} gradient "
        f"updates, {status.get('coaching', 'coaching not recorded')}, "
        f"{status.get('coaching_sessions', 0)} coaching sessions; seed {cfg.seed}, state `{cfg.env.state}`, "
        f"reward `{cfg.env.reward_source}`.",
        "",
        "Evaluation (paper's protocol: deterministic policy, "
        f"{cfg.logger.eval_trials} trials x 50 steps, initial-pose seed {cfg.eval_seed}; HQI: ground-truth "
        "(gt) or predicted (pred) rating q >= 4; first HQI step 51 = none; errors to the phantom's optimum "
        "at the best-reward step, position in m, orientation as a rotation angle in rad, force in N):",
        "",
        *table_rows(evaluations, references),
        "",
    ]
    if figure:
        lines += ["![learning curve](learning_curve.png)", ""]
    if speed:
        lines += speed_lines(cfg, speed)
    if compared:
        lines += compared_lines(cfg, compared)
    if video:
        lines += [f"Evaluation video: [{video.name}]({video.name})", ""]
    path = run_dir / "report.md"
    path.write_text("\n".join(lines))
    return path
