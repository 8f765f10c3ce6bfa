"""Train the image-quality network on simulated images: ``python -m rus_coach.quality.train``.

Hydra app over ``conf/quality/train.yaml`` (backed by ``QualityTrainConfig``):

    python -m rus_coach.quality.train epochs=16 n_images=80000 out_dir=runs/quality
    python -m rus_coach.quality.train dataset=data/p0_80k.pt model.preset=resnet50 device=cuda

Generates (or loads) a stratified P0 dataset, splits it into train / validation
/ test, trains with AdamW and a cosine schedule, keeps the best validation
epoch, then reports exact and within-one accuracy and the confusion matrix on
the held-out split and on fresh, bare, stratified sets of P0 and of P1 (P1 is
never trained on).

The loss is the rating's cross-entropy plus ``view_weight`` times a smooth-L1
regression of the view head onto the probe's signed offset from the optimum
(``dataset.view_offsets``): the features must say where the probe is, not only
how good the image is, since they are the RL state. The P0 training images are
rendered with several speckle textures (``speckle_seeds``), half of them under a
gel stand-off pad of random thickness and acoustics (``standoff_probability``),
and their display is varied (``augment.py``: gain, contrast), so that what the
network learns carries over to images it has not seen, P1's among them.
Writes ``metrics.csv`` (per epoch), ``quality_net.pt`` (weights + config +
metrics, loadable with ``weights_only=True``) and ``metrics.json``.
"""

from __future__ import annotations

import csv
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import hydra
import numpy as np
import torch
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf
from torch import nn
from tqdm import tqdm

from rus_coach.storage.checkpoint import CheckpointError
from rus_coach.sim.imaging import BModeSimulator, ImagingConfig
from rus_coach.sim.phantoms import PHANTOMS
from rus_coach.sim.task import ACTION_LIMITS
from rus_coach.quality.augment import AugmentConfig, ImageAugment
from rus_coach.quality.dataset import generate_dataset, load_dataset, rendering_variety, view_offsets
from rus_coach.quality.model import QualityNet, QualityNetConfig


