"""A corrupt or foreign checkpoint or dataset: one line naming the file and why, never advice to lower weights_only."""

import os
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
