"""A training run on a shared machine: its wall time beside other work, over its time alone (issue 39, item 8).

    python benchmarks/contention.py                                  # about 10 min on an idle 2-core CPU
    python benchmarks/contention.py --rounds 1 --steps 512 --out /tmp/ct   # a quick look

Each measured run is ``rus_coach.train``'s loop at its defaults (the thread count its own, chosen from the
machine's load: on an idle 2-core machine a 2-thread run), ``--steps`` env steps, the first ``--warmup``
random, without the final evaluation (not timed, and minutes long), in a process of its own, so that each
starts as a user's run does. Its wall time is the training loop's (``train_wall_s``). Scenarios:

- ``alone``: nothing else running;
- ``busy_start``: beside a busy single-threaded process started ``--lead-s`` before the run's process;
- ``busy_later``: beside one started mid-run, ``--later`` of the round's alone time after the loop's first batch;
- ``twin``: two identical runs started at the same moment (the slower one's time counts);
- ``twin_later`` (not in the defaults): a second identical run started mid-run (the slower one's time counts).

Arms (``--arms``; comparisons run in the same invocation, interleaved, the first arm going first in
even rounds and last in odd ones):

- ``start_only``: the behaviour before issue 39: the count chosen at the start and kept
  (``RUS_COACH_FOLLOW_LOAD=0``);
- ``following``: the default: the count follows the load during the run (``rus_coach.runtime.threads``);
- ``passive`` (not in the defaults): ``start_only`` under ``OMP_WAIT_POLICY=PASSIVE`` (OpenMP threads sleep at once);
- ``given`` (not in the defaults): ``num_threads`` set to all cores (a count the run is given is never changed).

The workers' environment drops ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``, ``NUMBA_NUM_THREADS``,
``OMP_WAIT_POLICY``, ``GOMP_SPINCOUNT`` and ``RUS_COACH_FOLLOW_LOAD`` (each arm sets its own), so that a shell's
or the test suite's settings do not decide what is measured. A run still going at ``--cap`` times its arm's
alone time is stopped: its ratio is then a lower bound (``censored``). Every run is seeded alike
(``--seed``); its ``metrics.csv`` (without the wall-clock columns) is compared with the first run's, so the
record says whether the thread changes left the numbers as they were.

Ratios are per round (a scenario's time over the same round's alone time of the same arm, and each arm's alone
time over the first arm's); the record's figures are their medians, the rounds' lowest and highest beside.
Writes ``<out>/contention.json`` and ``<out>/contention.md``. ``--tiny`` shrinks the networks and batches
(the smoke test's setting: the figures say nothing then).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ARMS = {
    "start_only": {"env": {"RUS_COACH_FOLLOW_LOAD": "0"}, "threads": None},
    "following": {"env": {}, "threads": None},
    "passive": {"env": {"RUS_COACH_FOLLOW_LOAD": "0", "OMP_WAIT_POLICY": "PASSIVE"}, "threads": None},
    "given": {"env": {}, "threads": "cores"},
}
BASELINE, MECHANISM = "start_only", "following"
SCENARIOS = ("alone", "busy_start", "busy_later", "twin", "twin_later")
DEFAULT_SCENARIOS = ("alone", "busy_start", "busy_later", "twin")
CLEARED = (
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_NUM_THREADS",
    "OMP_WAIT_POLICY",
    "GOMP_SPINCOUNT",
    "RUS_COACH_FOLLOW_LOAD",
)
"""Environment variables the workers do not inherit (each arm sets its own)."""
TARGETS = {"contended_over_alone": ("<=", 1.5), "alone_over_baseline": ("<=", 1.05)}
"""Issue 39's targets for the ``following`` arm: each contention scenario's time over its time alone (the
median over rounds), and its time alone over ``start_only``'s."""
BUSY = "while True:\n    pass\n"
"""The busy single-threaded process."""
STARTED = "contention-worker-started"
"""The line a worker writes to its stdout at its loop's first batch."""


