"""Structured configs of ``python -m rus_coach.train`` (registered in Hydra's ConfigStore).

Every field has a one-line doc and every section validates itself in
``__post_init__``, which ``OmegaConf.to_object`` runs before any work starts: a
bad value stops the run with one message naming the key, the value and what
is allowed. Defaults follow the paper where it gives them (200k env steps,
50-step episodes, random initial pose, eta = 10) and standard SAC values where
it does not (Haarnoja et al. 2018; TorchRL's sota-implementations/sac).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from rus_coach.coaching.expert_policy import ACTION_EDGE
from rus_coach.coaching.reward import BANK_STATES, WEIGHTINGS
from rus_coach.envs.ground_truth import Q_MAX
from rus_coach.envs.phantoms import PHANTOMS
from rus_coach.quality.state import REWARD_SOURCES, STATES


EVAL_SEED = 2024
"""Seed of the evaluation's initial poses while developing (final comparisons pre-register their own)."""
COACH_STEPS = ("sac", "actor_only", "mixed")
GRAD_CLIPS = ("joint", "per_optimizer")
"""How ``optim.max_grad_norm`` applies: one norm over all SAC parameters, or one per optimiser."""


class ConfigError(ValueError):
    """A configuration value outside what is allowed."""


def _require(condition: bool, key: str, value, allowed: str) -> None:
    if not condition:
        raise ConfigError(f"{key}={value!r} is not allowed: {allowed}")


def _positive_int(key: str, value, minimum: int = 1) -> None:
    _require(isinstance(value, int) and not isinstance(value, bool) and value >= minimum, key, value,
             f"an integer >= {minimum}")


@dataclass
class EnvSection:
    """The scanning env (``rus_coach.envs.make_env``)."""

    phantom: str = "p0"
    """Training phantom: 'p0' (the paper's) or 'p1'."""
    num_envs: int = 8
    """Cells stepped together in one batched env."""
    state: str = "quality_features"
    """RL state: 'quality_features' (paper), 'ground_truth' or 'features_and_proprio'."""
    reward_source: str = "predicted"
    """Rating for eq. (2): 'predicted' (paper) or 'ground_truth'."""
    max_episode_steps: int = 50
    """Episode length limit (paper: 50)."""
    eta: float = 10.0
    """Reward bonus at q_max in eq. (2) (paper: 10)."""
    terminate_quality: int | None = Q_MAX
    """Rating that ends a training episode (paper: q_max = 5); null: episodes always run max_episode_steps."""

    def __post_init__(self) -> None:
        _require(self.phantom in PHANTOMS, "env.phantom", self.phantom, f"one of {sorted(PHANTOMS)}")
        _positive_int("env.num_envs", self.num_envs)
        _require(self.state in STATES, "env.state", self.state, f"one of {list(STATES)}")
        _require(self.reward_source in REWARD_SOURCES, "env.reward_source", self.reward_source,
                 f"one of {list(REWARD_SOURCES)}")
        _positive_int("env.max_episode_steps", self.max_episode_steps)
        _require(isinstance(self.eta, (int, float)) and self.eta >= 0, "env.eta", self.eta, "a number >= 0")
        _require(self.terminate_quality is None or (isinstance(self.terminate_quality, int)
                                                    and 1 <= self.terminate_quality <= Q_MAX),
                 "env.terminate_quality", self.terminate_quality, f"null or an integer rating in 1..{Q_MAX}")


@dataclass
class AgentSection:
    """SAC actor and critics."""

    hidden_sizes: list[int] = field(default_factory=lambda: [256, 256])
    """Hidden layer widths of the actor and of each Q network (standard SAC: 256, 256)."""
    gamma: float = 0.99
    """Discount factor (standard SAC)."""
    alpha_init: float = 1.0
    """Initial entropy temperature (TorchRL default)."""
    target_entropy: float | None = None
    """Entropy target; None means -action_dim (standard SAC)."""
    num_qvalue_nets: int = 2
    """Number of Q networks (clipped double Q)."""
    critic_layer_norm: bool = True
    """LayerNorm after each hidden layer of the Q networks (RLPD, Ball et al. 2023: bounds Q off the data; the
    paper does not say; measured in benchmarks/results/informative_state/)."""
    fused_loss: bool = True
    """SAC terms with the critics batched into single matrix products (``FusedSACLoss``, same values as TorchRL's
    ``SACLoss``); false runs TorchRL's own ``SACLoss`` code."""

    def __post_init__(self) -> None:
        sizes = list(self.hidden_sizes)
        _require(len(sizes) >= 1 and all(isinstance(s, int) and s >= 1 for s in sizes), "agent.hidden_sizes",
                 sizes, "a non-empty list of positive integers")
        _require(0.0 < self.gamma < 1.0, "agent.gamma", self.gamma, "a number in (0, 1)")
        _require(self.alpha_init > 0, "agent.alpha_init", self.alpha_init, "a number > 0")
        _positive_int("agent.num_qvalue_nets", self.num_qvalue_nets)
        _require(isinstance(self.critic_layer_norm, bool), "agent.critic_layer_norm", self.critic_layer_norm,
                 "true or false")
        _require(isinstance(self.fused_loss, bool), "agent.fused_loss", self.fused_loss, "true or false")


