"""Structured configs of ``python -m rus_coach.train`` (registered in Hydra's ConfigStore).

Every field has a one-line doc and every section validates itself in
``__post_init__``, which ``OmegaConf.to_object`` runs before any work starts: a
bad value stops the run with one message naming the key, the value and what
is allowed. Defaults follow the paper where it gives them (200k env steps,
50-step episodes, random initial pose, eta = 10) and standard SAC values where
it does not (Haarnoja et al. 2018; TorchRL's sota-implementations/sac).
"""

from __future__ import annotations

import ast
import dataclasses
import difflib
import importlib.util
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from rus_coach.coaching.config import CoachingConfig
from rus_coach.sim.ground_truth import Q_MAX
from rus_coach.sim.phantoms import PHANTOMS
from rus_coach.quality import REWARD_SOURCES, STATES
from rus_coach.cli.validation import ConfigError, boolean, positive_int, require, seed
from rus_coach.coaching.replay_coach import check_schedule, logged_run_config, session_steps


GRAD_CLIPS = ("joint", "per_optimizer")
"""How ``optim.max_grad_norm`` applies: one norm over all SAC parameters, or one per optimiser."""
EVAL_SEED = 2024
"""Seed of the evaluation's initial poses while developing (final comparisons pre-register their own)."""
CURVE_SEED = 2025
"""Seed of the learning-speed evaluations' initial poses during training (``logger.curve_seed``)."""
__all__ = [
    "EVAL_SEED",
    "ConfigError",
    "TrainConfig",
    "register_configs",
    "run_warnings",
    "saved_config",
    "train_config",
]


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
        require(self.phantom in PHANTOMS, "env.phantom", self.phantom, f"one of {sorted(PHANTOMS)}")
        positive_int("env.num_envs", self.num_envs)
        require(self.state in STATES, "env.state", self.state, f"one of {list(STATES)}")
        require(
            self.reward_source in REWARD_SOURCES,
            "env.reward_source",
            self.reward_source,
            f"one of {list(REWARD_SOURCES)}",
        )
        positive_int("env.max_episode_steps", self.max_episode_steps)
        require(isinstance(self.eta, (int, float)) and self.eta >= 0, "env.eta", self.eta, "a number >= 0")
        require(
            self.terminate_quality is None
            or (isinstance(self.terminate_quality, int) and 1 <= self.terminate_quality <= Q_MAX),
            "env.terminate_quality",
            self.terminate_quality,
            f"null or an integer rating in 1..{Q_MAX}",
        )


NETWORK_SECTIONS = ("actor", "critic")
"""The ``agent`` sections that name a network by ``_target_``."""


