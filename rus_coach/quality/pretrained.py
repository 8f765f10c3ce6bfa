"""The shipped quality-network checkpoint and safe checkpoint loading."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path

from rus_coach.storage.checkpoint import read_torch_file
from rus_coach.quality.model import QualityNet, QualityNetConfig

PRETRAINED_FILE = "quality_net_p0.pt"
"""Checkpoint inside ``rus_coach/quality/pretrained/``, produced by ``python -m rus_coach.quality.train``."""


def pretrained_path() -> Path:
    """Location of the shipped P0 checkpoint (its command and metrics are in the .json beside it)."""
    return Path(str(resources.files("rus_coach.quality").joinpath("pretrained", PRETRAINED_FILE)))


@lru_cache(maxsize=8)
def _read(path: str) -> tuple[dict, dict]:
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"quality checkpoint {path!r} does not exist")
    checkpoint = read_torch_file(file, "rus_coach quality checkpoint", ("state_dict", "config"))
    config = dict(checkpoint["config"])
    # checkpoints from before the spatial branch and the view head hold the architecture without them
    config.setdefault("spatial_channels", 0)
    config.setdefault("view_outputs", 0)
    return checkpoint["state_dict"], config


def load_quality_net(path: str | Path) -> QualityNet:
    """A :class:`QualityNet` in eval mode with the weights of the checkpoint at ``path``."""
    state, config = _read(str(Path(path).resolve()))
    net = QualityNet(QualityNetConfig(**config))
    net.load_state_dict(state)
    return net.eval().requires_grad_(False)


def load_pretrained() -> QualityNet:
    """The shipped P0 quality network, frozen and in eval mode."""
    return load_quality_net(pretrained_path())
