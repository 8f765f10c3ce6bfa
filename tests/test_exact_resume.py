"""A resumed run is the run it replaces: killed anywhere, resumed, its records are the uninterrupted run's.

The shared coached run (``coached_run``) is trained without a break. Here the same run is killed at one point
after another (``tests/kill_points.py``: the process ends as a kill would end it), each time resumed with
``resume=DIR``, and finished; then every record it wrote is compared with the uninterrupted run's. Only clock
readings (``fps``, the ``*_s`` timings, wall times and phase shares) may differ.
"""

import asyncio
import csv
import json
import math
import subprocess
import sys
from pathlib import Path


from conftest import COACHED_RUN, ROOT, TINY, console_url, start_human_run
from rus_coach.run_logger import clock_reading  # the only values a resumed run may record differently

KILLER = Path(__file__).with_name("kill_points.py")
KILLED = 86  # kill_points.KILLED
CHAIN = [  # the points, in the run's own order; TINY: checkpoints at 32, 64, 96, sessions at 48 and 96
    ("mid-collection, the batch after the checkpoint at 32 collected, not yet stored", "rus_coach.run:Run.store@5"),
    ("mid-session, the session at 48 before the expert's refit", "rus_coach.coaching.program:fit_expert_policy@1"),
    # the session at 48 has written its corrections and the learning-speed evaluation at 64 its row: the resume
    # from 32 must cut both back, and hold them again
    ("mid-checkpoint, the checkpoint at 64 written but not yet in place", "torch:save@1+"),
    ("mid-evaluation, P0 evaluated, P1 not", "rus_coach.train:evaluation@2"),
    ("before status.json, the report written", "rus_coach.report:write_report@1+"),
]


def _table(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if not clock_reading(k)} for row in csv.DictReader(f)]


def _json(path: Path):
    def strip(value):
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items() if not clock_reading(k)}
        if isinstance(value, list):
            return [strip(v) for v in value]
        return "nan" if isinstance(value, float) and math.isnan(value) else value

    return strip(json.loads(path.read_text()))


def _records(run: Path) -> dict:
    """Every record of a finished run, its clock readings left out."""
    records = {name: _table(run / name) for name in ("metrics.csv", "coaching.csv", "eval_curve.csv")}
    records["corrections.jsonl"] = [_json_line(line) for line in (run / "corrections.jsonl").read_text().splitlines()]
    for path in sorted(run.glob("eval_*.json")) + [run / "status.json"]:
        records[path.name] = _json(path)
    return records


def _json_line(line: str):
    return {k: v for k, v in json.loads(line).items() if not clock_reading(k)}


def test_a_coached_run_killed_at_every_point_resumes_to_the_uninterrupted_runs_records(coached_run, tmp_path):
    run = tmp_path / "killed"
    first = [*TINY, *COACHED_RUN, f"hydra.run.dir={run}"]
    for number, (point, spec) in enumerate(CHAIN):
        args = first if number == 0 else [f"resume={run}", f"hydra.run.dir={tmp_path / 'call'}"]
        result = subprocess.run(
            [sys.executable, str(KILLER), spec, *args], cwd=ROOT, capture_output=True, text=True, timeout=600
        )
        assert result.returncode == KILLED, f"{point}: {result.stderr[-3000:]}"
        if "mid-checkpoint" in point:  # what this kill left for the next resume to cut back
            assert (run / "checkpoint.pt.tmp").is_file() and (run / "corrections.jsonl").read_text()
            assert [row["env_steps"] for row in _table(run / "eval_curve.csv")] == ["0", "32", "64"]
    result = subprocess.run(
        [sys.executable, "-m", "rus_coach.train", f"resume={run}", f"hydra.run.dir={tmp_path / 'call'}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    expected, got = _records(coached_run), _records(run)
    assert got.keys() == expected.keys()
    for name in expected:
        assert got[name] == expected[name], name
    assert not list(run.glob("*.tmp"))


def _console(process: subprocess.Popen) -> type:
    """The console of ``process``, a run whose first session waits (conftest's ``console_url``): port and token."""
    try:
        url = console_url(process)
    except AssertionError:
        process.kill()
        raise
    return type("Server", (), {"port": url.split(":")[2].split("/")[0], "token": url.split("token=")[1]})


def _first_rollout(console) -> dict:
    """What a person at the console sees first: the first rollout it is shown (they do not answer)."""
    import aiohttp

    async def watch():
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(f"http://127.0.0.1:{console.port}/ws?token={console.token}") as socket:
                while True:
                    message = await socket.receive_json(timeout=120)
                    if message.get("type") == "rollout":
                        return message

    return asyncio.run(watch())


def test_a_run_killed_mid_session_with_a_person_at_the_console_resumes_to_the_same_session(tmp_path):
    from test_coaching_console import _person

    run = tmp_path / "human"
    process = start_human_run(run, timeout_s=120)
    console = _console(process)
    try:
        before = _first_rollout(console)  # the person sees the session's rollout; killed while it waits for them
    finally:
        process.kill()
    process.wait(timeout=60)
    assert not (run / "corrections.jsonl").exists()
    args = [sys.executable, "-m", "rus_coach.train", f"resume={run}", f"hydra.run.dir={tmp_path / 'call'}"]
    process = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    console = _console(process)
    try:
        after = []
        person = _person(
            console,
            [{"type": "correct", "t_c": 25, "a_c": [0.01, 0, 0, 0, 0, 0]}, {"type": "done"}, {"type": "skip"}],
            after,
        )
        person.join(timeout=300)
        assert process.wait(timeout=300) == 0, process.stderr.read()[-3000:]
    finally:
        process.kill()
    assert after[0] == before  # the same session: step, trajectory, ratings and frames as first shown
    assert [json.loads(line)["training_step"] for line in (run / "corrections.jsonl").read_text().splitlines()] == [48]


def _act(td, generator):
    import torch

    return td.set("action", 2 * torch.rand(td.batch_size + (6,), generator=generator) - 1)


def test_an_env_continued_from_its_saved_episodes_observes_and_steps_as_the_original(tmp_path):
    import torch

    from rus_coach.envs import continue_episodes, episodes_state, make_env
    from rus_coach.storage.checkpoint import load_checkpoint, save_checkpoint

    original = make_env("p0", batch_size=3, seed=4, max_episode_steps=3)  # episodes end and restart on the way
    generator = torch.Generator().manual_seed(0)
    td = original.reset()
    for _ in range(4):
        _, td = original.step_and_maybe_reset(_act(td, generator))
    save_checkpoint(tmp_path, {"config": {}, "actor": {}, "loss": {}, "episodes": episodes_state(original)})
    continued = make_env("p0", batch_size=3, seed=99, max_episode_steps=3)  # another seed: the saved state rules
    continue_episodes(continued, load_checkpoint(tmp_path)["episodes"])  # read back with weights_only=True
    resumed = continued.reset()
    assert set(resumed.keys(True)) == set(td.exclude("action").keys(True))
    assert (resumed == td.exclude("action")).all()
    ours, theirs = torch.Generator().manual_seed(1), torch.Generator().manual_seed(1)
    for _ in range(5):
        expected, td = original.step_and_maybe_reset(_act(td, ours))
        got, resumed = continued.step_and_maybe_reset(_act(resumed, theirs))
        assert (got == expected).all()