@dataclass
class QualityTrainConfig:
    """Training run of the quality network."""

    phantom: str = "p0"
    """Phantom to train on (the paper trains on P0)."""
    n_images: int = 80000
    """Images to generate when no ``dataset`` file is given."""
    dataset: str | None = None
    """Path of a file from ``python -m rus_coach.quality.dataset`` (None: generate in memory)."""
    test_phantom: str | None = "p1"
    """Unseen phantom to report accuracy on (None to skip)."""
    n_test_images: int = 5000
    """Images of each fresh test set (the training phantom's and the unseen one's)."""
    val_fraction: float = 0.1
    """Share of the data held out for model selection."""
    test_fraction: float = 0.1
    """Share of the data held out for the final report."""
    epochs: int = 16
    """Passes over the training split."""
    batch_size: int = 128
    """Images per gradient step."""
    lr: float = 3e-3
    """Peak AdamW learning rate (cosine decay to 1 % of it)."""
    weight_decay: float = 1e-4
    """AdamW weight decay."""
    seed: int = 0
    """Seed of data generation, split, initialisation and shuffling."""
    device: str = "cpu"
    """Torch device."""
    out_dir: str = "."
    """Where to write the checkpoint and metrics (default: Hydra's run directory)."""
    view_weight: float = 1.0
    """Weight of the view head's offset regression beside the rating's cross-entropy (0: ratings only)."""
    speckle_seeds: list[int] = field(default_factory=lambda: [0, 1, 2, 3])
    """Speckle textures the generated images are rendered with, in turn (the env's is 0; unused with ``dataset``)."""
    standoff_probability: float = 0.5
    """Share of the generated batches rendered under a gel stand-off pad (``dataset.with_standoff``; unused with
    ``dataset``)."""
    max_standoff_mm: float = 25.0
    """Thickest generated pad (mm); pads are 3 mm to this thick."""
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    """Training-time image augmentation."""
    model: QualityNetConfig = field(default_factory=QualityNetConfig)
    """Architecture."""

    def __post_init__(self) -> None:
        if self.phantom not in PHANTOMS:
            raise ValueError(f"phantom must be one of {sorted(PHANTOMS)}, got {self.phantom!r}")
        if self.test_phantom is not None and self.test_phantom not in PHANTOMS:
            raise ValueError(f"test_phantom must be None or one of {sorted(PHANTOMS)}, got {self.test_phantom!r}")
        for name in ("n_images", "n_test_images", "epochs", "batch_size"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.n_images < 50:
            raise ValueError(f"n_images must be >= 50, got {self.n_images}")
        for name in ("val_fraction", "test_fraction"):
            if not 0.0 < getattr(self, name) < 0.5:
                raise ValueError(f"{name} must be in (0, 0.5), got {getattr(self, name)!r}")
        if not (self.lr > 0 and self.weight_decay >= 0):
            raise ValueError(f"lr must be > 0 and weight_decay >= 0, got {self.lr!r}, {self.weight_decay!r}")
        if self.dataset is not None and not Path(self.dataset).is_file():
            raise ValueError(f"dataset {self.dataset!r} is not a file")
        if not self.view_weight >= 0:
            raise ValueError(f"view_weight must be >= 0, got {self.view_weight!r}")
        if not 0.0 <= self.standoff_probability <= 1.0:
            raise ValueError(f"standoff_probability must be in [0, 1], got {self.standoff_probability!r}")
        if not self.max_standoff_mm >= 3.0:
            raise ValueError(f"max_standoff_mm must be >= 3, got {self.max_standoff_mm!r}")
        if not self.speckle_seeds or not all(isinstance(s, int) and s >= 0 for s in self.speckle_seeds):
            raise ValueError(f"speckle_seeds must be a non-empty list of ints >= 0, got {self.speckle_seeds!r}")
        if isinstance(self.model, dict):
            self.model = QualityNetConfig(**self.model)
        if isinstance(self.augment, dict):
            self.augment = AugmentConfig(**self.augment)
        if self.view_weight > 0 and self.model.view_outputs != len(ACTION_LIMITS):
            raise ValueError(
                f"view_weight > 0 needs model.view_outputs={len(ACTION_LIMITS)} (one per action axis), "
                f"got {self.model.view_outputs}"
            )


ConfigStore.instance().store(name="quality_train_schema", node=QualityTrainConfig)


def confusion_matrix(labels: torch.Tensor, predicted: torch.Tensor, classes: int = 5) -> np.ndarray:
    """[classes, classes] counts, rows = ground-truth rating 1..5, columns = predicted."""
    matrix = np.zeros((classes, classes), dtype=np.int64)
    np.add.at(matrix, (labels.numpy() - 1, predicted.numpy() - 1), 1)
    return matrix


@torch.no_grad()
def evaluate(
    net: QualityNet,
    images: torch.Tensor,
    labels: torch.Tensor,
    batch_size: int = 512,
    device: str = "cpu",
    offsets: torch.Tensor | None = None,
) -> dict:
    """Exact and within-one accuracy and confusion matrix of ``net`` on labelled images (ratings 1..5);
    with ``offsets`` [n, 6], also the view head's R² per axis."""
    net.eval()
    logits, views = [], []
    for i in range(0, len(images), batch_size):
        rating_logits, view = net.heads(net.features(images[i : i + batch_size].to(device)))
        logits.append(rating_logits.cpu())
        views.append(view.cpu() if view is not None else None)
    predicted = torch.cat(logits).argmax(-1) + 1
    result = {
        "n": int(len(labels)),
        "exact": float((predicted == labels).float().mean()),
        "within_one": float(((predicted - labels).abs() <= 1).float().mean()),
        "confusion": confusion_matrix(labels, predicted).tolist(),
    }
    if offsets is not None and views[0] is not None:
        view = torch.cat(views)
        residual = ((view - offsets) ** 2).sum(0)
        total = ((offsets - offsets.mean(0)) ** 2).sum(0)
        result["view_r2"] = (1.0 - residual / total).tolist()
    return result


def _split(n: int, cfg: QualityTrainConfig, generator: torch.Generator):
    order = torch.randperm(n, generator=generator)
    n_val, n_test = int(round(n * cfg.val_fraction)), int(round(n * cfg.test_fraction))
    return order[n_val + n_test :], order[:n_val], order[n_val : n_val + n_test]


def train(cfg: QualityTrainConfig) -> dict:
    """Run the training described by ``cfg``; returns the metrics written to ``metrics.json``."""
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.seed)
    generator = torch.Generator().manual_seed(cfg.seed)
    if cfg.dataset:
        data = load_dataset(Path(cfg.dataset))
    else:
        data = generate_dataset(cfg.phantom, cfg.n_images, cfg.seed, progress=True, **rendering_variety(cfg))
    images, labels = data["images"], data["labels"]
    if not bool(((labels >= 1) & (labels <= 5)).all()):
        raise ValueError("training labels must be ratings 1..5")
    if "offsets" in data:
        offsets = data["offsets"].float()
    else:  # a dataset file from before the offsets were stored: all of it shows its bare phantom
        phantom = data.get("meta", {}).get("phantom", cfg.phantom)
        offsets = torch.as_tensor(
            view_offsets(phantom, data["poses"].double().numpy(), data["forces"].double().numpy()), dtype=torch.float32
        )
    train_idx, val_idx, test_idx = _split(len(labels), cfg, generator)
    net = QualityNet(cfg.model).to(cfg.device)
    simulator = BModeSimulator(cfg.phantom, cfg.model.image_size)
    augment = ImageAugment(cfg.augment, simulator.fan_mask, ImagingConfig().dynamic_range_db, generator)
    optimiser = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = math.ceil(len(train_idx) / cfg.batch_size)
    schedule = torch.optim.lr_scheduler.OneCycleLR(
        optimiser, max_lr=cfg.lr, total_steps=cfg.epochs * steps_per_epoch, pct_start=0.15, final_div_factor=100.0
    )
    rating_loss, view_loss = nn.CrossEntropyLoss(), nn.SmoothL1Loss(beta=0.1)
    best, best_state, rows = -1.0, None, []
    start = time.perf_counter()
    for epoch in range(1, cfg.epochs + 1):
        net.train()
        order = train_idx[torch.randperm(len(train_idx), generator=generator)]
        total, total_view, correct, seen = 0.0, 0.0, 0, 0
        bar = tqdm(
            range(0, len(order), cfg.batch_size),
            desc=f"epoch {epoch}/{cfg.epochs}",
            unit="batch",
            file=sys.stderr,
            mininterval=5.0,
        )
        for i in bar:
            batch = order[i : i + cfg.batch_size]
            x, y = augment(images[batch]).to(cfg.device), labels[batch].to(cfg.device) - 1
            logits, view = net.heads(net.features(x))
            loss = rating_loss(logits, y)
            if cfg.view_weight > 0:
                regression = view_loss(view, offsets[batch].to(cfg.device))
                loss = loss + cfg.view_weight * regression
                total_view += regression.item() * len(batch)
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            schedule.step()
            total += loss.item() * len(batch)
            correct += int((logits.argmax(-1) == y).sum())
            seen += len(batch)
            bar.set_postfix(loss=f"{total / seen:.3f}", acc=f"{correct / seen:.3f}")
        val = evaluate(net, images[val_idx], labels[val_idx], device=cfg.device, offsets=offsets[val_idx])
        row = {
            "epoch": epoch,
            "train_loss": total / seen,
            "train_view_loss": total_view / seen,
            "train_exact": correct / seen,
            "val_exact": val["exact"],
            "val_within_one": val["within_one"],
            "val_view_r2": float(np.mean(val.get("view_r2", [float("nan")]))),
            "lr": schedule.get_last_lr()[0],
            "elapsed_s": time.perf_counter() - start,
        }
        rows.append(row)
        print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
        if val["exact"] > best:
            best, best_state = val["exact"], {k: v.detach().clone() for k, v in net.state_dict().items()}
        with open(out / "metrics.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(row))
            writer.writeheader()
            writer.writerows(rows)
    net.load_state_dict(best_state)
    # the held-out split is drawn like the training data (stand-off pads included); the reported test sets are
    # fresh, bare, stratified images of the training phantom and of the unseen one, as the env renders them
    metrics = {
        "train_phantom": cfg.phantom,
        "val_exact": best,
        "train_seconds": time.perf_counter() - start,
        "test": {
            f"{cfg.phantom}_split": evaluate(
                net, images[test_idx], labels[test_idx], device=cfg.device, offsets=offsets[test_idx]
            )
        },
    }
    for phantom, seed in ((cfg.phantom, cfg.seed + 2), (cfg.test_phantom, cfg.seed + 1)):
        if phantom:
            fresh = generate_dataset(phantom, cfg.n_test_images, seed)
            metrics["test"][phantom] = evaluate(
                net, fresh["images"], fresh["labels"], device=cfg.device, offsets=fresh["offsets"]
            )
    command = "python -m rus_coach.quality.train " + " ".join(sys.argv[1:])
    checkpoint = {
        "state_dict": net.cpu().state_dict(),
        "config": asdict(cfg.model),
        "metrics": metrics,
        "command": command.strip(),
        "train_config": OmegaConf.to_container(OmegaConf.structured(cfg)),
    }
    tmp = out / "quality_net.pt.tmp"
    torch.save(checkpoint, tmp)
    tmp.replace(out / "quality_net.pt")
    (out / "metrics.json").write_text(json.dumps({"command": checkpoint["command"], **metrics}, indent=2))
    for name, result in metrics["test"].items():
        print(f"{name}: exact {result['exact']:.4f}, within +-1 {result['within_one']:.4f}, n={result['n']}")
    return metrics


@hydra.main(version_base=None, config_path="../../conf/quality", config_name="train")
def main(raw) -> None:
    try:
        cfg = OmegaConf.to_object(raw)
    except Exception as error:  # a bad value: one clear message, no work done
        raise SystemExit(f"invalid quality-training config: {error}") from None
    try:
        train(cfg)
    except CheckpointError as error:  # dataset=FILE is corrupt or not a dataset: one line, not a traceback
        raise SystemExit(f"invalid quality-training config: {error}") from None


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit
    from rus_coach.cli.help import config_help, exit_with_help

    freeze_at_exit()
    exit_with_help(
        lambda: config_help(
            "python -m rus_coach.quality.train [KEY=VALUE ...] [hydra options]",
            "Train the image-quality network on simulated images (QualityTrainConfig, conf/quality/train.yaml).",
            QualityTrainConfig,
        )
    )
    main()