@dataclass
class CollectorSection:
    """``torchrl.collectors.Collector`` settings."""

    frames_per_batch: int = 16
    """Env steps per collection (all cells together); a multiple of env.num_envs, at least two steps per cell."""
    init_random_frames: int = 2000
    """Uniformly random actions for the first frames (standard SAC warm-up, scaled to 200k steps)."""

    def __post_init__(self) -> None:
        _positive_int("collector.frames_per_batch", self.frames_per_batch)
        _positive_int("collector.init_random_frames", self.init_random_frames, minimum=0)


@dataclass
class ReplayBufferSection:
    """Replay buffer (``TensorDictReplayBuffer`` on ``LazyTensorStorage``)."""

    size: int = 200_000
    """Capacity in transitions (the whole 200k-step run)."""
    batch_size: int = 256
    """Transitions per SAC update (standard SAC)."""

    def __post_init__(self) -> None:
        _positive_int("replay_buffer.size", self.size)
        _positive_int("replay_buffer.batch_size", self.batch_size)


@dataclass
class OptimSection:
    """Optimisation of the SAC losses."""

    lr: float = 3e-4
    """Adam learning rate of actor, critics and temperature (standard SAC)."""
    utd_ratio: float = 1.0
    """Gradient updates per collected env step (update-to-data ratio)."""
    target_update_polyak: float = 0.995
    """Polyak factor of the target Q networks (tau = 0.005, standard SAC)."""
    max_grad_norm: float = 10.0
    """Gradient-norm clip of each update."""
    grad_clip: str = "per_optimizer"
    """'per_optimizer': actor, critics and temperature each clipped by their own norm; 'joint': one norm over all,
    so that large critic gradients also shrink the actor's step (the paper does not say)."""
    fused_adam: bool = True
    """torch's single-kernel Adam (``fused=True``; equal to the default Adam to float rounding); false: foreach Adam."""

    def __post_init__(self) -> None:
        _require(self.lr > 0, "optim.lr", self.lr, "a number > 0")
        _require(self.utd_ratio > 0, "optim.utd_ratio", self.utd_ratio, "a number > 0")
        _require(0.0 < self.target_update_polyak < 1.0, "optim.target_update_polyak", self.target_update_polyak,
                 "a number in (0, 1)")
        _require(self.max_grad_norm > 0, "optim.max_grad_norm", self.max_grad_norm, "a number > 0")
        _require(self.grad_clip in GRAD_CLIPS, "optim.grad_clip", self.grad_clip, " or ".join(GRAD_CLIPS))
        _require(isinstance(self.fused_adam, bool), "optim.fused_adam", self.fused_adam, "true or false")


@dataclass
class WandbSection:
    """Weights & Biases logging."""

    mode: str = "offline"
    """'offline' (default: files only, no key or network), 'online' or 'disabled'."""
    project: str = "rus_coach"
    """Project name."""

    def __post_init__(self) -> None:
        _require(self.mode in ("offline", "online", "disabled"), "logger.wandb.mode", self.mode,
                 "one of ['offline', 'online', 'disabled']")


@dataclass
class LoggerSection:
    """Logging, evaluation and checkpoint cadence."""

    log_every: int = 500
    """Env steps between CSV rows."""
    checkpoint_every: int = 5000
    """Env steps between checkpoints (always one at the end)."""
    tensorboard: bool = False
    """Also write TensorBoard scalars (needs the tensorboard package)."""
    video: bool = True
    """Write an evaluation video at the end of the run."""
    eval_trials: int = 10
    """Trials of the final evaluation on each phantom (paper: 10)."""
    wandb: WandbSection = field(default_factory=WandbSection)
    """Weights & Biases settings."""

    def __post_init__(self) -> None:
        _positive_int("logger.log_every", self.log_every)
        _positive_int("logger.checkpoint_every", self.checkpoint_every)
        _positive_int("logger.eval_trials", self.eval_trials)
        if isinstance(self.wandb, dict):
            self.wandb = WandbSection(**self.wandb)


