"""Every bad value is refused in one line before any work, and a refused start leaves the folders as they were.

Values are checked in-process where they can be (the config the CLI builds, ``train_config``); the command line
is run where the folder, the log or the exit is what is checked.
"""

import hashlib
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import COACHED_RUN, ROOT, TINY
from rus_coach.cli.validation import SEED_MAX, ConfigError, torch_device
from rus_coach.coaching.replay_coach import session_steps
from rus_coach.config import run_warnings, train_config


def _config(*overrides):
    """The validated config ``python -m rus_coach.train`` builds from ``TINY`` and ``overrides``, in-process."""
    from hydra import compose, initialize_config_dir

    import rus_coach.train  # noqa: F401  (registers the config schema)

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        return train_config(compose("train", overrides=[*TINY, *overrides]))


def _refused(*overrides) -> str:
    with pytest.raises(ValueError) as error:  # ConfigError and ReplayError are ValueErrors
        _config(*overrides)
    return str(error.value)


@pytest.mark.parametrize("key", ["seed", "eval_seed", "coaching.expert.eval_seed"])
@pytest.mark.parametrize("value", [-3, SEED_MAX + 1])
def test_a_seed_outside_0_to_2_32_is_refused_naming_the_key(key, value):
    assert _refused(f"{key}={value}") == f"{key}={value} is not allowed: an integer in 0..4294967295 (2**32 - 1)"
    assert getattr(_config(f"seed={SEED_MAX}", f"eval_seed={SEED_MAX}"), "seed") == SEED_MAX


def test_an_unknown_plus_key_of_a_structured_section_is_refused_naming_its_keys():
    assert _refused("+agent.hiddn_sizes=[3]") == (
        "agent.hiddn_sizes=[3] is not allowed: agent has no key 'hiddn_sizes'; "
        "its keys: actor, critic, gamma, alpha_init, target_entropy, num_qvalue_nets"
    )
    assert "(did you mean logger.wandb.project?)" in _refused("+logger.wandb.projct=x")
    assert "the training config has no key 'seeed' (did you mean seed?)" in _refused("+seeed=1")
    assert _config("+agent.actor.width=3").agent.actor["width"] == 3  # a network's own arguments are free


def test_a_utd_ratio_that_rounds_to_no_update_is_refused_naming_the_smallest():
    message = _refused("optim.utd_ratio=0.0001")  # TINY: collections of 8 env steps
    assert message.startswith("optim.utd_ratio=0.0001 is not allowed: >= 1/collector.frames_per_batch = 0.125")
    assert run_warnings(_config("optim.utd_ratio=0.125")) == []  # one update per collection: what it says
    assert run_warnings(_config("optim.utd_ratio=0.3")) == [
        "optim.utd_ratio=0.3 makes round(0.3 x collector.frames_per_batch=8) = 2 updates per collection: "
        "an update-to-data ratio of 0.25"
    ]


def test_coaching_update_steps_0_is_said_before_work_where_it_leaves_the_coach_data_unused():
    said = run_warnings(_config("+schedule=every_10k", "coaching.every=48", "coaching.update.steps=0"))
    assert [line for line in said if line.startswith("coaching.update.steps=0 under coaching.update.mode=sac")]
    assert run_warnings(_config("+schedule=every_10k", "coaching.every=48")) == []
    mixed = _config("+schedule=every_10k", "coaching.every=48", "coaching=mixed_rows", "coaching.update.steps=0")
    assert not any("coaching.update.steps" in line for line in run_warnings(mixed))  # unused there anyway


def test_a_device_this_torch_lacks_is_refused_naming_the_devices_it_has():
    import torch

    torch_device("device", "cpu")
    missing = f"cuda:{torch.cuda.device_count()}" if torch.cuda.is_available() else "cuda"
    for name in ("foo", missing):
        with pytest.raises(ConfigError, match=rf"^device='{name}' is not allowed: a device this torch has: cpu"):
            torch_device("device", name)


def test_the_config_is_checked_without_importing_torch():
    check = (
        "import sys; from hydra import compose, initialize_config_dir; import rus_coach.train; "
        "from rus_coach.config import train_config; from rus_coach.cli.validation import torch_device\n"
        "with initialize_config_dir(config_dir=sys.argv[1], version_base=None):\n"
        "    torch_device('device', train_config(compose('train')).device)\n"
        "assert 'torch' not in sys.modules, 'torch imported'"
    )
    result = subprocess.run(
        [sys.executable, "-c", check, str(ROOT / "conf")], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-2000:]


