"""The image-quality network: the RL state (its features) and reward (its rating).

Follows the classifier of the paper (Raina et al., their ref. [deep]): a CNN
backbone with multi-scale feature extraction, second-order pooling in an
intermediate block (local) and at the end (global, with matrix square-root
normalisation), a D-dimensional feature vector and a linear 5-way classifier
whose arg-max is the rating 1..5. Rating 0 is given when the measured normal
force is below the minimum contact force.

* Local second-order pooling: a GSoP-style channel attention (Gao et al., CVPR
  2019): channel covariance over positions -> row-wise convolution -> channel
  weights.
* Global second-order pooling: channel covariance of the fused multi-scale map,
  square-root normalised by Newton-Schulz iterations (iSQRT-COV, Li et al.,
  CVPR 2018), upper triangle -> linear -> D features.

Presets (``QualityNetConfig.preset``): ``"light"`` (default, about 6 M
multiply-accumulates per 128 x 128 image, for CPUs) and ``"resnet50"``
(bottleneck stages of depth 3-4-6-3 and widths 256-2048 as in ResNet-50, D =
2048, the paper's scale, for GPUs).
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass

import torch
from torch import nn
from torch.nn import functional as F
from torch.nn.utils.fusion import fuse_conv_bn_eval

from rus_coach.sim.ground_truth import Q_MAX

PRESETS = ("light", "resnet50")


@dataclass
class QualityNetConfig:
    """Architecture of the quality network."""

    preset: str = "light"
    """Backbone: 'light' (CPU, ~6 M MAC/image) or 'resnet50' (ResNet-50 depth and widths)."""
    feature_dim: int = 256
    """Size D of the feature vector (the RL state); the paper uses 2048."""
    covariance_channels: int = 32
    """Channels entering the global covariance pooling (its output has c (c + 1) / 2 values)."""
    newton_schulz_iterations: int = 5
    """Iterations of the matrix square root in the global pooling."""
    min_contact_force: float = 2.0
    """Below this normal force (N) the rating is 0, whatever the image."""
    image_size: int = 128
    """Side of the images the network is trained on and expects."""
    spatial_channels: int = 8
    """Channels of the fused map kept with their positions (flattened beside the covariance), so the
    features say where things are, not only what co-occurs; 0: covariance pooling alone."""
    view_outputs: int = 6
    """Outputs of the view head: the signed offset of the probe from the optimum in x, y, roll, pitch,
    yaw and fz (each over its half-range), regressed from the features; 0: no view head."""

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise ValueError(f"preset must be one of {PRESETS}, got {self.preset!r}")
        for name in ("feature_dim", "covariance_channels", "newton_schulz_iterations", "image_size"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"QualityNetConfig.{name} must be a positive int, got {value!r}")
        for name in ("spatial_channels", "view_outputs"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 0):
                raise ValueError(f"QualityNetConfig.{name} must be an int >= 0, got {value!r}")
        if self.spatial_channels and self.image_size % 16:
            raise ValueError(
                f"QualityNetConfig.image_size must be a multiple of 16 with a spatial branch "
                f"(spatial_channels > 0), got {self.image_size}"
            )
        if self.min_contact_force < 0:
            raise ValueError(f"min_contact_force must be >= 0, got {self.min_contact_force!r}")


def conv_bn(c_in: int, c_out: int, kernel: int = 3, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, kernel, stride, kernel // 2, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True)
    )


def channel_covariance(x: torch.Tensor) -> torch.Tensor:
    """Covariance [B, C, C] of the channels of ``x`` [B, C, H, W] over its positions."""
    b, c, h, w = x.shape
    flat = x.reshape(b, c, h * w)
    flat = flat - flat.mean(dim=2, keepdim=True)
    return flat @ flat.transpose(1, 2) / (h * w)


def matrix_sqrt_newton_schulz(cov: torch.Tensor, iterations: int) -> torch.Tensor:
    """Square root of SPD matrices [B, C, C] by coupled Newton-Schulz iterations (iSQRT-COV).

    Pre-normalised by the trace so that the iteration converges, post-compensated
    by the square root of the trace.
    """
    b, c, _ = cov.shape
    eye = torch.eye(c, dtype=cov.dtype, device=cov.device).expand(b, c, c)
    trace = cov.diagonal(dim1=1, dim2=2).sum(-1).clamp_min(1e-8).view(b, 1, 1)
    y = cov / trace
    z = eye
    for _ in range(iterations):
        t = 0.5 * (3.0 * eye - z @ y)
        y, z = y @ t, t @ z
    return y * trace.sqrt()


class PairMaxPool2d(nn.Module):
    """``nn.MaxPool2d(2)`` (stride 2, no padding) as two elementwise maxima over strided views: the same values, and
    the layout of its input kept. CPU inference only (no indices, and autograd would split ties differently); on a
    batch of channels-last feature maps it takes about a quarter of the pooling kernel's time (docs/performance.md)."""

    @staticmethod
    def replaces(module: nn.Module) -> bool:
        """Whether ``module`` is a max pool this computes: 2 x 2 windows, stride 2, no padding, dilation or ceil."""
        if not isinstance(module, nn.MaxPool2d) or module.return_indices or module.ceil_mode:
            return False
        pair = nn.modules.utils._pair
        return (
            pair(module.kernel_size) == (2, 2)
            and pair(module.stride or module.kernel_size) == (2, 2)
            and pair(module.padding) == (0, 0)
            and pair(module.dilation) == (1, 1)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h, w = x.shape[-2] // 2 * 2, x.shape[-1] // 2 * 2  # an odd last row or column is dropped, as the pool does
        rows = torch.maximum(x[..., 0:h:2, :w], x[..., 1:h:2, :w])
        return torch.maximum(rows[..., 0::2], rows[..., 1::2])


class PointwiseConv2d(nn.Module):
    """A 1 x 1 convolution (stride 1, no padding, one group) as one matrix product over the channels of each position:
    the convolution's values to float rounding, without the convolution primitive's set-up, which dominates at the
    small maps of this network (docs/performance.md). A channels-last input gives a channels-last output."""

    def __init__(self, conv: nn.Conv2d) -> None:
        super().__init__()
        if not self.replaces(conv):
            raise ValueError(f"PointwiseConv2d computes 1 x 1 convolutions of stride 1, got {conv}")
        self.weight = nn.Parameter(
            conv.weight.detach().reshape(conv.out_channels, conv.in_channels), requires_grad=False
        )
        self.bias = None if conv.bias is None else nn.Parameter(conv.bias.detach(), requires_grad=False)

    @staticmethod
    def replaces(module: nn.Module) -> bool:
        return (
            isinstance(module, nn.Conv2d)
            and module.kernel_size == (1, 1)
            and module.stride == (1, 1)
            and module.padding == (0, 0)
            and module.groups == 1
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.linear(x.permute(0, 2, 3, 1), self.weight, self.bias).permute(0, 3, 1, 2)


class CovarianceRowConv(nn.Module):
    """:class:`SecondOrderAttention`'s row-wise convolution (one group per covariance row, a kernel as tall as the row)
    as one batched matrix product over the groups: its values to float rounding, on [B, r, r, 1] -> [B, m r, 1, 1]."""

    def __init__(self, conv: nn.Conv2d) -> None:
        super().__init__()
        if not self.replaces(conv):
            raise ValueError(
                f"CovarianceRowConv computes grouped (k, 1) convolutions of one channel per group, got {conv}"
            )
        groups, height = conv.groups, conv.kernel_size[0]
        per_group = conv.out_channels // groups
        # [groups, height, per_group]: output channel g * per_group + j reads group g, as the grouped convolution does
        self.weight = nn.Parameter(
            conv.weight.detach().reshape(groups, per_group, height).transpose(1, 2).contiguous(), requires_grad=False
        )
        bias = conv.bias.detach() if conv.bias is not None else torch.zeros(conv.out_channels)
        self.bias = nn.Parameter(bias.reshape(groups, 1, per_group), requires_grad=False)

    @staticmethod
    def replaces(module: nn.Module) -> bool:
        return (
            isinstance(module, nn.Conv2d)
            and module.in_channels == module.groups
            and module.kernel_size[1] == 1
            and module.stride == (1, 1)
            and module.padding == (0, 0)
            and module.dilation == (1, 1)
        )

    def forward(self, cov: torch.Tensor) -> torch.Tensor:
        groups, height, _ = self.weight.shape
        if cov.shape[1:] != (groups, height, 1):
            raise ValueError(f"CovarianceRowConv expects [B, {groups}, {height}, 1], got {tuple(cov.shape)}")
        rows = torch.baddbmm(self.bias, cov.squeeze(-1).transpose(0, 1), self.weight)  # [groups, B, per_group]
        return rows.transpose(0, 1).reshape(cov.shape[0], -1, 1, 1)


def _inference_replacement(parent: nn.Module, name: str, module: nn.Module) -> nn.Module | None:
    """The faster equivalent :meth:`QualityNet.for_inference` puts in place of ``module``, the child ``name`` of
    ``parent`` (None: keep it); the row convolution is known by its place in :class:`SecondOrderAttention`."""
    if isinstance(parent, SecondOrderAttention) and name == "row_conv":
        return CovarianceRowConv(module)
    if PairMaxPool2d.replaces(module):
        return PairMaxPool2d()
    if PointwiseConv2d.replaces(module):
        return PointwiseConv2d(module)
    return None


class SecondOrderAttention(nn.Module):
    """Local second-order pooling: channel weights from the channel covariance (GSoP block)."""

    def __init__(self, channels: int, reduced: int = 16) -> None:
        super().__init__()
        self.reduce = nn.Sequential(
            nn.Conv2d(channels, reduced, 1, bias=False), nn.BatchNorm2d(reduced), nn.ReLU(inplace=True)
        )
        # row-wise convolution over each covariance row, then a 1x1 to the channel weights
        self.row_conv = nn.Conv2d(reduced, 4 * reduced, kernel_size=(reduced, 1), groups=reduced)
        self.expand = nn.Conv2d(4 * reduced, channels, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        cov = channel_covariance(self.reduce(x))  # [B, r, r]
        rows = self.row_conv(cov.unsqueeze(-1))  # [B, 4r, 1, 1]
        weights = torch.sigmoid(self.expand(F.relu(rows)))  # [B, C, 1, 1]
        return x * weights


class GlobalCovariancePooling(nn.Module):
    """Covariance of a feature map, matrix-square-root normalised, upper triangle -> vector."""

    def __init__(self, channels: int, iterations: int) -> None:
        super().__init__()
        self.iterations = iterations
        rows, cols = torch.triu_indices(channels, channels)
        self.register_buffer("rows", rows, persistent=False)
        self.register_buffer("cols", cols, persistent=False)

    @property
    def out_features(self) -> int:
        return len(self.rows)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        root = matrix_sqrt_newton_schulz(channel_covariance(x), self.iterations)
        return root[:, self.rows, self.cols]


class Bottleneck(nn.Module):
    """ResNet-50 bottleneck block (1x1 -> 3x3 -> 1x1, expansion 4)."""

    def __init__(self, c_in: int, width: int, stride: int) -> None:
        super().__init__()
        c_out = 4 * width
        self.body = nn.Sequential(
            conv_bn(c_in, width, 1),
            conv_bn(width, width, 3, stride),
            nn.Conv2d(width, c_out, 1, bias=False),
            nn.BatchNorm2d(c_out),
        )
        self.skip = (
            nn.Identity()
            if stride == 1 and c_in == c_out
            else nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride, bias=False), nn.BatchNorm2d(c_out))
        )

    def forward(self, x):
        return F.relu(self.body(x) + self.skip(x))


def _resnet_stage(c_in: int, width: int, blocks: int, stride: int) -> nn.Sequential:
    layers = [Bottleneck(c_in, width, stride)]
    layers += [Bottleneck(4 * width, width, 1) for _ in range(blocks - 1)]
    return nn.Sequential(*layers)


def _backbone(preset: str) -> tuple[nn.Module, nn.ModuleList, tuple[int, int, int]]:
    """Stem and three scale stages; returns their output channels (fine, middle, coarse)."""
    if preset == "light":
        stem = nn.Sequential(conv_bn(1, 8, 5, 2), nn.MaxPool2d(2), conv_bn(8, 16))  # 32 x 32
        stages = nn.ModuleList(
            [
                conv_bn(16, 32, stride=2),  # 16 x 16
                nn.Sequential(conv_bn(32, 48, stride=2), conv_bn(48, 48), SecondOrderAttention(48)),  # 8 x 8
                conv_bn(48, 64, stride=2),  # 4 x 4
            ]
        )
        return stem, stages, (32, 48, 64)
    stem = nn.Sequential(conv_bn(1, 64, 7, 2), nn.MaxPool2d(3, 2, 1), _resnet_stage(64, 64, 3, 1))
    stages = nn.ModuleList(
        [
            _resnet_stage(256, 128, 4, 2),
            nn.Sequential(_resnet_stage(512, 256, 6, 2), SecondOrderAttention(1024, 64)),
            _resnet_stage(1024, 512, 3, 2),
        ]
    )
    return stem, stages, (512, 1024, 2048)


class QualityNet(nn.Module):
    """Ultrasound image-quality classifier; its features are the RL state.

    ``forward(images)`` -> logits [B, 5] for ratings 1..5; ``features(images)`` ->
    [B, D]; ``rate(images, forces)`` -> int64 ratings [B] in 0..5. Images are
    [B, 1, H, W] (or [B, H, W]), uint8 or float in [0, 1].
    """

    def __init__(self, config: QualityNetConfig | None = None) -> None:
        super().__init__()
        self.config = config or QualityNetConfig()
        cfg = self.config
        self.stem, self.stages, channels = _backbone(cfg.preset)
        # multi-scale fusion at the middle scale: pool the fine map, upsample the coarse one
        self.fuse = conv_bn(sum(channels), cfg.covariance_channels, 1)
        self.pool = GlobalCovariancePooling(cfg.covariance_channels, cfg.newton_schulz_iterations)
        pooled = self.pool.out_features
        if cfg.spatial_channels:
            # the fused map sits at the middle scale: (image_size / 16)^2 positions
            self.spatial = conv_bn(cfg.covariance_channels, cfg.spatial_channels, 1)
            pooled += cfg.spatial_channels * (cfg.image_size // 16) ** 2
        self.embed = nn.Sequential(nn.Linear(pooled, cfg.feature_dim), nn.ReLU(inplace=True))
        self.classifier = nn.Linear(cfg.feature_dim, Q_MAX)
        if cfg.view_outputs:
            self.view_head = nn.Linear(cfg.feature_dim, cfg.view_outputs)

    @staticmethod
    def prepare(images: torch.Tensor) -> torch.Tensor:
        """[B, 1, H, W] float in [0, 1] from uint8 or float images, with or without the channel axis."""
        if images.dim() == 3:
            images = images.unsqueeze(1)
        if images.dim() != 4 or images.shape[1] != 1:
            raise ValueError(f"images must be [B, 1, H, W] or [B, H, W], got shape {tuple(images.shape)}")
        images = images.float() / 255.0 if images.dtype == torch.uint8 else images.float()
        return images.contiguous(memory_format=torch.channels_last)

    def features(self, images: torch.Tensor) -> torch.Tensor:
        """Feature vectors [B, D] (the RL state)."""
        x = self.stem(self.prepare(images))
        fine = self.stages[0](x)
        middle = self.stages[1](fine)
        coarse = self.stages[2](middle)
        size = middle.shape[-2:]
        fused = self.fuse(
            torch.cat(
                [
                    F.adaptive_avg_pool2d(fine, size),
                    middle,
                    F.interpolate(coarse, size=size, mode="bilinear", align_corners=False),
                ],
                dim=1,
            )
        )
        pooled = self.pool(fused)
        if self.config.spatial_channels:
            pooled = torch.cat([pooled, self.spatial(fused).flatten(1)], dim=1)
        return self.embed(pooled)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """Logits [B, 5] of the ratings 1..5."""
        return self.classifier(self.features(images))

    def heads(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Rating logits [B, 5] and view offsets [B, view_outputs] (None without a view head) from features."""
        view = self.view_head(features) if self.config.view_outputs else None
        return self.classifier(features), view

    @staticmethod
    def ratings_from_logits(logits: torch.Tensor, forces: torch.Tensor, min_contact_force: float) -> torch.Tensor:
        """Arg-max rating 1..5, or 0 where the force is below contact."""
        rating = logits.argmax(dim=-1) + 1
        forces = torch.as_tensor(forces, dtype=torch.float32, device=logits.device).reshape(rating.shape)
        return torch.where(forces < min_contact_force, torch.zeros_like(rating), rating)

    @torch.no_grad()
    def rate(self, images: torch.Tensor, forces) -> torch.Tensor:
        """Ratings [B] in 0..5 (0 below the minimum contact force)."""
        return self.ratings_from_logits(self(images), forces, self.config.min_contact_force)

    def config_dict(self) -> dict:
        return asdict(self.config)

    def for_inference(self) -> "QualityNet":
        """A frozen copy for fast batched inference: batch norms folded into the convolutions
        (equal outputs up to float rounding); 2 x 2 max pools as :class:`PairMaxPool2d` (the same values),
        1 x 1 convolutions as :class:`PointwiseConv2d` and the attention's row convolution as
        :class:`CovarianceRowConv` (matrix products, equal to float rounding); channels-last memory layout
        (the speed-ups: docs/performance.md)."""
        fused = copy.deepcopy(self).eval().requires_grad_(False)
        for module in fused.modules():
            if isinstance(module, nn.Sequential):
                for i in range(len(module) - 1):
                    conv, norm = module[i], module[i + 1]
                    if isinstance(conv, nn.Conv2d) and isinstance(norm, nn.BatchNorm2d):
                        module[i] = fuse_conv_bn_eval(conv, norm)
                        module[i + 1] = nn.Identity()
        for module in list(fused.modules()):
            for name, child in module.named_children():
                replacement = _inference_replacement(module, name, child)
                if replacement is not None:
                    setattr(module, name, replacement)
        return fused.to(memory_format=torch.channels_last)
