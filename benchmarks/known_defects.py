"""Issue 39's defects, met as a user meets them, on any checkout of rus_coach.

    python benchmarks/known_defects.py                      # this checkout: every defect should be gone
    python benchmarks/known_defects.py --tree /tmp/before   # another checkout (git worktree add /tmp/before 88672cb)
    python benchmarks/known_defects.py --only 7a 7b         # some of them

Each check drives a checkout's command line in subprocesses, with that checkout first on ``PYTHONPATH``, so
it runs that checkout's code whatever is installed; it uses only keys and commands that 88672cb and main both
have. It says whether the defect shows, with the evidence. The test of this repository that guards each
defect is named beside it (``TESTS``): those tests use today's modules and cannot import 88672cb's, so this is
how each defect is shown to fail there. Item 8 (the thread count on a shared machine) is measured by
``benchmarks/contention.py``, whose ``start_only`` arm is 88672cb's rule: it is not repeated here.

Writes ``benchmarks/results/known_defects/<commit>.json`` (``--out``) and rebuilds the folder's README.md from
every JSON there. One thread per process.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from rus_coach.run_logger import clock_reading
from rus_coach.runtime.provenance import code_version

ROOT = Path(__file__).resolve().parents[1]
KILLER = ROOT / "tests" / "kill_points.py"
KILLED = 86  # tests/kill_points.py's exit status
TINY = [
    "total_steps=96",
    "collector.init_random_frames=32",
    "collector.frames_per_batch=8",
    "env.num_envs=4",
    "replay_buffer.batch_size=16",
    "logger.log_every=16",
    "logger.checkpoint_every=32",
    "logger.eval_trials=2",
    "logger.eval_references=false",
    "logger.wandb.mode=disabled",
    "logger.video=false",
]
"""A tiny run in keys both checkouts have: 96 env steps on 4 cells, checkpoints at 32, 64 and 96."""
COACHED = [
    "+schedule=every_10k",
    "coaching.every=48",
    "coaching.expert.fit_steps=10",
    "coaching.coach.max_corrections=3",
]
"""Sessions at 48 and 96 env steps, short expert fits."""
TESTS = {
    "1": [
        "tests/test_exact_resume.py::test_a_coached_run_killed_at_every_point_resumes_to_the_uninterrupted_runs_records"
    ],
    "2": [
        "tests/test_exact_resume.py::test_a_coached_run_killed_at_every_point_resumes_to_the_uninterrupted_runs_records",
        "tests/test_replay_coach.py",
    ],
    "3": ["tests/test_evaluate_never_overwrites.py"],
    "4": [
        "tests/test_refused_before_work.py::test_a_seed_outside_0_to_2_32_is_refused_naming_the_key",
        "tests/test_refused_before_work.py::test_a_device_this_torch_lacks_is_refused_naming_the_devices_it_has",
        "tests/test_refused_before_work.py::test_a_replay_under_another_schedule_or_seed_is_refused_before_any_work",
        "tests/test_refused_before_work.py::test_a_refused_start_says_one_line_and_leaves_no_folder_behind",
    ],
    "5": [
        "tests/test_refused_before_work.py::test_an_unknown_plus_key_of_a_structured_section_is_refused_naming_its_keys",
        "tests/test_refused_before_work.py::test_a_refused_resume_auto_changes_nothing_in_the_run_folder",
        "tests/test_refused_before_work.py::test_resume_dir_makes_no_stray_folder_and_leaves_no_partial_checkpoint",
        "tests/test_refused_before_work.py::test_a_refused_start_says_one_line_and_leaves_no_folder_behind",
    ],
    "6": [
        "tests/test_loading_errors.py::test_file_holding_python_objects_is_refused_without_running_them",
        "tests/test_loading_errors.py::test_evaluate_on_weights_of_another_shape_names_the_tensor_in_one_line",
    ],
    "7a": ["tests/test_refused_before_work.py::test_help_to_a_reader_that_has_gone_ends_quietly"],
    "7b": ["tests/test_refused_before_work.py::test_the_readme_gym_lines_say_the_observation_they_make"],
    "7c": [
        "tests/test_refused_before_work.py::test_a_utd_ratio_that_rounds_to_no_update_is_refused_naming_the_smallest"
    ],
    "7d": [
        "tests/test_refused_before_work.py::"
        "test_coaching_update_steps_0_is_said_before_work_where_it_leaves_the_coach_data_unused"
    ],
}
"""Defect -> the tests of this repository that guard it."""


@dataclass
class Finding:
    shows: bool
    evidence: str


class Checkout:
    """A checkout's command line: ``python -m MODULE`` with the checkout first on PYTHONPATH, one thread."""

    def __init__(self, root: Path, scratch: Path) -> None:
        self.root, self.scratch = root, scratch
        self.env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        self.env.update(PYTHONPATH=str(root), OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1", MKL_NUM_THREADS="1")
        self._runs: dict[str, Path] = {}

    def run(self, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
        """``python args`` in this checkout's environment, from ``cwd`` (default: an empty folder, so that what a
        command leaves in its cwd shows)."""
        cwd = cwd or self.folder("cwd")
        return subprocess.run(
            [sys.executable, *args], cwd=cwd, env=self.env, capture_output=True, text=True, timeout=900
        )

    def cli(self, module: str, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
        return self.run("-m", module, *args, cwd=cwd)

    def train(self, run: Path, *overrides: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
        return self.cli("rus_coach.train", *TINY, *overrides, f"hydra.run.dir={run}", cwd=cwd)

    def resume(self, run: Path) -> subprocess.CompletedProcess:
        return self.cli("rus_coach.train", f"resume={run}", f"hydra.run.dir={self.folder('call')}")

    def killed(self, spec: str, run: Path, *overrides: str) -> subprocess.CompletedProcess:
        """A tiny run killed at ``spec`` (tests/kill_points.py) as a power cut would end it."""
        result = self.run(str(KILLER), spec, *TINY, *overrides, f"hydra.run.dir={run}")
        if result.returncode != KILLED:
            raise RuntimeError(f"the run was not killed at {spec}: {result.stderr[-2000:]}")
        return result

    def folder(self, name: str) -> Path:
        return Path(tempfile.mkdtemp(prefix=f"{name}-", dir=self.scratch))

    def finished(self, name: str, *overrides: str) -> Path:
        """A finished tiny run (trained once per checkout and name; callers copy it before changing it)."""
        if name not in self._runs:
            run = self.folder(name) / "run"
            result = self.train(run, *overrides)
            if result.returncode != 0:
                raise RuntimeError(f"the tiny run {name} failed: {result.stderr[-2000:]}")
            self._runs[name] = run
        return self._runs[name]

    def copy(self, run: Path) -> Path:
        return Path(shutil.copytree(run, self.folder("copy") / "run"))


UNCOACHED = ("seed=3",)
COACHED_RUN = (*COACHED, "seed=5")


def _table(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if not clock_reading(k)} for row in csv.DictReader(f)]


def _lines(path: Path) -> list[dict]:
    text = path.read_text() if path.is_file() else ""
    return [{k: v for k, v in json.loads(line).items() if not clock_reading(k)} for line in text.splitlines()]


def _differing_cells(a: list[dict], b: list[dict]) -> list[tuple[str, str]]:
    """(env_steps, column) of each cell that differs, a missing or extra row counting as one cell."""
    cells = [(row.get("env_steps", str(i)), "row") for i, row in enumerate(a[len(b) :] or b[len(a) :])]
    for x, y in zip(a, b):
        cells += [(x.get("env_steps", "?"), k) for k in x.keys() | y.keys() if x.get(k) != y.get(k)]
    return cells


def _hashes(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _last_line(result: subprocess.CompletedProcess) -> str:
    """The error a command ended with: its last line naming an error (else its last line), without progress bars
    or Hydra's hint."""
    lines = [
        line.strip()
        for line in (result.stderr + result.stdout).replace("\r", "\n").splitlines()
        if line.strip() and not line.startswith(("training:", "Set the environment variable HYDRA_FULL_ERROR"))
    ]
    errors = [line for line in lines if "Error" in line or "error" in line]
    return (errors or lines or [""])[-1][:200]


def _refusal(result: subprocess.CompletedProcess, run: Path, named: str) -> str | None:
    """What is wrong with how a start that must be refused ended (None: refused before any work, in one line
    that names ``named``)."""
    problems = ["ran"] if result.returncode == 0 else []
    problems += ["after training"] if (run / "metrics.csv").is_file() else []
    problems += ["with a traceback"] if "Traceback" in result.stderr else []
    problems += [] if problems or named in _last_line(result) else [f"without naming {named}"]
    return f"{', '.join(problems)} ({_last_line(result)})" if problems else None


def check_1(c: Checkout) -> Finding:
    """A resumed run is not the run it replaces (killed before its checkpoint at 64, resumed from 32).

    Two uninterrupted runs of the seed are compared first: a checkout whose runs differ anyway is not judged."""
    whole = c.finished("uncoached", *UNCOACHED)
    again = c.finished("uncoached-again", *UNCOACHED)
    if cells := _differing_cells(_table(whole / "metrics.csv"), _table(again / "metrics.csv")):
        raise RuntimeError(f"two uninterrupted runs of one seed differ in {len(cells)} cells: nothing to compare with")
    run = c.folder("killed") / "run"
    c.killed("torch:save@2", run, *UNCOACHED)
    result = c.resume(run)
    if result.returncode != 0:
        return Finding(True, f"the resume failed: {_last_line(result)}")
    cells = _differing_cells(_table(whole / "metrics.csv"), _table(run / "metrics.csv"))
    evals = [p for p in ("eval_p0.json", "eval_p1.json") if _eval(whole / p) != _eval(run / p)]
    first = f", the first at env step {cells[0][0]} ({cells[0][1]})" if cells else ""
    return Finding(
        bool(cells or evals), f"{len(cells)} cells of metrics.csv differ{first}; evaluations differing: {evals}"
    )


def _eval(path: Path):
    def strip(value):
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items() if not clock_reading(k)}
        return [strip(v) for v in value] if isinstance(value, list) else value

    return strip(json.loads(path.read_text())) if path.is_file() else None


def check_2(c: Checkout) -> Finding:
    """A resumed coached run duplicates its corrections, and its corrections.jsonl does not replay."""
    whole = c.finished("coached", *COACHED_RUN)
    run = c.folder("killed") / "run"
    c.killed("torch:save@2", run, *COACHED_RUN)  # the session at 48 written, the checkpoint at 64 not
    result = c.resume(run)
    if result.returncode != 0:
        return Finding(True, f"the resume failed: {_last_line(result)}")
    want, got = _lines(whole / "corrections.jsonl"), _lines(run / "corrections.jsonl")
    replay = c.train(
        c.folder("replay") / "run", *COACHED_RUN, "coach=replay", f"coaching.coach.path={run}/corrections.jsonl"
    )
    replayed = "replays" if replay.returncode == 0 else f"does not replay: {_last_line(replay)}"
    same = "the same" if got == want else "not the same"
    evidence = f"corrections.jsonl has {len(got)} lines against {len(want)}, {same}; it {replayed}"
    return Finding(got != want or replay.returncode != 0, evidence)


def check_3(c: Checkout) -> Finding:
    """``evaluate checkpoint=RUN/checkpoint.pt env=p1`` overwrites the run's own eval_p1.json."""
    run = c.copy(c.finished("uncoached", *UNCOACHED))
    before = _hashes(run)
    result = c.cli("rus_coach.evaluate", f"checkpoint={run}/checkpoint.pt", "env=p1")
    after = _hashes(run)
    changed = sorted(name for name in before if before[name] != after.get(name))
    return Finding(bool(changed), f"exit {result.returncode}; the run's files changed: {changed}")


def check_4(c: Checkout) -> Finding:
    """Values refused only after work, or with tracebacks."""
    coached = c.finished("coached", *COACHED_RUN)
    replay = ["coach=replay", f"coaching.coach.path={coached}/corrections.jsonl"]
    cases = {  # name -> (overrides, what the refusal must name)
        "seed=-3": (["seed=-3"], "seed=-3"),
        "eval_seed=-1": ([*UNCOACHED, "eval_seed=-1"], "eval_seed=-1"),
        "device=cuda": ([*UNCOACHED, "device=cuda"], "device"),
        "device=foo": ([*UNCOACHED, "device=foo"], "device"),
        "replay under another schedule": ([*COACHED_RUN, *replay, "coaching.every=32"], "coaching.every=32"),
        "replay under another seed": ([*COACHED, "seed=6", *replay], "seed"),
    }
    wrong = {}
    for name, (overrides, named) in cases.items():
        run = c.folder("refused") / "run"
        if problem := _refusal(c.train(run, *overrides), run, named):
            wrong[name] = problem
    return Finding(
        bool(wrong), "; ".join(f"{k}: {v}" for k, v in wrong.items()) or "each refused in one line, before work"
    )


def check_5(c: Checkout) -> Finding:
    """Silently ignored or rewritten: a `+` typo, a refused resume, resume=DIR's folder, a partial checkpoint.

    The five cases: `+agent.hiddn_sizes=[3]`, a refused resume=auto seed=5 rewriting the run's files, the stray
    runs/<now>/ of resume=DIR, a refused start's folder, checkpoint.pt.tmp left in a finished folder."""
    wrong = []
    run = c.folder("typo") / "run"
    if c.train(run, *UNCOACHED, "+agent.hiddn_sizes=[3]").returncode == 0:
        wrong.append("+agent.hiddn_sizes=[3] ran with the key ignored")
    run = c.copy(c.finished("uncoached", *UNCOACHED))
    before = _hashes(run)
    result = c.train(run, "seed=5", "resume=auto")
    changed = sorted(name for name, digest in _hashes(run).items() if before.get(name) != digest)
    if changed:
        wrong.append(f"a refused resume=auto seed=5 (exit {result.returncode}) changed {changed}")
    run = c.copy(c.finished("uncoached", *UNCOACHED))  # killed with its final checkpoint being written
    for name in ("status.json", "report.md"):
        (run / name).unlink(missing_ok=True)
    (run / "checkpoint.pt.tmp").write_bytes((run / "checkpoint.pt").read_bytes()[:1000])
    cwd = c.folder("cwd")
    result = c.cli("rus_coach.train", f"resume={run}", cwd=cwd)
    if stray := sorted(str(p.relative_to(cwd)) for p in cwd.rglob("*")):
        wrong.append(f"resume=DIR left {stray[:3]} in its cwd")
    if list(run.glob("*.tmp")):
        wrong.append(f"checkpoint.pt.tmp left in the finished folder (exit {result.returncode})")
    run = c.folder("refused") / "run"
    c.train(run, "seed=-3")
    if run.exists():
        wrong.append(f"a refused start left {sorted(p.name for p in run.iterdir())}")
    return Finding(bool(wrong), "; ".join(wrong) or "nothing ignored or rewritten")


def _first_matrix(state, replace):
    """``state`` with its first 2-D float tensor replaced by ``replace(tensor)`` (found depth first)."""
    import torch

    done = False

    def walk(value):
        nonlocal done
        if isinstance(value, dict):
            return {k: walk(v) for k, v in value.items()}
        if isinstance(value, torch.Tensor) and not done and value.ndim == 2 and value.is_floating_point():
            done = True
            return replace(value)
        return value

    return walk(state)


def check_6(c: Checkout) -> Finding:
    """Loading errors: a checkpoint holding a Python function, weights of another shape."""
    import torch

    wrong = []
    bad = c.folder("bad") / "checkpoint.pt"
    torch.save({"config": {}, "actor": {"hook": os.system}, "loss": {}}, bad)  # a function of a module torch blocks
    result = c.cli("rus_coach.evaluate", f"checkpoint={bad}", "env=p0", "trials=1")
    if result.returncode == 0 or "Traceback" in result.stderr or "holds the Python object" not in _last_line(result):
        wrong.append(f"a function in the checkpoint: {_last_line(result)}")
    run = c.copy(c.finished("uncoached", *UNCOACHED))
    state = torch.load(run / "checkpoint.pt", weights_only=True)
    torch.save(_first_matrix(state, lambda t: torch.zeros(t.shape[0] + 1, t.shape[1])), run / "checkpoint.pt")
    result = c.cli("rus_coach.evaluate", f"checkpoint={run}/checkpoint.pt", "env=p0", "trials=1", f"out={run}/e.json")
    if result.returncode == 0 or "Traceback" in result.stderr or "has shape" not in _last_line(result):
        said = "a traceback" if "Traceback" in result.stderr else _last_line(result) or "loaded"
        wrong.append(f"weights of another shape: {said}")
    return Finding(bool(wrong), "; ".join(wrong) or "each refused in one line naming the wrong part")


def check_7a(c: Checkout) -> Finding:
    """``python -m rus_coach.train --help``, its reader gone at once (as ``| head -1``), five tries."""
    failed = 0
    for _ in range(5):
        process = subprocess.Popen(
            [sys.executable, "-m", "rus_coach.train", "--help"],
            cwd=c.folder("cwd"),
            env=c.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        process.stdout.close()
        stderr = process.stderr.read().decode()
        failed += process.wait(timeout=300) != 0 or "BrokenPipeError" in stderr
    return Finding(failed > 0, f"{failed} of 5 tries failed")


def check_7b(c: Checkout) -> Finding:
    """The README's comment on ``gym.make("RUSCoach-P0-v0")`` against the observation the env makes."""
    lines = [line for line in (c.root / "README.md").read_text().splitlines() if 'gym.make("RUSCoach-P0-v0")' in line]
    comment = lines[0].partition("#")[2].strip() if lines else ""
    probe = (
        "import importlib, gymnasium as gym\n"
        "for name in ('rus_coach.envs', 'rus_coach.scanning'):\n"
        "    try: importlib.import_module(name)\n"
        "    except ImportError: pass\n"
        "print(gym.make('RUSCoach-P0-v0').observation_space.shape)"
    )
    made = subprocess.run(
        [sys.executable, "-c", probe], cwd=c.folder("cwd"), env=c.env, capture_output=True, text=True, timeout=300
    )
    if made.returncode != 0:
        raise RuntimeError(f"the Gymnasium env could not be made: {_last_line(made)}")
    shape = made.stdout.strip()
    says_no_network = "no network" in comment
    wrong = says_no_network == (shape == "(256,)")  # the feature vector is the quality network's
    return Finding(wrong, f"the comment says {comment!r}; the observation is {shape}")


def check_7c(c: Checkout) -> Finding:
    """``optim.utd_ratio=0.0001`` makes updates without a word."""
    run = c.folder("utd") / "run"
    result = c.train(run, *UNCOACHED, "optim.utd_ratio=0.0001")
    said = "optim.utd_ratio" in result.stderr + result.stdout
    return Finding(not said, f"exit {result.returncode}; optim.utd_ratio named: {said}")


def check_7d(c: Checkout) -> Finding:
    """``coaching.update.steps=0`` accepted without a word."""
    run = c.folder("steps0") / "run"
    result = c.train(run, *COACHED_RUN, "coaching.update.steps=0")
    log = (run / "train.log").read_text() if (run / "train.log").is_file() else ""
    said = "coaching.update.steps" in result.stderr + result.stdout + log
    return Finding(not said, f"exit {result.returncode}; coaching.update.steps named: {said}")


CHECKS = {name.removeprefix("check_"): f for name, f in globals().items() if name.startswith("check_")}


def commit_of(root: Path) -> str:
    """The checkout's short commit (``-dirty``: tracked files changed; ``unknown`` outside git), by the runs' own
    provenance (``rus_coach.runtime.provenance.code_version``)."""
    code = code_version(root / "rus_coach")
    return (code["commit"] or "unknown")[:7] + ("-dirty" if code["dirty"] else "")


def report(folder: Path) -> Path:
    records = [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]
    lines = [
        "# Issue 39's defects on each checkout",
        "",
        "Rebuilt by `python benchmarks/known_defects.py` from the JSON records beside this file (one per checkout).",
        "`shows`: the defect is there. Item 8 is measured by `benchmarks/contention.py` (its `start_only` arm is",
        "88672cb's rule).",
        "",
        "| defect | " + " | ".join(f"`{r['commit']}`" for r in records) + " | guarded by |",
        "|---" * (len(records) + 2) + "|",
    ]
    for name in CHECKS:
        cells = []
        for r in records:
            f = r["findings"].get(name)
            evidence = f["evidence"].replace("|", "\\|") if f else ""
            cells.append("-" if f is None else f"{'**shows**' if f['shows'] else 'gone'}: {evidence}")
        tests = ", ".join(f"`{t.split('::')[-1]}`" for t in TESTS[name])
        lines.append(f"| {name}. {CHECKS[name].__doc__.splitlines()[0]} | " + " | ".join(cells) + f" | {tests} |")
    readme = folder / "README.md"
    readme.write_text("\n".join(lines) + "\n")
    return readme


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", type=Path, default=ROOT, help="the checkout to check (default: this one)")
    parser.add_argument("--only", nargs="+", default=list(CHECKS), help=f"some of {', '.join(CHECKS)}")
    parser.add_argument("--out", type=Path, default=None, help="the JSON record (default: results/known_defects/)")
    args = parser.parse_args()
    if unknown := [name for name in args.only if name not in CHECKS]:
        parser.error(f"unknown defects {unknown}; valid: {', '.join(CHECKS)}")
    if not (args.tree / "rus_coach" / "train.py").is_file():
        parser.error(f"--tree {args.tree} is not a checkout of rus_coach (no rus_coach/train.py)")
    commit = commit_of(args.tree)
    out = args.out or ROOT / "benchmarks" / "results" / "known_defects" / f"{commit}.json"
    findings = {}
    with tempfile.TemporaryDirectory(prefix="known-defects-") as scratch:
        checkout = Checkout(args.tree.resolve(), Path(scratch))
        for name in args.only:
            finding = CHECKS[name](checkout)
            for path, placeholder in (
                (scratch, "<tmp>"),
                (str(Path(scratch).resolve()), "<tmp>"),
                (str(checkout.root), "<tree>"),
            ):
                finding.evidence = finding.evidence.replace(path, placeholder)  # no absolute paths in the record
            findings[name] = vars(finding)
            print(f"{name}: {'shows' if finding.shows else 'gone'}: {finding.evidence}", flush=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"commit": commit, "findings": findings}, indent=2) + "\n")
    print(f"record: {out}; report: {report(out.parent)}")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
