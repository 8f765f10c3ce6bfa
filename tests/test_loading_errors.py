"""A corrupt or foreign checkpoint or dataset: one line naming the file and why, never advice to lower weights_only."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from rus_coach.storage.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from rus_coach.quality.dataset import load_dataset, save_dataset
from rus_coach.quality.pretrained import load_quality_net

ROOT = Path(__file__).resolve().parents[1]


def _truncated(path: Path) -> Path:
    save_checkpoint(path.parent, {"config": {}, "actor": {"w": torch.zeros(64, 64)}, "loss": {}})
    whole = (path.parent / "checkpoint.pt").read_bytes()
    path.write_bytes(whole[: len(whole) // 2])
    return path


def _random_bytes(path: Path) -> Path:
    path.write_bytes(os.urandom(4096))
    return path


def _foreign(path: Path) -> Path:
    torch.save({"foo": 1}, path)
    return path


def _holding_a_function(path: Path) -> Path:
    """The right keys, and a function of a module torch blocks (os): once read as a truncated file."""
    torch.save({"config": {}, "actor": {"hook": os.system}, "loss": {}}, path)
    return path


PYTHON_OBJECT = (
    f"it holds the Python object {os.system.__module__}.system; only tensors and plain containers are ever loaded"
)
BAD_FILES = [
    (_truncated, "truncated or corrupt torch file"),
    (_random_bytes, "not a torch file"),
    (_foreign, "missing keys"),
    (_holding_a_function, PYTHON_OBJECT),
]
BAD_FILE_IDS = ["truncated", "random_bytes", "foreign_dict", "function"]
"""How a file goes wrong and the reason its error must give."""

LOADERS = [
    (load_checkpoint, "not a rus_coach checkpoint"),
    (load_dataset, "not a rus_coach quality dataset"),
    (load_quality_net, "not a rus_coach quality checkpoint"),
]


@pytest.mark.parametrize("make, reason", BAD_FILES, ids=BAD_FILE_IDS)
@pytest.mark.parametrize("load, what", LOADERS, ids=["checkpoint", "dataset", "quality_net"])
def test_bad_file_raises_one_line_naming_the_file_and_the_reason(tmp_path, make, reason, load, what):
    path = make(tmp_path / "bad.pt")
    with pytest.raises(CheckpointError) as error:
        load(path)
    message = str(error.value)
    assert message.startswith(f"{path}: {what} (") and reason in message
    assert "\n" not in message and "weights_only" not in message
    assert isinstance(error.value, ValueError)  # the CLIs' one-line path for bad values


def test_foreign_checkpoint_error_names_the_missing_keys(tmp_path):
    with pytest.raises(CheckpointError, match=r"missing keys \['config', 'actor', 'loss'\]; it holds \['foo'\]"):
        load_checkpoint(_foreign(tmp_path / "foreign.pt"))


def test_file_holding_python_objects_is_refused_without_running_them(tmp_path):
    from fractions import Fraction

    torch.save({"config": Fraction(1, 2), "actor": {}, "loss": {}}, tmp_path / "objects.pt")
    with pytest.raises(CheckpointError, match="holds the Python object fractions.Fraction; only tensors") as error:
        load_checkpoint(tmp_path / "objects.pt")
    assert "weights_only" not in str(error.value)


def test_valid_files_still_load(tmp_path):
    save_checkpoint(tmp_path, {"config": {}, "actor": {}, "loss": {}, "extra": 1})
    assert load_checkpoint(tmp_path)["extra"] == 1
    data = {name: torch.zeros(2) for name in ("images", "labels", "poses", "forces")}
    save_dataset(data, tmp_path / "data.pt", {"phantom": "p0"})
    assert load_dataset(tmp_path / "data.pt")["meta"] == {"phantom": "p0"}


@pytest.mark.parametrize("make, reason", [BAD_FILES[i] for i in (0, 1, 3)], ids=[BAD_FILE_IDS[i] for i in (0, 1, 3)])
@pytest.mark.parametrize(
    "command, prefix",
    [
        ("rus_coach.evaluate checkpoint={path}", "invalid evaluation arguments"),
        ("rus_coach.train resume={path} hydra.run.dir={run}", "invalid training config"),
    ],
    ids=["evaluate", "train_resume"],
)
def test_cli_on_a_bad_checkpoint_prints_one_line_and_fails(tmp_path, make, reason, command, prefix):
    path = make(tmp_path / "checkpoint_bad.pt")
    args = command.format(path=path, run=tmp_path / "run").split()
    result = subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode != 0
    assert result.stderr.strip().splitlines() == [f"{prefix}: {path}: not a rus_coach checkpoint ({reason})"]
    assert "weights_only=False" not in result.stderr


def _checkpoint_of_width(path: Path, saved: int, built: int) -> Path:
    """A checkpoint whose actor weights have hidden width ``saved`` where its config builds width ``built``."""
    from omegaconf import OmegaConf

    from rus_coach.config import AgentSection, TrainConfig
    from rus_coach.envs import make_env
    from rus_coach.losses.sac import make_sac_models

    config = OmegaConf.to_container(OmegaConf.structured(TrainConfig(agent=AgentSection.of_widths(built))))
    actor, _ = make_sac_models(make_env("p0"), AgentSection.of_widths(saved))
    torch.save({"config": config, "actor": actor.state_dict(), "loss": {}}, path)
    return path


MISFIT = r"module\.\S+\.weight has shape \[8, \d+\] in the file, the config builds \[16, \d+\]; \d+ more tensors differ"
"""How a tensor of another shape is named (the first layer's weight: width 8 saved, 16 built)."""


def test_evaluate_on_weights_of_another_shape_names_the_tensor_in_one_line(tmp_path):
    path = _checkpoint_of_width(tmp_path / "checkpoint.pt", saved=8, built=16)
    out = tmp_path / "eval.json"
    result = subprocess.run(
        [sys.executable, "-m", "rus_coach.evaluate", f"checkpoint={path}", f"out={out}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode != 0 and not out.exists()
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    prefix = f"invalid evaluation arguments: {path}: actor does not fit the network its config builds ("
    assert lines[0].startswith(prefix) and re.fullmatch(MISFIT + r"\)", lines[0][len(prefix) :]), lines[0]


def test_load_weights_names_the_wrong_part_of_a_training_checkpoint_in_one_line(tmp_path):
    """Train's resume loads the SAC loss module's state through ``load_weights`` (rus_coach/run.py)."""
    from rus_coach.config import AgentSection, OptimSection
    from rus_coach.envs import make_env
    from rus_coach.losses.sac import make_loss, make_sac_models
    from rus_coach.storage.checkpoint import load_weights

    env = make_env("p0")

    def loss_of_width(width: int):
        agent = AgentSection.of_widths(width)
        return make_loss(*make_sac_models(env, agent), agent, OptimSection())[0]

    saved, built = loss_of_width(8).state_dict(), loss_of_width(16)
    path = tmp_path / "checkpoint.pt"
    with pytest.raises(CheckpointError) as error:
        load_weights(built, saved, "loss", path)
    message = str(error.value)
    assert message.startswith(f"{path}: loss does not fit the network its config builds (") and "\n" not in message
    assert re.search(r"\S+ has shape \[.*\] in the file, the config builds \[.*\]; \d+ more tensors differ\)$", message)
    fitting = loss_of_width(8)
    lacking = {key: value for key, value in saved.items() if key != "log_alpha"}
    with pytest.raises(CheckpointError, match=r"\(the file lacks log_alpha\)$"):
        load_weights(fitting, lacking, "loss", path)
    with pytest.raises(CheckpointError, match=r": loss is not a dict of weights \(it holds a list\)$"):
        load_weights(fitting, [1], "loss", path)
    load_weights(fitting, saved, "loss", path)  # weights that fit load as load_state_dict loads them
    assert all(torch.equal(value, saved[key]) for key, value in fitting.state_dict().items())


def test_a_resume_whose_checkpoint_weights_do_not_fit_stops_in_one_line_and_leaves_the_run_as_it_was(
    trained_run, tmp_path
):
    """``resume=DIR`` of a checkpoint whose critic was saved at another width: one line naming the file and the
    tensor (``Run.load_state_dict`` through ``load_weights``), before config.yaml, the tables or the checkpoint
    are touched (train.log only gains the start's lines)."""
    import shutil

    from conftest import ROOT

    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    (run / "status.json").unlink()  # killed after its last checkpoint: a resume continues it
    payload = load_checkpoint(run)
    key = next(k for k, v in payload["loss"].items() if k.startswith("qvalue") and v.dim() == 2)
    payload["loss"][key] = torch.zeros(payload["loss"][key].shape[0] + 1, payload["loss"][key].shape[1])
    save_checkpoint(run, payload)
    before = {p.relative_to(run): p.read_bytes() for p in run.rglob("*") if p.is_file() and p.name != "train.log"}
    result = subprocess.run(
        [sys.executable, "-m", "rus_coach.train", f"resume={run}"], cwd=ROOT, capture_output=True, text=True
    )
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith(f"cannot resume: {run / 'checkpoint.pt'}: loss does not fit the network"), lines
    assert key in lines[-1] and "Traceback" not in result.stderr, result.stderr
    after = {p.relative_to(run): p.read_bytes() for p in run.rglob("*") if p.is_file() and p.name != "train.log"}
    assert after == before