# ---------------------------------------------------------------- the worker: one run in its own process


def worker_config(steps: int, warmup: int, seed: int, threads: int | None, tiny: bool):
    """The measured run: ``rus_coach.train``'s defaults, ``steps`` long, no video, no W&B, one checkpoint at its end;
    ``tiny``: tests/conftest.py's tiny sizes (4 cells, batches of 8 and 16, 32-32 networks)."""
    from rus_coach.config import (
        AgentSection,
        CollectorSection,
        EnvSection,
        LoggerSection,
        ReplayBufferSection,
        TrainConfig,
        WandbSection,
    )

    sections: dict = {}
    if tiny:
        agent = AgentSection()
        sections = {
            "env": EnvSection(num_envs=4),
            "replay_buffer": ReplayBufferSection(batch_size=16),
            "agent": AgentSection(
                actor={**agent.actor, "hidden_sizes": [32, 32]}, critic={**agent.critic, "hidden_sizes": [32, 32]}
            ),
        }
    return TrainConfig(
        total_steps=steps,
        seed=seed,
        num_threads=threads,
        collector=CollectorSection(init_random_frames=warmup, frames_per_batch=8 if tiny else 16),
        logger=LoggerSection(
            video=False,
            eval_trials=1,
            eval_references=False,
            log_every=min(500, steps),
            checkpoint_every=10 * steps,
            wandb=WandbSection(mode="disabled"),
        ),
        **sections,
    )


def metrics_digest(path: Path) -> str:
    """sha256 of ``metrics.csv`` without its wall-clock columns: the same for the same numbers."""
    import csv

    from rus_coach.run_logger import WALL_CLOCK_COLUMNS

    with open(path, newline="") as f:
        rows = [
            {key: value for key, value in row.items() if key not in WALL_CLOCK_COLUMNS} for row in csv.DictReader(f)
        ]
    return hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()


def worker(args: argparse.Namespace) -> None:
    """One training run; its figures into ``args.worker`` (JSON)."""
    import rus_coach.runtime.rendering  # noqa: F401  (must precede mujoco: picks the GL backend)

    import torch

    import rus_coach.train as train_module
    from rus_coach.run import Run
    from rus_coach.runtime import threads

    threads_given = None if args.worker_threads is None else int(args.worker_threads)
    cfg = worker_config(args.steps, args.warmup, args.seed, threads_given, args.tiny)
    seen: dict = {}
    limit_s = None if args.worker_limit_s is None else float(args.worker_limit_s)
    store = Run.store  # train.py's loop follows the load itself (threads.follow_load, per batch and update)

    def store_and_watch(self, batch):
        if not seen:  # the loop's first batch: the parent may start what comes mid-run
            seen["threads"], seen["start"] = torch.get_num_threads(), time.perf_counter()
            sys.stdout.write(STARTED + "\n")
            sys.stdout.flush()
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)  # nothing else goes to the parent's pipe, which it stops reading
            os.close(devnull)
        elif limit_s is not None and time.perf_counter() - seen["start"] > limit_s:  # --cap: a lower bound
            stopped = {"wall_s": time.perf_counter() - seen["start"], "threads_at_start": seen["threads"]}
            Path(args.worker).write_text(json.dumps(stopped | {"stopped": True}))
            os._exit(0)
        return store(self, batch)

    Run.store = store_and_watch

    def no_evaluation(run) -> dict:  # the evaluation is not timed, and takes minutes
        return {"train_wall_s": run.counters["wall_s"], "phase_s": run.timer.totals, "updates": run.counters["updates"]}

    train_module.evaluate_and_report = no_evaluation
    run_dir = Path(args.worker).with_suffix("")  # in the parent's temporary folder, which it removes
    status = train_module.train(cfg, run_dir)
    digest = metrics_digest(run_dir / "metrics.csv")
    follower = threads.load_follower()
    result = {
        "wall_s": status["train_wall_s"],
        "phase_s": status["phase_s"],
        "updates": status["updates"],
        "threads_at_start": seen.get("threads"),
        "threads_at_end": torch.get_num_threads(),
        "following": follower is not None,
        "switches": follower.switches if follower else 0,
        "changes": [[round(t, 2), n] for t, n in follower.changes] if follower else [],
        "metrics_sha256": digest,
        "env": {key: os.environ[key] for key in CLEARED if key in os.environ},
        "stopped": False,
    }
    Path(args.worker).write_text(json.dumps(result, indent=2))


