"""The scanning env as RL sees it: the simulator (``rus_coach.sim``) observed through the quality network.

``make_env`` is the one way training, evaluation, coaching and the benchmarks
build an env: the paper's setting by default (the quality network's features as
the state, eq. (2) on its predicted rating as the reward), or the plain
simulator when state and reward both come from the ground truth. It sits above
``envs`` and ``quality``, so that neither imports the other's upper half.
"""

from __future__ import annotations

from torchrl.envs import TransformedEnv

from rus_coach.sim.phantoms import Phantom
from rus_coach.envs.ultrasound_env import UltrasoundScanEnv, make_config
from rus_coach.quality.state import quality_setup
from rus_coach.quality.transform import QualityTransform

SECTION_FIELDS = ("state", "reward_source", "eta", "max_episode_steps", "terminate_quality")
"""What ``make_env`` reads of a training config's env section besides its phantom."""


def make_env(
    phantom="p0",
    batch_size: int = 1,
    seed: int = 0,
    *,
    state: str = "quality_features",
    reward_source: str = "predicted",
    quality_checkpoint: str | None = None,
    **overrides,
):
    """A batched TorchRL scanning env on ``phantom`` ('p0', 'p1', a :class:`Phantom`, or a training config's env
    section: ``make_env(cfg.env, batch_size=8, seed=0)`` reads its phantom and ``SECTION_FIELDS``, its state and
    reward source among them; ``overrides`` change the others, e.g. ``terminate_quality=None``).

    By default the paper's setting: the state is the quality network's feature
    vector and the reward is eq. (2) on its predicted rating (a ``TransformedEnv``
    around :class:`UltrasoundScanEnv` with a
    :class:`~rus_coach.quality.transform.QualityTransform`).

    Args:
        state: 'quality_features' (paper), 'ground_truth' (measured pose and force,
            scaled) or 'features_and_proprio' (both, concatenated).
        reward_source: 'predicted' (paper: the network's rating) or 'ground_truth'.
            With both set to 'ground_truth' the plain :class:`UltrasoundScanEnv` is returned.
        quality_checkpoint: a checkpoint of ``python -m rus_coach.quality.train``
            (default: the shipped P0 network).
        overrides: any :class:`EnvConfig` or :class:`TaskConfig` field by name, e.g.
            ``make_env("p1", 16, seed=3, action_mode="absolute", policy_dt=0.2)``; unknown
            names raise ``ValueError`` listing the valid ones.
    """
    if not isinstance(phantom, (str, Phantom)) and hasattr(phantom, "phantom"):  # an env section (EnvSection)
        section = phantom
        settings = {name: getattr(section, name) for name in SECTION_FIELDS} | overrides
        return make_env(section.phantom, batch_size, seed, quality_checkpoint=quality_checkpoint, **settings)
    config, scorer, terminate_quality = quality_setup(
        make_config(phantom, batch_size, seed, **overrides), state, reward_source, quality_checkpoint
    )
    if scorer is None:
        return UltrasoundScanEnv(config)
    return TransformedEnv(UltrasoundScanEnv(config), QualityTransform(scorer, reward_source, terminate_quality))


def episodes_state(env) -> dict:
    """The episodes under way in a :func:`make_env` env (cells, generator, the quality network's last scores), for
    a checkpoint: :func:`continue_episodes` makes a new env of the same config go on with them."""
    base = env.base_env if isinstance(env, TransformedEnv) else env
    scores = env.transform.scores_state() if isinstance(env, TransformedEnv) else None
    return {"episodes": base.episodes_state(), "scores": scores}


def continue_episodes(env, state: dict) -> None:
    """Make ``env`` (a :func:`make_env` env of the config ``state`` was taken under) go on with the episodes of
    :func:`episodes_state` at its next reset, with the same observations, bit for bit."""
    base = env.base_env if isinstance(env, TransformedEnv) else env
    if isinstance(env, TransformedEnv):
        env.transform.load_scores_state(state["scores"])
    base.continue_episodes(state["episodes"])