@dataclass
class ScheduleSection:
    """Coaching (selected with ``+schedule=none|every_5k|every_10k|every_20k``)."""

    every: int = 0
    """Env steps between coaching sessions; 0 means no coaching (eq. 2 only)."""
    max_corrections: int = 8
    """Corrections per session at most (the coach stops earlier once q >= 4 is reached)."""
    mu: float = 1.0
    """Deformation scale mu of Pi^c = Pi^r + mu Pi^o(a^c)."""
    kl_coef: float = 1.0
    """Weight lambda of the KL term towards the approximate expert policy."""
    coach_updates: int = 2
    """Coaching gradient steps on the coach buffer per collection, once it holds data."""
    coach_step: str = "sac"
    """What a coaching gradient step on an R^c batch trains: 'sac' (critics, actor, temperature and the KL) or
    'actor_only' (the actor's SAC term and the KL; the coached transitions also go into R, where the critics
    learn them with the rest) or 'mixed' (no separate coaching steps: ``coach_rows`` rows of R^c join every
    regular SAC batch, the KL on those rows; ``coach_updates`` and ``coach_batch_size`` are then unused)."""
    coach_rows: int = 16
    """R^c rows appended to each SAC batch under ``coach_step=mixed`` (16 per 256 of R: the share of coach rows
    in what the default 'sac' form updates on, 2 x 128 per 16 x 256)."""
    coach_batch_size: int = 128
    """Transitions per coaching gradient step."""
    coach_buffer_size: int = 20000
    """Capacity of the coach replay buffer R^c."""
    expert_fit_steps: int = 200
    """Maximum-likelihood steps of the approximate expert policy after each session."""
    kl_states: str = "coach"
    """Where the KL pull applies: 'coach' (rows from R^c, in the coaching gradient steps) or 'all' (every row of
    every SAC update once coaching has started, R included)."""
    cache_coach_reward: bool = True
    """Keep r_c of every transition in R (recomputed after each session, when the coach-state bank changes) instead
    of computing it on each sampled batch: the same values to float rounding, faster (docs/performance.md)."""
    coach_states: str = "desired"
    """Coach states r_c rewards nearness to: 'desired' (the best images of each preferred segment, kernel width in
    coached steps) or 'preferred' (every state of the segments, width = their spread; the first version)."""
    coach_reward_width: float = 1.0
    """Kernel width of r_c in units of its reference distance (one coached step for 'desired')."""
    reward_weights: str = "anchored"
    """Eq. (6) weights: 'anchored' (w_u = 1, w_c and w_Pi learnt in (0, max_aux_weight)) or 'mean_one' (all three
    learnt, mean 1; the first version)."""
    max_aux_weight: float = 0.2
    """Upper bound of w_c and w_Pi under 'anchored' (0.2 = one rating step of eq. 2, a "small" reward)."""
    expert_action_edge: float = ACTION_EDGE
    """Coach actions are clamped to +-edge before the expert's maximum-likelihood fit (default: just inside the
    bounds, where a tanh-Normal's density is finite; smaller keeps the expert's means off the bounds)."""
    expert_min_scale: float = 0.3
    """Floor on the approximate expert's pre-tanh standard deviation (MLE on a few coached steps collapses it)."""
    noise: float = 0.1
    """Synthetic coach: relative noise of its corrections."""
    bias: float = 0.0
    """Synthetic coach: constant bias (fraction of each component's half-range)."""
    max_magnitude: float = 1.0
    """Synthetic coach: largest correction per component (fraction of its half-range)."""
    reaction_delay: int = 1
    """Synthetic coach: steps between noticing and correcting."""

    def __post_init__(self) -> None:
        _positive_int("schedule.every", self.every, minimum=0)
        _positive_int("schedule.max_corrections", self.max_corrections)
        _require(self.mu > 0, "schedule.mu", self.mu, "a number > 0")
        _require(self.kl_coef >= 0, "schedule.kl_coef", self.kl_coef, "a number >= 0")
        _positive_int("schedule.coach_updates", self.coach_updates, minimum=0)
        _positive_int("schedule.coach_batch_size", self.coach_batch_size)
        _positive_int("schedule.coach_buffer_size", self.coach_buffer_size)
        _positive_int("schedule.expert_fit_steps", self.expert_fit_steps)
        _require(self.kl_states in ("coach", "all"), "schedule.kl_states", self.kl_states, "'coach' or 'all'")
        _require(isinstance(self.cache_coach_reward, bool), "schedule.cache_coach_reward", self.cache_coach_reward,
                 "true or false")
        _require(self.coach_step in COACH_STEPS, "schedule.coach_step", self.coach_step, f"one of {list(COACH_STEPS)}")
        _positive_int("schedule.coach_rows", self.coach_rows)
        _require(self.coach_states in BANK_STATES, "schedule.coach_states", self.coach_states,
                 f"one of {list(BANK_STATES)}")
        _require(isinstance(self.coach_reward_width, (int, float)) and self.coach_reward_width > 0,
                 "schedule.coach_reward_width", self.coach_reward_width, "a number > 0")
        _require(self.reward_weights in WEIGHTINGS, "schedule.reward_weights", self.reward_weights,
                 f"one of {list(WEIGHTINGS)}")
        _require(isinstance(self.max_aux_weight, (int, float)) and self.max_aux_weight > 0,
                 "schedule.max_aux_weight", self.max_aux_weight, "a number > 0")
        _require(isinstance(self.expert_action_edge, (int, float)) and 0 < self.expert_action_edge < 1,
                 "schedule.expert_action_edge", self.expert_action_edge, "a number in (0, 1)")
        _require(isinstance(self.expert_min_scale, (int, float)) and self.expert_min_scale > 0,
                 "schedule.expert_min_scale", self.expert_min_scale, "a number > 0")
        _require(self.noise >= 0 and self.max_magnitude > 0, "schedule.noise/max_magnitude",
                 (self.noise, self.max_magnitude), "noise >= 0 and max_magnitude > 0")
        _positive_int("schedule.reaction_delay", self.reaction_delay, minimum=0)


