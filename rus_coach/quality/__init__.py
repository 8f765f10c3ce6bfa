"""Image-quality network: the RL state (features) and reward (rating) of the paper."""

from rus_coach.quality.dataset import generate_dataset
from rus_coach.quality.model import QualityNet, QualityNetConfig

__all__ = ["QualityNet", "QualityNetConfig", "generate_dataset"]