# ---------------------------------------------------------------- the parent: scenarios, arms, rounds


class Launcher:
    """Starts workers and busy processes with the benchmark's settings."""

    def __init__(self, args: argparse.Namespace, workdir: Path) -> None:
        self.args, self.workdir, self.count = args, workdir, 0

    def environment(self, arm: str) -> dict:
        env = {key: value for key, value in os.environ.items() if key not in CLEARED}
        env.update(ARMS[arm]["env"])
        root = str(Path(__file__).resolve().parents[1])
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [root, env.get("PYTHONPATH")]))
        return env

    def worker(
        self, arm: str, limit_s: float | None = None, steps: int | None = None
    ) -> tuple[subprocess.Popen, Path, Path]:
        self.count += 1
        result, log = self.workdir / f"run{self.count}.json", self.workdir / f"run{self.count}.log"
        args = self.args
        command = [
            sys.executable,
            str(Path(__file__).resolve()),
            "--worker",
            str(result),
            "--steps",
            str(steps or args.steps),
            "--warmup",
            str(args.warmup),
            "--seed",
            str(args.seed),
        ]
        if ARMS[arm]["threads"] == "cores":
            from rus_coach.runtime.threads import machine_cores

            command += ["--worker-threads", str(machine_cores())]
        if limit_s is not None:
            command += ["--worker-limit-s", f"{limit_s:.3f}"]
        if args.tiny:
            command.append("--tiny")
        with open(log, "w") as stderr:
            process = subprocess.Popen(
                command, stdout=subprocess.PIPE, stderr=stderr, env=self.environment(arm), text=True
            )
        return process, result, log

    @staticmethod
    def busy() -> subprocess.Popen:
        return subprocess.Popen([sys.executable, "-c", BUSY])


def wait_started(process: subprocess.Popen, log: Path) -> None:
    """Block until the worker's loop has its first batch."""
    line = process.stdout.readline()
    if line.strip() != STARTED:
        process.wait()
        tail = "".join(log.read_text().splitlines(keepends=True)[-20:])
        raise SystemExit(f"a training worker failed before its first batch (exit {process.returncode}):\n{tail}")


def finish_workers(workers: list, limit_s: float | None) -> list[dict]:
    """Wait for ``workers`` ((process, result, log) each) and read their results; a worker still running well past
    ``limit_s`` (where it stops itself, ``--cap``) is a fault."""
    results = []
    for process, result, log in workers:
        try:
            process.wait(timeout=None if limit_s is None else 2 * limit_s + 120)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        if process.stdout is not None:
            process.stdout.close()
        if process.returncode != 0 or not result.is_file():
            tail = "".join(log.read_text().splitlines(keepends=True)[-20:])
            raise SystemExit(f"a training worker failed (exit {process.returncode}):\n{tail}")
        results.append(json.loads(result.read_text()))
    return results


def stop(process: subprocess.Popen | None) -> None:
    if process is not None and process.poll() is None:
        process.kill()
        process.wait()


