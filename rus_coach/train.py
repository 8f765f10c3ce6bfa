"""SAC training on the scanning env: ``python -m rus_coach.train [coaching=RECIPE] [+schedule=...] [key=value ...]``.

Reads as the paper's Algorithm 1: ``Run.from_config`` (``rus_coach/run.py``)
makes the env, the SAC models, loss, optimisers, replay buffer, logger and the
coaching plug-in; the loop collects, stores, updates, coaches when due, logs and
checkpoints. At the end: a checkpoint, the paper's evaluation on P0 and P1
(``rus_coach.evaluate``, with the scripted sonographer and a random policy for
reference), a learning-curve PNG, an evaluation video and a markdown report in
the run directory (Hydra's ``hydra.run.dir``). A run is finished once its
``status.json`` exists; ``resume=RUN_DIR`` completes a run killed at any point
(training, a checkpoint write, its evaluation or its report) without redoing
what is done.

    python -m rus_coach.train total_steps=20000 env=p0 seed=1
    python -m rus_coach.train resume=runs/2026-12-13/17-40-00     # complete a killed run
    python -m rus_coach.train -m seed=0,1 resume=auto hydra.sweep.dir=sweep  # rerun: skips/continues each job
"""

from __future__ import annotations

import rus_coach.runtime.rendering  # noqa: F401  (must precede mujoco: picks the GL backend)

import dataclasses
import json
import logging
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import hydra
from hydra.core.hydra_config import HydraConfig
from tqdm import tqdm

# The config is checked before torch is imported: the modules that train, evaluate and checkpoint (torch,
# TorchRL, MuJoCo) are imported by the functions that use them, so a bad value is refused in about a second.
from rus_coach.analysis import records
from rus_coach.analysis.paths import portable
from rus_coach.cli import run_folder
from rus_coach.cli.ending import freeze_at_exit
from rus_coach.cli.help import CONF_DIR, config_groups, config_help, exit_with_help, groups_help
from rus_coach.cli.validation import torch_device
from rus_coach.coaching.replay_coach import check_source
from rus_coach.config import TrainConfig, register_configs, run_warnings, saved_config, train_config
from rus_coach.run_logger import log_to_file, write_config, write_json
from rus_coach.runtime.provenance import NOT_A_CHECKOUT, code_version, continued, last_entry, machine
from rus_coach.runtime.threads import follow_load, use_threads

if TYPE_CHECKING:
    from rus_coach.run import Run

register_configs()
log = logging.getLogger("rus_coach.train")  # not __name__: "__main__" under python -m
EVAL_PHANTOMS = ("p0", "p1")
"""The paper's evaluation: the training phantom and the unseen one."""


def reference_policies() -> dict:
    """Policies evaluated beside the trained one under the same protocol: the task's ceiling and its floor."""
    from rus_coach.policies import RandomPolicy, ScriptedSonographer

    return {"scripted": ScriptedSonographer, "random": lambda phantom: RandomPolicy(seed=0)}


def run_finished(run_dir: Path) -> bool:
    """Whether the run in ``run_dir`` finished (``rus_coach.storage.checkpoint.run_finished``)."""
    from rus_coach.storage import checkpoint

    return checkpoint.run_finished(run_dir)