def defined_names(module: str) -> set[str] | None:
    """The names a module's source defines or imports at its top level, read without running it (None where its
    source cannot be found: a compiled or a frozen module)."""
    spec = importlib.util.find_spec(module)
    if spec is None:
        raise ModuleNotFoundError(f"no module named {module!r}")
    if not (spec.origin and spec.origin.endswith(".py")):
        return None
    names = set()
    for node in ast.parse(Path(spec.origin).read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((alias.asname or alias.name).split(".")[0] for alias in node.names)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(target.id for target in targets if isinstance(target, ast.Name))
    return names


def network_section(key: str, section) -> None:
    """Check an ``agent.actor`` / ``agent.critic`` section: a dict whose ``_target_`` names a factory or class that
    its module defines. The module is found and read, not run (a config never runs code); the network is built,
    and its module imported, when the run starts."""
    require(
        isinstance(section, dict) and isinstance(section.get("_target_"), str) and "." in section["_target_"],
        key,
        section,
        "a mapping with a '_target_' naming a factory or class as module.name (and its keyword arguments)",
    )
    module, name = section["_target_"].rsplit(".", 1)
    try:
        names = defined_names(module)
    except (ImportError, SyntaxError, OSError, ValueError) as error:  # the reason, in one line
        raise ConfigError(f"{key}._target_={section['_target_']!r}: {str(error).splitlines()[0]}") from None
    require(
        names is None or name in names,
        f"{key}._target_",
        section["_target_"],
        f"a name that module {module} defines (it has no {name!r})",
    )


@dataclass
class AgentSection:
    """SAC actor and critics."""

    actor: dict[str, Any] = field(
        default_factory=lambda: {"_target_": "rus_coach.networks.tanh_normal_actor", "hidden_sizes": [256, 256]}
    )
    """The actor: ``_target_`` (a factory called with ``action_spec`` and this section's other keys) and its
    arguments (rus_coach/networks.py; default: a 256-256 ReLU MLP to a tanh-Normal, standard SAC)."""
    critic: dict[str, Any] = field(
        default_factory=lambda: {
            "_target_": "rus_coach.networks.mlp_critic",
            "hidden_sizes": [256, 256],
            "layer_norm": True,
        }
    )
    """Each Q network: ``_target_`` and its arguments (default: a 256-256 ReLU MLP with LayerNorm, as in RLPD:
    bounds Q off the data; the paper does not say; measured in benchmarks/results/informative_state/)."""
    gamma: float = 0.99
    """Discount factor (standard SAC)."""
    alpha_init: float = 1.0
    """Initial entropy temperature (TorchRL default)."""
    target_entropy: float | None = None
    """Entropy target; None means -action_dim (standard SAC)."""
    num_qvalue_nets: int = 2
    """Number of Q networks (clipped double Q)."""

    @classmethod
    def of_widths(cls, *hidden: int, layer_norm: bool = True, **fields) -> "AgentSection":
        """The section with the default networks at ``hidden`` widths (small networks for tests and examples)."""
        defaults = cls()  # one default section (each validates its networks' modules)
        return cls(
            actor={**defaults.actor, "hidden_sizes": list(hidden)},
            critic={**defaults.critic, "hidden_sizes": list(hidden), "layer_norm": layer_norm},
            **fields,
        )

    def __post_init__(self) -> None:
        for name in NETWORK_SECTIONS:
            network_section(f"agent.{name}", getattr(self, name))
        require(0.0 < self.gamma < 1.0, "agent.gamma", self.gamma, "a number in (0, 1)")
        require(self.alpha_init > 0, "agent.alpha_init", self.alpha_init, "a number > 0")
        positive_int("agent.num_qvalue_nets", self.num_qvalue_nets)


@dataclass
class CollectorSection:
    """``torchrl.collectors.Collector`` settings."""

    frames_per_batch: int = 16
    """Env steps per collection (all cells together); a multiple of env.num_envs, at least two steps per cell."""
    init_random_frames: int = 2000
    """Uniformly random actions for the first frames (standard SAC warm-up, scaled to 200k steps)."""

    def __post_init__(self) -> None:
        positive_int("collector.frames_per_batch", self.frames_per_batch)
        positive_int("collector.init_random_frames", self.init_random_frames, minimum=0)


@dataclass
class ReplayBufferSection:
    """Replay buffer (``TensorDictReplayBuffer`` on a ``LazyTensorStorage``:
    ``rus_coach.storage.replay_storage.GatherStorage``)."""

    size: int = 200_000
    """Capacity in transitions (the whole 200k-step run)."""
    batch_size: int = 256
    """Transitions per SAC update (standard SAC)."""

    def __post_init__(self) -> None:
        positive_int("replay_buffer.size", self.size)
        positive_int("replay_buffer.batch_size", self.batch_size)


@dataclass
class OptimSection:
    """Optimisation of the SAC losses."""

    lr: float = 3e-4
    """Adam learning rate of actor, critics and temperature (standard SAC)."""
    utd_ratio: float = 1.0
    """Gradient updates per collected env step (update-to-data ratio): each collection of
    collector.frames_per_batch steps gets round(utd_ratio x frames_per_batch) updates, so at least
    1/frames_per_batch (smaller values are refused; one that rounds is said before the run starts)."""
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
        require(self.lr > 0, "optim.lr", self.lr, "a number > 0")
        require(self.utd_ratio > 0, "optim.utd_ratio", self.utd_ratio, "a number > 0")
        require(
            0.0 < self.target_update_polyak < 1.0,
            "optim.target_update_polyak",
            self.target_update_polyak,
            "a number in (0, 1)",
        )
        require(self.max_grad_norm > 0, "optim.max_grad_norm", self.max_grad_norm, "a number > 0")
        require(self.grad_clip in GRAD_CLIPS, "optim.grad_clip", self.grad_clip, " or ".join(GRAD_CLIPS))
        boolean("optim.fused_adam", self.fused_adam)


@dataclass
class WandbSection:
    """Weights & Biases logging."""

    mode: str = "offline"
    """'offline' (default: files only, no key or network), 'online' or 'disabled'."""
    project: str = "rus_coach"
    """Project name."""

    def __post_init__(self) -> None:
        require(
            self.mode in ("offline", "online", "disabled"),
            "logger.wandb.mode",
            self.mode,
            "one of ['offline', 'online', 'disabled']",
        )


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
    eval_references: bool = True
    """Also evaluate the scripted sonographer and random actions under the same protocol (the report's
    ceiling and floor rows)."""
    eval_every: int = 2500
    """Env steps between the learning-speed evaluations during training (``eval_curve.csv``: the protocol on the
    training phantom at step 0, every ``eval_every`` steps and at the end; 0: none)."""
    curve_trials: int = 10
    """Trials of each learning-speed evaluation (50 steps each, as the final protocol)."""
    curve_seed: int = CURVE_SEED
    """Seed of the learning-speed evaluations' initial poses: never the final evaluation's ``eval_seed``
    (0..2**32 - 1)."""
    compare_to: str | None = None
    """A finished run whose learning-speed curve the report draws beside this run's (its folder, or
    ``RECORD/runs/<arm>/seed<k>`` of a packed record), recorded with this run's seed, phantom, curve seed and
    curve trials (``make demo``: the uncoached run of the demo's seed); None: none."""
    wandb: WandbSection = field(default_factory=WandbSection)
    """Weights & Biases settings."""

    def __post_init__(self) -> None:
        positive_int("logger.log_every", self.log_every)
        positive_int("logger.checkpoint_every", self.checkpoint_every)
        positive_int("logger.eval_trials", self.eval_trials)
        boolean("logger.eval_references", self.eval_references)
        positive_int("logger.eval_every", self.eval_every, minimum=0)
        positive_int("logger.curve_trials", self.curve_trials)
        seed("logger.curve_seed", self.curve_seed)
        if isinstance(self.wandb, dict):
            self.wandb = WandbSection(**self.wandb)


@dataclass
class TrainConfig:
    """A training run of SAC (with coaching when ``coaching.every`` > 0)."""

    total_steps: int = 200_000
    """Env steps to train for (paper: 200k)."""
    seed: int = 0
    """Seed of everything: env starts, network init, exploration, replay sampling (0..2**32 - 1)."""
    resume: str | None = None
    """Run directory of a killed run to continue (its config is reused), or 'auto': continue
    this run's own directory if it holds a checkpoint, skip it if it finished (sweeps rerun safely)."""
    resume_other_commit: bool = False
    """Let ``resume`` (auto or a run folder) continue a run last trained under another git commit (refused
    otherwise; never refused where either commit is unknown; uncommitted changes are warned of, not refused)."""
    device: str = "cpu"
    """Torch device of the networks: one this torch has (cpu, cuda, cuda:N, mps), checked before any work."""
    num_threads: int | None = None
    """CPU threads of torch and numba for this run (None: the cores the machine's load leaves free, see
    rus_coach/runtime/threads.py; 1 for parallel sweep jobs)."""
    eval_seed: int = EVAL_SEED
    """Seed of the evaluation's initial poses: the same for every policy (0..2**32 - 1)."""
    env: EnvSection = field(default_factory=EnvSection)
    agent: AgentSection = field(default_factory=AgentSection)
    collector: CollectorSection = field(default_factory=CollectorSection)
    replay_buffer: ReplayBufferSection = field(default_factory=ReplayBufferSection)
    optim: OptimSection = field(default_factory=OptimSection)
    logger: LoggerSection = field(default_factory=LoggerSection)
    coaching: CoachingConfig = field(default_factory=CoachingConfig)
    """Coaching: a recipe (``coaching=paper|mixed_rows``, conf/coaching/) and how often (``+schedule=every_10k``
    sets ``coaching.every``; 0, the default, means no coaching)."""

    def __post_init__(self) -> None:
        positive_int("total_steps", self.total_steps)
        seed("seed", self.seed)
        seed("eval_seed", self.eval_seed)
        # the final evaluation's initial poses are never seen while training (issue 40: the curve has its own)
        require(
            self.logger.eval_every == 0 or self.logger.curve_seed != self.eval_seed,
            "logger.curve_seed",
            self.logger.curve_seed,
            f"a seed other than eval_seed={self.eval_seed} (the final evaluation's), or logger.eval_every=0",
        )
        boolean("resume_other_commit", self.resume_other_commit)
        if self.num_threads is not None:
            positive_int("num_threads", self.num_threads)
        # torchrl 0.15's Collector dies with SIGFPE when each cell contributes a single step per batch
        require(
            self.collector.frames_per_batch % self.env.num_envs == 0
            and self.collector.frames_per_batch >= 2 * self.env.num_envs,
            "collector.frames_per_batch",
            self.collector.frames_per_batch,
            f"a multiple of env.num_envs={self.env.num_envs} and at least {2 * self.env.num_envs}",
        )
        require(
            self.total_steps >= self.collector.frames_per_batch,
            "total_steps",
            self.total_steps,
            f">= collector.frames_per_batch={self.collector.frames_per_batch}",
        )
        batch = self.collector.frames_per_batch
        require(
            self.optim.utd_ratio * batch >= 1 - 1e-9,  # Run.updates_per: round(utd_ratio x frames) per collection
            "optim.utd_ratio",
            self.optim.utd_ratio,
            f">= 1/collector.frames_per_batch = {1 / batch:g}: at least one update per collection of {batch} "
            "env steps (each gets round(utd_ratio x frames_per_batch) updates)",
        )
        update = self.coaching.update
        if update.mode == "mixed" and update.replace_rows:
            require(
                update.rows < self.replay_buffer.batch_size,
                "coaching.update.rows",
                update.rows,
                f"< replay_buffer.batch_size={self.replay_buffer.batch_size} with coaching.update.replace_rows=true "
                "(R^c's rows replace as many of R's in each SAC batch)",
            )
        if self.coaching.coach.kind == "replay":  # the logged sessions must be sessions of this run
            check_schedule(
                self.coaching.coach.path,
                session_steps(self.coaching.every, batch, self.total_steps),
                schedule=f"coaching.every={self.coaching.every}, collector.frames_per_batch={batch}, "
                f"total_steps={self.total_steps}",
                seed=self.seed,
                max_corrections=self.coaching.coach.max_corrections,
                trajectory_steps=self.env.max_episode_steps,
            )


def check_compared_run(cfg: TrainConfig) -> None:
    """``logger.compare_to`` must be a run with learning-speed evaluations made as this run's are (the same seed,
    phantom, curve seed and trials): its curve is drawn beside this run's, step for step."""
    from rus_coach.analysis import records
    from rus_coach.analysis.learning_speed import figures

    path = cfg.logger.compare_to
    allowed = "a finished run's folder (or RECORD/runs/<arm>/seed<k> of a packed record) with eval_curve.csv"
    require(cfg.logger.eval_every > 0, "logger.compare_to", path, "None unless logger.eval_every > 0 (no curve)")
    run = records.run_at(path)
    try:
        figures(records.eval_curve(run))
        other = records.config(run)
    except (ValueError, KeyError, FileNotFoundError) as error:
        require(False, "logger.compare_to", path, f"{allowed} and its config.yaml ({error})")
    pairs = {
        "seed": (cfg.seed, other.get("seed")),
        "env.phantom": (cfg.env.phantom, other.get("env", {}).get("phantom")),
        "logger.curve_seed": (cfg.logger.curve_seed, other.get("logger", {}).get("curve_seed")),
        "logger.curve_trials": (cfg.logger.curve_trials, other.get("logger", {}).get("curve_trials")),
    }
    differing = [f"{key}={theirs!r} there, {mine!r} here" for key, (mine, theirs) in pairs.items() if mine != theirs]
    require(not differing, "logger.compare_to", path, f"a run recorded as this one is ({'; '.join(differing)})")


def run_warnings(cfg: TrainConfig) -> list[str]:
    """Allowed settings under which a run does less than it seems to promise, one sentence each (said before any
    work: a run that cannot train should not look like a result)."""
    found = []
    if cfg.total_steps <= cfg.collector.init_random_frames:
        found.append(
            f"total_steps={cfg.total_steps} <= collector.init_random_frames="
            f"{cfg.collector.init_random_frames}: the whole run is random warm-up, no gradient update"
        )
    if cfg.coaching.every > cfg.total_steps:
        found.append(
            f"coaching.every={cfg.coaching.every} > total_steps={cfg.total_steps}: no coaching session will happen"
        )
    batch = cfg.collector.frames_per_batch
    if cfg.total_steps % batch:
        collected = -(-cfg.total_steps // batch) * batch
        found.append(
            f"total_steps={cfg.total_steps} is not a whole number of collections of "
            f"collector.frames_per_batch={batch}: the run collects {collected} env steps"
        )
    updates = round(cfg.optim.utd_ratio * batch)
    if abs(updates / batch - cfg.optim.utd_ratio) > 1e-9 * cfg.optim.utd_ratio:
        found.append(
            f"optim.utd_ratio={cfg.optim.utd_ratio} makes round({cfg.optim.utd_ratio} x collector.frames_per_batch="
            f"{batch}) = {updates} updates per collection: an update-to-data ratio of {updates / batch:g}"
        )
    update = cfg.coaching.update
    if cfg.coaching.every and update.mode == "sac" and update.steps == 0:
        found.append(
            "coaching.update.steps=0 under coaching.update.mode=sac: no coaching gradient step, so R^c and the KL "
            "of eq. (7) reach no update (coaching acts through eq. (6)'s reward weights only; "
            "coaching.update.mode=mixed puts R^c rows into the SAC batches)"
        )
    coach = cfg.coaching.coach
    if cfg.coaching.every and coach.kind == "replay" and logged_run_config(coach.path) is None:
        found.append(
            f"coaching.coach.path={coach.path!r} is not a run folder's corrections.jsonl beside its config.yaml: "
            "the seed it was logged under cannot be checked (a replay under another seed parts from it)"
        )
    return found


def unknown_keys(node, cls: type | None = None, prefix: str = "") -> None:
    """Refuse a key that is not a field of its structured section (``+agent.hiddn_sizes=[3]``: Hydra adds it,
    and ``OmegaConf.to_object`` would set it as an attribute nothing reads). ``node``: the composed config (a
    ``DictConfig``); the free-form sections (``agent.actor``, ``agent.critic``) take any key."""
    from omegaconf import DictConfig

    cls = cls or TrainConfig
    fields, hints = [f.name for f in dataclasses.fields(cls)], typing.get_type_hints(cls)
    for key in node.keys():
        if key not in fields:
            close = difflib.get_close_matches(str(key), fields, n=1)
            raise ConfigError(
                f"{prefix}{key}={OmegaConf.to_container(node, resolve=False)[key]!r} is not allowed: "
                f"{prefix[:-1] or 'the training config'} has no key {key!r}"
                + (f" (did you mean {prefix}{close[0]}?)" if close else "")
                + f"; its keys: {', '.join(fields)}"
            )
        if dataclasses.is_dataclass(hints[key]) and isinstance(node._get_node(key), DictConfig):
            unknown_keys(node[key], hints[key], f"{prefix}{key}.")


def train_config(raw) -> TrainConfig:
    """The validated :class:`TrainConfig` of a composed config (Hydra's ``raw``): unknown keys refused, then
    every section's own checks (``OmegaConf.to_object`` runs their ``__post_init__``)."""
    unknown_keys(raw)
    cfg = OmegaConf.to_object(raw)
    if cfg.logger.compare_to is not None:  # at a run's start only: a saved config is not held to its record's place
        check_compared_run(cfg)
    return cfg


PILOT_RECORDS_TAG = "pilot-50k-records"
"""Git tag of the version (commit aa36bcc) that recorded the coaching pilots, with the options they found to be
faults (``schedule.coach_states=preferred`` and the like)."""


def saved_config(payload: dict) -> TrainConfig:
    """The validated :class:`TrainConfig` a checkpoint was trained with.

    Checkpoints written before the ``coaching`` section have a ``schedule`` section instead: an uncoached
    one (``every`` 0) holds nothing coaching needs and is dropped; a coached one stops with an error naming
    the versions that read it.
    """
    config = dict(payload["config"])
    schedule = config.pop("schedule", None)
    if schedule and schedule.get("every"):
        raise ConfigError(
            f"schedule={schedule} is not allowed: this checkpoint was coached under the 'schedule' "
            f"section of commit 4f627d8 and earlier; read it with that version (the pilot runs: git "
            f"checkout {PILOT_RECORDS_TAG}), or retrain with coaching.* (conf/coaching/)"
        )
    merged = OmegaConf.merge(OmegaConf.structured(TrainConfig), config)
    for name in NETWORK_SECTIONS:  # a network's arguments are its own: the saved section replaces the default's
        if name in config.get("agent", {}):
            merged.agent[name] = config["agent"][name]
    return OmegaConf.to_object(merged)


def register_configs() -> None:
    """Register the schema of ``python -m rus_coach.train`` in Hydra's ConfigStore (conf/train.yaml builds on it).

    Only the primary config: it types every section, so the group options under conf/ (env=p0, coaching=paper,
    ...) are checked against it when merged, and a group entry of a section's own would only show up as one
    more choice (``env=schema``) in Hydra's list of options."""
    ConfigStore.instance().store(name="train_schema", node=TrainConfig)