@dataclass
class TrainConfig:
    """A training run of SAC (with coaching when a schedule is selected)."""

    total_steps: int = 200_000
    """Env steps to train for (paper: 200k)."""
    seed: int = 0
    """Seed of everything: env starts, network init, exploration, replay sampling."""
    resume: str | None = None
    """Run directory of a killed run to continue (its config is reused), or 'auto': continue
    this run's own directory if it holds a checkpoint, skip it if it finished (sweeps rerun safely)."""
    device: str = "cpu"
    """Torch device of the networks."""
    num_threads: int | None = None
    """CPU threads of torch and numba for this run (None: the cores the machine's load leaves free, see
    rus_coach/threads.py; 1 for parallel sweep jobs)."""
    eval_seed: int = EVAL_SEED
    """Seed of the evaluation's initial poses: the same for every policy."""
    env: EnvSection = field(default_factory=EnvSection)
    agent: AgentSection = field(default_factory=AgentSection)
    collector: CollectorSection = field(default_factory=CollectorSection)
    replay_buffer: ReplayBufferSection = field(default_factory=ReplayBufferSection)
    optim: OptimSection = field(default_factory=OptimSection)
    logger: LoggerSection = field(default_factory=LoggerSection)
    schedule: ScheduleSection | None = field(default_factory=ScheduleSection)
    """Coaching schedule (``+schedule=...``); ``every=0`` (the default) or None means no coaching. A default
    section rather than None, so that ``schedule.*`` overrides also apply when a multirun sweeps ``+schedule``."""

    def __post_init__(self) -> None:
        _positive_int("total_steps", self.total_steps)
        _require(isinstance(self.seed, int) and not isinstance(self.seed, bool), "seed", self.seed, "an integer")
        if self.num_threads is not None:
            _positive_int("num_threads", self.num_threads)
        # torchrl 0.15's Collector dies with SIGFPE when each cell contributes a single step per batch
        _require(self.collector.frames_per_batch % self.env.num_envs == 0
                 and self.collector.frames_per_batch >= 2 * self.env.num_envs, "collector.frames_per_batch",
                 self.collector.frames_per_batch,
                 f"a multiple of env.num_envs={self.env.num_envs} and at least {2 * self.env.num_envs}")
        _require(self.total_steps >= self.collector.frames_per_batch, "total_steps", self.total_steps,
                 f">= collector.frames_per_batch={self.collector.frames_per_batch}")


FIRST_VERSION_SCHEDULE = {"coach_states": "preferred", "reward_weights": "mean_one"}
"""Schedule fields added after the first coaching version, with the values such checkpoints were trained with."""


def saved_config(payload: dict):
    """The validated :class:`~rus_coach.config.TrainConfig` a checkpoint was trained with.

    A checkpoint from before a schedule field existed gets the value it was trained with, not
    today's default, so that resuming it continues the same run.
    """
    config = dict(payload["config"])
    schedule = config.get("schedule")
    if isinstance(schedule, dict) and schedule.get("every"):
        config["schedule"] = {**FIRST_VERSION_SCHEDULE, **schedule}
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(TrainConfig), config))


def register_configs() -> None:
    """Register the schemas in Hydra's ConfigStore (the yaml files under conf/ build on them)."""
    store = ConfigStore.instance()
    store.store(name="train_schema", node=TrainConfig)
    store.store(group="env", name="schema", node=EnvSection)
    store.store(group="agent", name="schema", node=AgentSection)
    store.store(group="collector", name="schema", node=CollectorSection)
    store.store(group="replay_buffer", name="schema", node=ReplayBufferSection)
    store.store(group="optim", name="schema", node=OptimSection)
    store.store(group="logger", name="schema", node=LoggerSection)
    store.store(group="schedule", name="schema", node=ScheduleSection)