def next_multiple(steps: int, every: int) -> int:
    """The first multiple of ``every`` after ``steps`` (when the next log row or checkpoint is due)."""
    return (steps // every + 1) * every


def open_run_folder(run_dir: Path, resuming: bool = False) -> None:
    """The run folder before any work: its log file and, when ``resuming``, the partial writes a kill left
    removed."""
    run_dir.mkdir(parents=True, exist_ok=True)
    log_to_file(run_dir)  # train.log: the run's own log lines, also when resumed from another folder
    if resuming:
        run_folder.remove_stale_writes(run_dir)


def record_config(run_dir: Path, cfg: TrainConfig, resuming: bool = False) -> None:
    """The run's resolved config with the commits it ran under, and a warning for each setting under which the
    run would do less than it seems to promise."""
    write_config(run_dir, cfg, code=run_code(run_dir, resuming))
    for message in run_warnings(cfg):
        log.warning(message)


def run_code(run_dir: Path, resuming: bool) -> dict:
    """The ``code`` block of the run's ``config.yaml`` (``rus_coach.runtime.provenance``): this checkout's commit,
    dirty flag and machine, after the commits the run was trained under before when ``resuming``; said in the log."""
    now = {**code_version(), "machine": machine()}
    if now["commit"] is None:
        (log.info if now["note"] == NOT_A_CHECKOUT else log.warning)(
            "code: %s; the run records commit null", now["note"]
        )
    elif now["dirty"]:
        log.warning(
            "code: commit %s with uncommitted changes to tracked files: the commit does not name the run's "
            "code exactly (config.yaml: code.dirty)",
            now["commit"],
        )
    else:
        log.info("code: commit %s", now["commit"])
    if not resuming:
        return now
    previous = records.code(run_dir)  # read before write_config replaces the file
    last = last_entry(previous)
    if last.get("dirty"):
        log.warning(
            "resuming a run last trained with uncommitted changes to commit %s: the code it was trained "
            "with is not known exactly",
            last["commit"],
        )
    if None not in (last.get("commit"), now["commit"]) and last["commit"] != now["commit"]:
        log.warning(
            "resuming a run last trained under commit %s under commit %s (resume_other_commit=true)",
            last["commit"],
            now["commit"],
        )
    if last.get("machine") not in (None, now["machine"]):  # valid training, but not the uninterrupted run's bits
        log.warning(
            "resuming a run last trained on %s on %s: float rounding differs from here on, so its records will "
            "not match an uninterrupted run's bit for bit",
            last["machine"],
            now["machine"],
        )
    return continued(previous, now)


def train(cfg: TrainConfig, run_dir: Path, resume_payload: dict | None = None, run: Run | None = None) -> dict:
    """Algorithm 1 (collect, store, update, coach when due, log, checkpoint), then evaluate and report.

    ``run``: an already built :class:`Run` of ``cfg`` (benchmarks that instrument it); by default it is built
    here, continued from ``resume_payload``. Either way its coaching is closed at the end (a person's console
    stops serving). Returns the summary written to ``status.json``.
    """
    open_run_folder(run_dir, resuming=resume_payload is not None)
    threads = use_threads(cfg.num_threads)  # parallel sweep jobs on a few cores must not oversubscribe them
    from rus_coach.run import Run
    from rus_coach.storage.checkpoint import CheckpointError

    # built before config.yaml is rewritten: a checkpoint whose weights do not fit stops the resume first
    try:
        run = run or Run.from_config(cfg, run_dir, resume_payload)
    except CheckpointError as error:  # weights of another network: one line, the run's files as they were
        raise SystemExit(f"cannot resume: {error}") from None
    record_config(run_dir, cfg, resuming=resume_payload is not None)
    try:
        return train_and_evaluate(run, cfg, run_dir, resume_payload, threads)
    finally:  # a person's console stops serving when the run ends, however it ends
        try:
            run.coaching.close()
        except Exception as error:  # never hides the run's own error, nor fails a finished run
            log.warning("closing the coach failed: %s", error)


def train_and_evaluate(run: Run, cfg: TrainConfig, run_dir: Path, resume_payload: dict | None, threads: int) -> dict:
    """Algorithm 1's loop, the final checkpoint and the evaluation of a built ``run``."""
    from rus_coach.run import MetricsWindow
    from rus_coach.storage.checkpoint import save_checkpoint

    log.info(
        "%s %s: %d env steps, %s, %d thread(s)",
        "resuming" if resume_payload else "training",
        portable(str(run_dir)),
        cfg.total_steps,
        coaching_summary(cfg),
        threads,
    )  # records: no absolute paths
    if run.training_done:  # killed after its last checkpoint: only the evaluation and report are missing
        return evaluate_and_report(run)
    counters, coaching, timer = run.counters, run.coaching, run.timer
    window = MetricsWindow(counters["env_steps"], max_reward=1.0 + cfg.env.eta)
    if resume_payload and "metrics_window" in resume_payload:  # the row open at the checkpoint goes on
        window = MetricsWindow.from_state(resume_payload["metrics_window"]["window"], window.max_reward)
        run.episodes.finished = list(resume_payload["metrics_window"]["finished_episodes"])
    next_log = next_multiple(counters["env_steps"], cfg.logger.log_every)
    next_checkpoint = next_multiple(counters["env_steps"], cfg.logger.checkpoint_every)
    curve_every = cfg.logger.eval_every  # learning speed: the protocol on its own seed at 0, every n steps, the end
    next_curve = next_multiple(counters["env_steps"], curve_every) if curve_every else None
    started = time.perf_counter() - counters["wall_s"]  # the wall time counts what the phases time, from here
    if curve_every and run.curve_steps() is None:
        with timer("eval_curve"):
            run.logger.log(run.curve_row(), table="eval_curve")
    collector = run.collector()
    progress = tqdm(
        total=cfg.total_steps,
        initial=counters["env_steps"],
        unit="step",
        file=sys.stderr,
        mininterval=2.0,
        desc="training",
    )

    def checkpoint(finished: bool = False) -> None:
        counters["wall_s"] = time.perf_counter() - started
        save_checkpoint(
            run_dir,
            run.state_dict(finished)
            | {"metrics_window": {"window": window.state_dict(), "finished_episodes": list(run.episodes.finished)}},
        )

    def log_row() -> MetricsWindow:
        """The window's row into metrics.csv and the log; returns the next window."""
        finished_episodes = run.episodes.pop()
        counters["episodes"] += len(finished_episodes)
        row = window.row(counters, finished_episodes)
        run.logger.log(row)
        log.info(
            "step %d: normalised reward %.4f, HQI rate %.3f, %.0f steps/s",
            counters["env_steps"],
            row["normalized_avg_reward"],
            row["hqi_rate"],
            row["fps"],
        )
        progress.set_postfix(
            fps=f"{row['fps']:.0f}", reward=f"{row['normalized_avg_reward']:.3f}", hqi=f"{row['hqi_rate']:.3f}"
        )
        return MetricsWindow(counters["env_steps"], max_reward=window.max_reward)

    for batch in timer.iterate(collector, "collect"):
        follow_load()  # the thread count follows the machine's load (a look at most every 0.1 s: threads.py)
        with timer("store"):
            window.collected(batch)
            run.store(batch)
        if run.learning:
            with timer("update"):  # SAC on batches from R (eq. 6 once coaching has started)
                for _ in range(run.updates_per(batch.numel())):
                    follow_load()
                    window.losses.append(run.update(run.sac_batch()))
            with timer("coach_update"):  # Algorithm 1's coaching gradient steps on R^c (+ the KL of eq. 7)
                for coach_batch in coaching.coaching_steps():
                    window.coach_losses.append(run.update(coach_batch))
        if coaching.due(counters["env_steps"]):
            with timer("coaching"):  # a session: correction, deformation, R^c, reward weights, expert refit
                run.logger.log(run.coaching_session(), table="coaching")
        progress.update(batch.numel())
        if counters["env_steps"] >= next_log:
            with timer("logging"):
                window = log_row()
            next_log += cfg.logger.log_every
        if next_curve is not None and counters["env_steps"] >= next_curve:
            with timer("eval_curve"):  # draws nothing from the training streams (Run.curve)
                run.logger.log(run.curve_row(), table="eval_curve")
            next_curve += curve_every
        if counters["env_steps"] >= next_checkpoint:
            with timer("checkpoint"):
                checkpoint()
            next_checkpoint += cfg.logger.checkpoint_every
    if counters["env_steps"] > window.steps:  # the steps since the last row (a run shorter than log_every too)
        with timer("logging"):
            window = log_row()
    if curve_every and run.curve_steps() < counters["env_steps"]:  # the curve ends where the run does
        with timer("eval_curve"):
            run.logger.log(run.curve_row(), table="eval_curve")
    progress.close()
    collector.shutdown()
    checkpoint(finished=True)  # after the last row: a resume from it keeps that row and logs no other
    return evaluate_and_report(run)


def coaching_summary(cfg: TrainConfig) -> str:
    """How the run is coached, in words (the log, the report and ``status.json`` name it)."""
    if cfg.coaching.every == 0:
        return "no coaching"
    return f"coaching every {cfg.coaching.every} env steps ({cfg.coaching.update.mode} updates)"


def evaluation(run_dir: Path, cfg: TrainConfig, policy, phantom: str, name: str | None = None) -> dict:
    """The protocol's result for ``policy`` on ``phantom``: read if this run already wrote it (a resumed run),
    else evaluated and written atomically (a kill leaves the file whole or absent)."""
    path = records.evaluation_path(run_dir, phantom, policy=name)
    if path.is_file():
        return json.loads(path.read_text())
    from rus_coach.evaluate import evaluate_policy

    result = evaluate_policy(policy, phantom, trials=cfg.logger.eval_trials, eval_seed=cfg.eval_seed, env=cfg.env)
    write_json(path, result)
    log.info("evaluated %s on %s: %.2f HQIs per trial", name or "the policy", phantom, result["mean"]["n_hqi_gt"])
    return result


def evaluate_and_report(run: Run) -> dict:
    """The paper's evaluation on P0 and P1 (and of the reference policies), the report and ``status.json``.

    ``status.json`` comes last: until it exists the run is not finished, and resuming it completes what is
    missing (evaluations already written are kept).
    """
    from rus_coach.analysis.learning_speed import learning_speed

    cfg, run_dir, counters = run.cfg, run.run_dir, run.counters
    evaluations = {phantom: evaluation(run_dir, cfg, run.actor, phantom) for phantom in EVAL_PHANTOMS}
    references = {
        name: {phantom: evaluation(run_dir, cfg, make(phantom), phantom, name) for phantom in EVAL_PHANTOMS}
        for name, make in reference_policies().items()
        if cfg.logger.eval_references
    }
    if run.coaching.sessions:  # pi_hat judged on its own, beside the actor it is meant to teach
        references["expert"] = {
            phantom: evaluation(run_dir, cfg, run.coaching.expert, phantom, "expert") for phantom in EVAL_PHANTOMS
        }
    status = {
        "finished": True,
        "env_steps": counters["env_steps"],
        "updates": counters["updates"],
        "train_wall_s": counters["wall_s"],
        "report": "report.md",  # relative: records hold no absolute paths
        "coaching": coaching_summary(cfg),
        "coaching_every": cfg.coaching.every,
        "coaching_sessions": run.coaching.sessions,
        "coaching_wall_s": run.coaching.wall_s,
        "coaching_effort": run.coaching.effort(),  # what the coach gave (EFFORT; empty without coaching)
        "phase_s": run.timer.totals,
        "phase_shares": run.timer.shares(),
        "learning_speed": learning_speed(run_dir),  # from eval_curve.csv (None without it)
    }
    from rus_coach.report import write_report

    report = write_report(run_dir, cfg, run.logger.rows, evaluations, run.actor, references, status)
    run.logger.finish()
    write_json(run_dir / "status.json", status)
    log.info("run finished: %s (report %s)", portable(str(run_dir)), report.name)
    return status


RESUME_FREE = ("resume", "resume_other_commit", "num_threads")
"""Fields a ``resume=auto`` rerun may change: how it starts and where it runs, not what it trains."""


def settings_changed(requested: TrainConfig, saved: TrainConfig) -> list[str]:
    """``field=saved (asked requested)`` for each dotted field a rerun asks differently from the run's own."""

    def flat(node, prefix=""):
        if isinstance(node, dict):
            return {
                key: value for name, child in node.items() for key, value in flat(child, f"{prefix}{name}.").items()
            }
        return {prefix[:-1]: node}

    asked, own = flat(dataclasses.asdict(requested)), flat(dataclasses.asdict(saved))
    return [
        f"{key}={own.get(key)!r} (asked {asked.get(key)!r})"
        for key in sorted(asked.keys() | own.keys())
        if key.split(".")[0] not in RESUME_FREE and asked.get(key) != own.get(key)
    ]


def resolve_run(raw) -> tuple[TrainConfig, Path, dict | None]:
    """Validated config, run directory and, when resuming, the checkpoint to continue from."""
    cfg = train_config(raw)
    from rus_coach.storage.checkpoint import load_checkpoint

    if cfg.resume is None:
        return cfg, Path(HydraConfig.get().runtime.output_dir), None
    if cfg.resume == "auto":
        run_dir = Path(HydraConfig.get().runtime.output_dir)
        if not (run_dir / "checkpoint.pt").is_file():
            return cfg, run_dir, None
        payload = load_checkpoint(run_dir)  # killed, or trained but not reported, or finished
    else:
        run_dir = Path(cfg.resume)
        if run_finished(run_dir):
            raise ValueError(f"run {run_dir} already finished (its status.json exists); nothing to resume")
        if not (run_dir / "checkpoint.pt").is_file() and (run_dir / records.CONFIG).is_file():
            # killed before its first checkpoint: start it again, as it was configured
            return saved_config({"config": records.config(run_dir) | {"resume": None}}), run_dir, None
        payload = load_checkpoint(run_dir)  # killed while training, or trained but not yet evaluated or reported
    saved = saved_config(payload)
    # resume=auto is a rerun of the same command: other settings would be silently ignored
    changed = settings_changed(cfg, saved) if cfg.resume == "auto" else []
    if changed:
        raise ValueError(
            f"resume=auto: {run_dir} holds a run trained with other settings: {'; '.join(changed)}. "
            "Drop those overrides to continue it, or give the new settings a run folder of their "
            "own (hydra.run.dir / hydra.sweep.dir)"
        )
    if not cfg.resume_other_commit and not run_finished(run_dir):  # a finished run is only skipped
        refuse_other_commit(run_dir, "resume=auto" if cfg.resume == "auto" else "resume")
    saved.resume_other_commit = cfg.resume_other_commit  # how this start was asked, as config.yaml records it
    if cfg.num_threads is not None:  # where it runs now, not a property of the run
        saved.num_threads = cfg.num_threads
    return saved, run_dir, payload


def refuse_other_commit(run_dir: Path, how: str) -> None:
    """Stop (``ValueError``, before anything is written) a resume of a run last trained under another commit than
    this checkout's; a run or checkout whose commit is unknown is not stopped (a dirty tree is said in the log)."""
    recorded, current = last_entry(records.code(run_dir)).get("commit"), code_version()["commit"]
    if None not in (recorded, current) and recorded != current:
        raise ValueError(
            f"{how}: {run_dir} was last trained under commit {recorded}, this checkout is at commit "
            f"{current}; continue it under this commit with resume_other_commit=true, or check out "
            f"{recorded[:12]} to continue it with the code it was trained with"
        )


@hydra.main(version_base=None, config_path="../conf", config_name="train")
def main(raw) -> None:
    """One start: every value checked before anything is written (a refused start leaves the folders as they
    were: ``rus_coach.cli.run_folder``), then the run trained, continued or skipped."""
    hydra_cfg = HydraConfig.get()
    output_dir = Path(hydra_cfg.runtime.output_dir)
    try:
        cfg, run_dir, payload = resolve_run(raw)
        torch_device("device", cfg.device)
        if cfg.coaching.coach.kind == "replay":
            check_source(cfg.coaching.coach.path, run_dir)
    except BaseException as error:  # bad values (OmegaConf wraps the ValueError): one message, nothing written
        run_folder.abandon(output_dir, hydra_cfg)
        if isinstance(error, (KeyboardInterrupt, SystemExit)):
            raise
        raise SystemExit(f"invalid training config: {error}") from None
    if run_dir.resolve() != output_dir.resolve():  # resume=RUN_DIR runs in RUN_DIR: Hydra's folder is not used
        run_folder.abandon(output_dir, hydra_cfg)
    if raw.resume == "auto" and run_finished(run_dir):
        log.info("run %s already finished; skipped", portable(str(run_dir)))
        return
    if raw.resume in (None, "auto"):  # the command that started (or continued) this folder, as Hydra writes it
        run_folder.write_hydra_record(raw, hydra_cfg, run_dir)
    train(cfg, run_dir, payload)


def help_text() -> str:
    """``python -m rus_coach.train --help``: its config groups and every field of ``TrainConfig``."""
    return config_help(
        "python -m rus_coach.train [GROUP=OPTION ...] [KEY=VALUE ...] [-m] [hydra options]",
        f"{TrainConfig.__doc__} Schema: rus_coach/config.py.",
        TrainConfig,
        groups_help(config_groups(CONF_DIR, "train.yaml", exclude=("quality",))),
        "Hydra: -m/--multirun sweeps comma-separated values (seed=0,1,2); --cfg job prints the "
        "composed config;\n--hydra-help lists Hydra's own options.",
    )


if __name__ == "__main__":
    freeze_at_exit()
    exit_with_help(help_text)  # before Hydra's own --help, which documents no field
    main()