def run_scenario(launcher: Launcher, scenario: str, arm: str, alone_s: float | None) -> dict:
    """One scenario under one arm: its runs' results, ``wall_s`` the slower run's time (``stopped``: at ``--cap``
    times ``alone_s``, a lower bound)."""
    args = launcher.args
    limit = None if alone_s is None else args.cap * alone_s
    busy = None
    try:
        if scenario == "busy_start":
            busy = launcher.busy()
            time.sleep(args.lead_s)
        workers = [launcher.worker(arm, limit) for _ in range(2 if scenario == "twin" else 1)]
        for process, _, log in workers:
            wait_started(process, log)
        if scenario in ("busy_later", "twin_later"):
            time.sleep(args.later * alone_s)
            if scenario == "busy_later":
                busy = launcher.busy()
            else:
                workers.append(launcher.worker(arm, limit))
                wait_started(workers[-1][0], workers[-1][2])
        runs = finish_workers(workers, limit)
    finally:
        stop(busy)
    return {
        "wall_s": max(run["wall_s"] for run in runs),
        "censored": any(run["stopped"] for run in runs),
        "runs": runs,
    }


def median_cell(values: list[float], censored: list[bool]) -> dict:
    """The median of per-round ``values``, its rounds' lowest and highest, and whether it is a lower bound (a
    censored round at or below the median)."""
    median = statistics.median(values)
    return {
        "median": median,
        "min": min(values),
        "max": max(values),
        "rounds": values,
        "lower_bound": any(c and v <= median for v, c in zip(values, censored)),
    }


def summarise(records: list[dict], arms: list[str], scenarios: list[str]) -> dict:
    """Per arm and contention scenario, the median over rounds of its time over the same round's alone time; per
    arm, its alone time over the first arm's; the targets, judged on ``following`` where it was measured."""
    ratios: dict = {arm: {} for arm in arms}
    for arm in arms:
        for scenario in scenarios:
            if scenario == "alone":
                continue
            values = [r[arm][scenario]["wall_s"] / r[arm]["alone"]["wall_s"] for r in records]
            ratios[arm][scenario] = median_cell(values, [r[arm][scenario]["censored"] for r in records])
    first = arms[0]
    alone = {
        arm: median_cell([r[arm]["alone"]["wall_s"] / r[first]["alone"]["wall_s"] for r in records], [False])
        for arm in arms
    }
    summary = {"contended_over_alone": ratios, "alone_over_first_arm": alone, "first_arm": first}
    targets = {}
    if MECHANISM in arms and len(ratios[MECHANISM]):
        worst = max(ratios[MECHANISM].values(), key=lambda cell: cell["median"])
        targets["contended_over_alone"] = {
            "value": worst["median"],
            "scenario": next(s for s, cell in ratios[MECHANISM].items() if cell is worst),
            "met": judge(worst["median"], TARGETS["contended_over_alone"]) and not worst["lower_bound"],
        }
    if MECHANISM in arms and first == BASELINE:
        value = alone[MECHANISM]["median"]
        targets["alone_over_baseline"] = {"value": value, "met": judge(value, TARGETS["alone_over_baseline"])}
    summary["targets"] = targets
    digests = {
        run.get("metrics_sha256")
        for r in records
        for arm in arms
        for scenario in scenarios
        for run in r[arm][scenario]["runs"]
        if not run["stopped"]
    }
    summary["same_metrics"] = len(digests) == 1
    return summary


def judge(value: float, target: tuple[str, float]) -> bool:
    op, bound = target
    return value <= bound if op == "<=" else value >= bound


