"""Training-time augmentation of B-mode images for the quality network (torch, batched).

What changes between scans of the same view and must not change the network's
answer: the displayed level and contrast (a sonographer's gain and
dynamic-range knobs), drawn per image: a uniform shift of the log-compressed
grey level by up to ``gain_db`` and a contrast change of up to ``contrast``.
(Variation that needs the physics, such as a gel stand-off pad between the face
and the skin, or another speckle texture, is rendered into the dataset instead:
``dataset.generate_dataset``.)

Images stay uint8 [B, 1, H, W]; pixels outside the fan stay black.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class AugmentConfig:
    """How strongly the training images' display is varied."""

    gain_db: float = 6.0
    """Largest shift of the displayed level (dB of the 55 dB display range), either way."""
    contrast: float = 0.15
    """Largest relative change of the displayed contrast, either way."""

    def __post_init__(self) -> None:
        if not (self.gain_db >= 0 and 0 <= self.contrast < 1):
            raise ValueError(f"gain_db must be >= 0 and contrast in [0, 1), got {self.gain_db!r}, {self.contrast!r}")


class ImageAugment:
    """Applies :class:`AugmentConfig` to batches, drawing from one seeded ``torch.Generator``.

    Args:
        config: the augmentation strengths.
        fan_mask: [H, W] bool, the pixels inside the fan (``BModeSimulator.fan_mask``).
        dynamic_range_db: the display range the grey levels span (``ImagingConfig.dynamic_range_db``).
        generator: the random source.
    """

    def __init__(self, config: AugmentConfig, fan_mask, dynamic_range_db: float, generator: torch.Generator) -> None:
        self.config = config
        self.fan = torch.as_tensor(fan_mask, dtype=torch.bool)
        self.grey_per_db = 255.0 / float(dynamic_range_db)
        self.generator = generator

    def _uniform(self, n: int, low: float, high: float) -> torch.Tensor:
        return low + (high - low) * torch.rand(n, generator=self.generator)

    def __call__(self, images: torch.Tensor) -> torch.Tensor:
        cfg = self.config
        n = images.shape[0]
        contrast = self._uniform(n, 1 - cfg.contrast, 1 + cfg.contrast).view(-1, 1, 1, 1)
        offset = self._uniform(n, -cfg.gain_db, cfg.gain_db).view(-1, 1, 1, 1) * self.grey_per_db
        grey = (images.float() * contrast + offset).clamp_(0, 255)
        grey = torch.where(self.fan, grey, torch.zeros(()))
        return grey.round().to(torch.uint8)