def test_the_session_steps_are_those_a_coached_run_has(coached_run):
    logged = [int(line.split(",")[0]) for line in (coached_run / "coaching.csv").read_text().splitlines()[1:]]
    assert session_steps(48, 8, 96) == logged == [48, 96]
    assert session_steps(10, 8, 50) == [16, 24, 32, 40, 56]  # counted from the last session; 50 rounds up to 56
    assert session_steps(4, 8, 24) == [8, 16, 24] and session_steps(0, 8, 96) == []


def test_a_replay_under_another_schedule_or_seed_is_refused_before_any_work(coached_run, tmp_path):
    source = coached_run / "corrections.jsonl"  # sessions at steps 48 and 96, seed 5
    replay = (*COACHED_RUN, "coach=replay", f"coaching.coach.path={source}")
    assert _config(*replay).coaching.coach.path == str(source)  # its own schedule and seed
    assert _refused(*replay, "coaching.every=32").startswith(
        f"coaching.coach.path='{source}' holds a session at step 48, which this run (coaching.every=32, "
        "collector.frames_per_batch=8, total_steps=96) has no session at (its sessions: 32, 64, 96)"
    )
    assert "has no session at" in _refused(*replay, "total_steps=64")  # the run ends before 96
    assert _refused(*replay, "seed=6") == (
        f"coaching.coach.path='{source}' was logged by a run of seed=5 ({coached_run / 'config.yaml'}), this run "
        "has seed=6: a replay is its run only under the same seed (seed=5)"
    )
    assert "more than coaching.coach.max_corrections=1" in _refused(*replay, "coaching.coach.max_corrections=1")
    assert "outside this run's 20-step sessions" in _refused(*replay, "env.max_episode_steps=20")
    copied = tmp_path / "corrections.jsonl"  # a copy: the seed it was logged under is not known
    copied.write_text(source.read_text())
    said = run_warnings(_config(*COACHED_RUN, "coach=replay", f"coaching.coach.path={copied}", "seed=6"))
    assert any("the seed it was logged under cannot be checked" in line for line in said)