def markdown(result: dict, command: str) -> str:
    from timing import record_heading

    s, arms, scenarios = result["summary"], result["arms"], result["scenarios"]
    contended = [scenario for scenario in scenarios if scenario != "alone"]
    lines = [
        *record_heading("A training run on a shared machine", command, result),
        f"Measured {result['date']} (UTC): {result['rounds']} rounds; each run {result['steps']} env steps, the "
        f"first {result['warmup']} random, its own process, the training loop's wall time"
        + (" (tiny networks and batches: `--tiny`)" if result["tiny"] else "")
        + ". Ratios are medians of per-round ratios, the rounds' lowest and highest beside.",
        "",
        "## Targets (the `following` arm)",
        "",
    ]
    targets = s["targets"]
    if not targets:
        lines.append("Not judged: the `following` arm (and `start_only` first, for the cost alone) not measured.")
    for key, target in targets.items():
        op, bound = TARGETS[key]
        where = f" (the worst scenario: `{target['scenario']}`)" if "scenario" in target else ""
        lines.append(
            f"- `{key}`: {target['value']:.3f}{where}, target {op} {bound}: {'met' if target['met'] else 'MISSED'}"
        )
    lines += [
        f"- Same numbers in every run (`metrics.csv` without its wall-clock columns, same seed): "
        f"{'yes' if s['same_metrics'] else 'NO'}",
        "",
        "## Time beside other work over the time alone",
        "",
        "| arm | alone (s) | alone / " + s["first_arm"] + " | " + " | ".join(contended) + " |",
        "|---|---|---|" + "---|" * len(contended),
    ]
    for arm in arms:
        alone_s = statistics.median(r[arm]["alone"]["wall_s"] for r in result["records"])
        cells = []
        for scenario in contended:
            cell = s["contended_over_alone"][arm][scenario]
            bound = ">= " if cell["lower_bound"] else ""
            cells.append(f"{bound}{cell['median']:.2f} ({cell['min']:.2f}-{cell['max']:.2f})")
        a = s["alone_over_first_arm"][arm]
        lines.append(
            f"| `{arm}` | {alone_s:.1f} | {a['median']:.3f} ({a['min']:.3f}-{a['max']:.3f}) | "
            + " | ".join(cells)
            + " |"
        )
    lines += [
        "",
        "## Threads (each run: at its first batch -> at its end, the follower's changes)",
        "",
        "| round | arm | scenario | threads | changes |",
        "|---|---|---|---|---|",
    ]
    for index, record in enumerate(result["records"]):
        for arm in arms:
            for scenario in scenarios:
                for run in record[arm][scenario]["runs"]:
                    if run["stopped"]:
                        lines.append(f"| {index} | `{arm}` | {scenario} | stopped at --cap | - |")
                        continue
                    changes = ", ".join(f"{n} at {t:g} s" for t, n in run["changes"]) or "-"
                    lines.append(
                        f"| {index} | `{arm}` | {scenario} | {run['threads_at_start']} -> {run['threads_at_end']} "
                        f"| {changes} |"
                    )
    lines += [
        "",
        f"Scenarios: `busy_start`: a busy single-threaded process started {result['lead_s']:g} s before the run's "
        f"process; `busy_later`: one started {result['later']:g} of the round's alone time after the loop's first "
        "batch; `twin`: two identical runs started together (the slower one counts); `twin_later`: a second run "
        f"started mid-run. A run still going at {result['cap']:g} times its alone time is stopped (`>=`).",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description="A training run's time beside other work over its time alone")
    parser.add_argument("--steps", type=int, default=640, help="env steps per run (a multiple of 16)")
    parser.add_argument("--warmup", type=int, default=256, help="random warm-up steps (>= 256, the batch size)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of every arm and scenario")
    parser.add_argument("--arms", default=f"{BASELINE},{MECHANISM}", help=f"comma-separated, of {', '.join(ARMS)}")
    parser.add_argument(
        "--scenarios", default=",".join(DEFAULT_SCENARIOS), help=f"comma-separated, of {', '.join(SCENARIOS)}"
    )
    parser.add_argument("--lead-s", type=float, default=2.0, help="busy_start: seconds the busy process runs first")
    parser.add_argument("--later", type=float, default=0.3, help="busy_later/twin_later: start, in alone times")
    parser.add_argument("--cap", type=float, default=3.0, help="stop a run still going at this many alone times")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tiny", action="store_true", help="tiny networks and batches (a smoke test)")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"), help="folder for the JSON and md")
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--worker-threads", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--worker-limit-s", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        return worker(args)
    arms = [arm.strip() for arm in args.arms.split(",") if arm.strip()]
    scenarios = [scenario.strip() for scenario in args.scenarios.split(",") if scenario.strip()]
    minimum_warmup = 16 if args.tiny else 256
    if args.warmup < minimum_warmup or args.steps <= args.warmup or args.steps % 16 or args.warmup % 16:
        parser.error(
            f"need --warmup >= {minimum_warmup} (the batch size), --steps > --warmup, both multiples of 16; "
            f"got --steps {args.steps} --warmup {args.warmup}"
        )
    if not arms or any(arm not in ARMS for arm in arms) or len(set(arms)) < len(arms):
        parser.error(f"--arms: distinct names of {', '.join(ARMS)}, got {args.arms!r}")
    if "alone" not in scenarios or any(s not in SCENARIOS for s in scenarios) or len(set(scenarios)) < len(scenarios):
        parser.error(f"--scenarios: distinct names of {', '.join(SCENARIOS)}, alone among them; got {args.scenarios!r}")
    if args.rounds < 1 or args.cap <= 1 or args.lead_s < 0 or not 0 < args.later < 1:
        parser.error("need --rounds >= 1, --cap > 1, --lead-s >= 0 and 0 < --later < 1")
    scenarios = ["alone", *(s for s in scenarios if s != "alone")]  # the alone time comes first in each round

    from rus_coach.analysis.paths import portable
    from rus_coach.runtime.provenance import code_version
    from rus_coach.runtime.threads import machine_cores, machine_load
    from timing import machine

    load = machine_load()
    if load >= 0.5:
        print(
            f"warning: other processes are using this machine's cores (load {load:.1f}): every scenario's "
            "figures would be theirs as much as the benchmark's",
            file=sys.stderr,
        )
    started = time.monotonic()
    records = []
    with tempfile.TemporaryDirectory() as workdir:
        launcher = Launcher(args, Path(workdir))
        if not args.tiny:  # an untimed first run: numba's compile cache and the file cache as every run finds them
            finish_workers([launcher.worker(arms[0], steps=args.warmup + 16)], None)
        for round_ in range(args.rounds):
            order = arms if round_ % 2 == 0 else arms[::-1]
            record: dict = {arm: {} for arm in arms}
            for scenario in scenarios:
                for arm in order:
                    alone_s = None if scenario == "alone" else record[arm]["alone"]["wall_s"]
                    record[arm][scenario] = run_scenario(launcher, scenario, arm, alone_s)
                    print(
                        f"round {round_} {arm} {scenario}: {record[arm][scenario]['wall_s']:.1f} s"
                        + (" (stopped)" if record[arm][scenario]["censored"] else ""),
                        file=sys.stderr,
                        flush=True,
                    )
            records.append(record)
    code = code_version()
    result = {
        "summary": summarise(records, arms, scenarios),
        "targets": {key: {"op": op, "bound": bound} for key, (op, bound) in TARGETS.items()},
        "arms": arms,
        "arm_settings": {arm: ARMS[arm] for arm in arms},
        "scenarios": scenarios,
        "rounds": args.rounds,
        "steps": args.steps,
        "warmup": args.warmup,
        "seed": args.seed,
        "tiny": args.tiny,
        "lead_s": args.lead_s,
        "later": args.later,
        "cap": args.cap,
        "cores": machine_cores(),
        "load_at_start": load,
        "benchmark_s": time.monotonic() - started,
        "records": records,
        "machine": machine(),
        "commit": code["commit"],
        "dirty": code["dirty"],
    }
    command = "python benchmarks/contention.py " + " ".join(portable(argument) for argument in sys.argv[1:])
    from timing import finish

    finish(result, args.out, "contention.json")
    (Path(args.out) / "contention.md").write_text(markdown(result, command.strip()))
    print((Path(args.out) / "contention.md").read_text())


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