def _cli(*args, cwd=ROOT) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # this checkout's package, from any folder
    return subprocess.run(
        [sys.executable, "-m", "rus_coach.train", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


def _files(folder: Path) -> dict[str, str]:
    return {
        str(path.relative_to(folder)): hashlib.sha256(path.read_bytes()).hexdigest()
        for path in sorted(folder.rglob("*"))
        if path.is_file()
    }


@pytest.mark.parametrize(
    "override, message",
    [
        ("seed=-3", "seed=-3 is not allowed"),
        ("eval_seed=-1", "eval_seed=-1 is not allowed"),
        ("device=foo", "device='foo' is not allowed: a device this torch has: cpu"),
        ("+agent.hiddn_sizes=[3]", "agent.hiddn_sizes=[3] is not allowed"),
    ],
)
def test_a_refused_start_says_one_line_and_leaves_no_folder_behind(tmp_path, override, message):
    result = _cli(*TINY, override, f"hydra.run.dir={tmp_path / 'new' / 'run'}")  # its parent made by Hydra too
    assert result.returncode == 1 and result.stderr.startswith(f"invalid training config: {message}")
    assert len(result.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_a_refused_start_keeps_the_folders_that_were_there(tmp_path):
    mine = tmp_path / "mine"
    (mine / "empty").mkdir(parents=True)
    (mine / "notes.txt").write_text("mine")
    for run_dir in (mine / "empty", mine):
        assert _cli(*TINY, "seed=-3", f"hydra.run.dir={run_dir}").returncode == 1
        assert sorted(path.name for path in mine.rglob("*")) == ["empty", "notes.txt"]
    default = tmp_path / "cwd"  # Hydra's default run folder, runs/<date>/<time>, under the folder it starts in
    default.mkdir()
    assert _cli(*TINY, "seed=-3", cwd=default).returncode == 1
    assert list(default.iterdir()) == []


def test_a_refused_sweep_job_leaves_no_folder_behind(tmp_path):
    result = _cli("-m", *TINY, "seed=-3,0", f"hydra.sweep.dir={tmp_path / 'sweep'}")
    assert result.returncode == 1 and "invalid training config: seed=-3 is not allowed" in result.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_replay_under_another_schedule_stops_the_cli_before_any_work(coached_run, tmp_path):
    source = coached_run / "corrections.jsonl"
    before = _files(coached_run)
    replay = ("coach=replay", f"coaching.coach.path={source}", "coaching.every=32")
    result = _cli(*TINY, *COACHED_RUN, *replay, f"hydra.run.dir={tmp_path / 'replayed'}")
    assert result.returncode == 1 and "which this run (coaching.every=32" in result.stderr
    assert list(tmp_path.iterdir()) == [] and _files(coached_run) == before


def test_a_refused_resume_auto_changes_nothing_in_the_run_folder(coached_run, tmp_path):
    """The run's own .hydra/ record is not rewritten by a refused start: neither alone nor in a reordered sweep."""
    run = Path(shutil.copytree(coached_run, tmp_path / "sweep" / "0"))
    before = _files(run)
    assert "- seed=5" in (run / ".hydra" / "overrides.yaml").read_text()  # an accepted start writes it
    same = [*TINY, *(override for override in COACHED_RUN if override != "seed=5"), "resume=auto"]
    alone = _cli(*same, "seed=0", f"hydra.run.dir={run}")
    assert alone.returncode == 1 and "seed=5 (asked 0)" in alone.stderr
    assert _files(run) == before
    sweep = _cli("-m", *same, "seed=0,5", f"hydra.sweep.dir={tmp_path / 'sweep'}")
    assert sweep.returncode == 1 and "seed=5 (asked 0)" in sweep.stderr  # job 0 (seed 0) meets the seed-5 run
    assert _files(run) == before


def test_resume_dir_makes_no_stray_folder_and_leaves_no_partial_checkpoint(coached_run, tmp_path):
    """Killed after its final checkpoint was renamed and while a checkpoint.pt.tmp was being written: resume=DIR
    finishes it in DIR, with no runs/<now>/ where it was started and no .tmp left."""
    run = Path(shutil.copytree(coached_run, tmp_path / "run"))
    for name in ("status.json", "report.md"):
        (run / name).unlink()
    (run / "checkpoint.pt.tmp").write_bytes((run / "checkpoint.pt").read_bytes()[:1000])
    hydra_record = {name: text for name, text in _files(run).items() if name.startswith(".hydra")}
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    result = _cli(f"resume={run}", cwd=cwd)
    assert result.returncode == 0, result.stderr[-2000:]
    assert list(cwd.iterdir()) == []
    assert (run / "status.json").is_file() and not list(run.glob("*.tmp"))
    assert {name: text for name, text in _files(run).items() if name.startswith(".hydra")} == hydra_record
    assert "removed checkpoint.pt.tmp, left by a kill" in (run / "train.log").read_text()


@pytest.mark.parametrize("module", ["rus_coach.train", "rus_coach.evaluate", "rus_coach.quality.train"])
def test_help_to_a_reader_that_has_gone_ends_quietly(module):
    """``--help | head -1``: the reader may close the pipe before the help is written (closed here at once)."""
    process = subprocess.Popen(
        [sys.executable, "-m", module, "--help"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    process.stdout.close()
    stderr = process.stderr.read().decode()
    assert process.wait(timeout=300) == 0 and stderr == ""


def test_the_readme_gym_lines_say_the_observation_they_make():
    import gymnasium as gym

    import rus_coach.envs  # noqa: F401  (registers the Gymnasium envs)

    lines = re.findall(r'^env = gym\.make\("([\w-]+)"(.*)\)  # (.*)$', (ROOT / "README.md").read_text(), re.M)
    assert len(lines) == 2
    for env_id, arguments, comment in lines:
        env = gym.make(env_id, **dict(re.findall(r'(\w+)="([^"]*)"', arguments)))
        shape = re.search(r"observation \((\d+),\)", comment)
        assert shape and env.observation_space.shape == (int(shape.group(1)),), comment
        assert ("no network" in comment) == (env.unwrapped.scorer is None), comment
        env.close()
