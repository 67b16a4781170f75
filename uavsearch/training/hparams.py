"""Hyperparameters: ``hparams/<algo>.yml`` -> a typed dataclass -> the SB3 constructor's keyword arguments.

A file is keyed by scenario name, in rl-baselines3-zoo's style, with a ``default`` entry that every scenario entry
merges into; values are plain YAML (no Python strings evaluated). Timesteps count agent-steps, as SB3 does on the
VecEnv of agent rows: one step of one game copy is ``n_agents`` timesteps.
Defaults are the paper's Table 7: learning rate 0.001 (actor and critic), replay buffer 100,000, minibatch 256,
discount 0.95, soft update 0.001, Adam.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from uavsearch.config import ConfigError, from_dict, merge, read_yaml

HPARAMS_DIR = Path(__file__).resolve().parents[2] / "hparams"
ACTIVATIONS = ("relu", "tanh", "elu")
MAX_LAYER_WIDTH = 65_536  # units of one hidden layer


@dataclass(frozen=True)
class PolicyConfig:
    # hidden layers of the actor and of each critic, each of 1 to MAX_LAYER_WIDTH units (torch refuses 0 or fewer)
    net_arch: tuple[int, ...] = field(default=(256, 256), metadata={"range": (1, MAX_LAYER_WIDTH)})
    activation: Literal["relu", "tanh", "elu"] = "relu"
    # > 0: the actor's pre-squash mean is advice_gain x the observation's advice + the network (sac, madsac; needs
    # env_kwargs.obs_advice: true); see uavsearch.algos.advice
    advice_gain: float = field(default=0.0, metadata={"range": (0.0, None)})

    def to_kwargs(self) -> dict:
        import torch.nn as nn

        return {"net_arch": list(self.net_arch),
                "activation_fn": {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}[self.activation]}


@dataclass(frozen=True)
class OffPolicyConfig:
    """What SAC, MADSAC and MADDPG share."""

    n_timesteps: int = field(default=360_000, metadata={"range": (1, None)})  # default budget (agent-steps)
    n_envs: int = field(default=4, metadata={"range": (1, 256)})  # game copies
    learning_rate: float = field(default=1e-3, metadata={"range": (0.0, 1.0), "open": (True, False)})
    buffer_size: int = field(default=100_000, metadata={"range": (1, None)})
    batch_size: int = field(default=256, metadata={"range": (1, None)})
    gamma: float = field(default=0.95, metadata={"range": (0.0, 1.0)})
    tau: float = field(default=0.001, metadata={"range": (0.0, 1.0)})
    learning_starts: int = field(default=3000, metadata={"range": (0, None)})  # agent-steps before learning
    train_freq: int = field(default=1, metadata={"range": (1, None)})  # vec steps between updates
    gradient_steps: int = field(default=1, metadata={"range": (-1, None)})
    n_steps: int = field(default=1, metadata={"range": (1, None)})  # n-step returns (SB3's n_steps; 1 = one-step TD)
    # continuous: the relaxation of uavsearch.game.actions (a Box decoded to the nearest heading and the switches'
    # signs); discrete: the game's own MultiDiscrete actions, one categorical over the unit's joint own action
    # (DiscreteSAC, DiscreteMADSAC, DiscreteMADDPG in uavsearch.algos)
    action_mode: Literal["continuous", "discrete"] = "continuous"
    # discrete actions: the fraction of each agent's collection steps played uniformly at random instead of the
    # policy's draw, so that a switch the policy gave up (the helicopter's buoy) is still tried (see
    # uavsearch.algos.categorical.DiscreteActionSpaces)
    uniform_exploration: float = field(default=0.0, metadata={"range": (0.0, 1.0)})
    # mask the action dimensions an agent type does not use (a UAV's a3) out of the log-probability, the entropy
    # target and the critic's input
    mask_unused_actions: bool = True
    policy: PolicyConfig = PolicyConfig()
    env_kwargs: dict = field(default_factory=dict)  # scenario overrides (reward weights, sizes ...), validated there

    def sb3_kwargs(self) -> dict:
        kw = {"learning_rate": self.learning_rate, "buffer_size": self.buffer_size, "batch_size": self.batch_size,
              "gamma": self.gamma, "tau": self.tau, "learning_starts": self.learning_starts,
              "train_freq": self.train_freq, "gradient_steps": self.gradient_steps, "n_steps": self.n_steps,
              "policy_kwargs": self.policy.to_kwargs()}
        return {**kw, "uniform_exploration": self.uniform_exploration} if self.action_mode == "discrete" else kw


def _auto_init(text: str) -> float | None:
    """The initial temperature of SB3's ``ent_coef = "auto_<init>"``, or None when ``text`` is not of that form."""
    import math

    try:
        init = float(text.removeprefix("auto_")) if text.startswith("auto_") else None
    except ValueError:
        return None
    return init if init is not None and math.isfinite(init) and init > 0 else None


@dataclass(frozen=True)
class SACConfig(OffPolicyConfig):
    ent_coef: str | float = "auto"  # "auto", "auto_<init>" or a fixed float
    target_entropy: str | float = "auto"  # continuous actions: "auto" = -dim(A), or a number (nats)
    # discrete actions: the target entropy as a fraction of log |A_i|, the row's valid joint actions (log 16 for a
    # UAV, log 32 for the helicopter); see uavsearch.algos.madsac.discrete
    target_entropy_ratio: float = field(default=0.7, metadata={"range": (0.0, 1.0)})
    n_critics: int = field(default=2, metadata={"range": (1, 8)})  # Q networks, the min of which is the target (twin)
    # discrete actions: > 0 plays the deterministic policy (evaluation) from a Polyak average of the actor, moved
    # by this rate after each actor update; 0: the live actor plays (see uavsearch.algos.madsac.discrete)
    actor_average: float = field(default=0.0, metadata={"range": (0.0, 1.0), "open": (False, True)})

    def validate(self) -> None:
        for name in ("ent_coef", "target_entropy"):
            v = getattr(self, name)
            if isinstance(v, str) and not (v == "auto" or (name == "ent_coef" and _auto_init(v) is not None)):
                allowed = "'auto', 'auto_<init>' (init a number > 0)" if name == "ent_coef" else "'auto'"
                raise ConfigError(f"{type(self).__name__}.{name} = {v!r}; allowed: {allowed} or a number")
        if self.actor_average > 0 and self.action_mode != "discrete":
            raise ConfigError(f"{type(self).__name__}.actor_average = {self.actor_average} with action_mode "
                              f"{self.action_mode}; allowed: 0 (the averaged actor is built for discrete actions)")
        if isinstance(self.ent_coef, float) and self.ent_coef < 0:
            raise ConfigError(f"{type(self).__name__}.ent_coef = {self.ent_coef!r}; allowed: a number >= 0, 'auto' or "
                              "'auto_<init>'")

    def sb3_kwargs(self) -> dict:
        kw = super().sb3_kwargs()
        kw["policy_kwargs"] = {**kw["policy_kwargs"], "n_critics": self.n_critics}
        if self.action_mode == "discrete":
            return {**kw, "ent_coef": self.ent_coef, "target_entropy_ratio": self.target_entropy_ratio,
                    "actor_average": self.actor_average}
        return {**kw, "ent_coef": self.ent_coef, "target_entropy": self.target_entropy}


@dataclass(frozen=True)
class MADSACConfig(SACConfig):
    policy_delay: int = field(default=2, metadata={"range": (1, None)})  # actor and alpha update every k steps
    policy_gradient: Literal["joint", "own"] = "own"  # see uavsearch.algos.madsac.MADSAC
    # the critic's inputs besides the joint action: all agents' observations, the agent's own, or its own and state()
    # "privileged": its own observation and the privileged state (state() plus the UUV's truth; training only)
    critic_observes: Literal["joint", "own", "state", "privileged"] = "joint"
    actor_starts: int = field(default=0, metadata={"range": (0, None)})  # gradient steps of the critic alone first
    advice_weight: float = field(default=0.0, metadata={"range": (0.0, None)})  # penalty on leaving the advice
    advice_weight_per_agent: tuple[float, ...] = ()  # one per agent of a copy (e.g. [0.1, 0.1, 0]); overrides it

    def validate(self) -> None:
        super().validate()
        if self.action_mode == "discrete" and self.policy_gradient != "own":
            raise ConfigError(f"{type(self).__name__}.policy_gradient = {self.policy_gradient!r} with action_mode "
                              "discrete; allowed: 'own' (the actor's expectation is over its own action, the others' "
                              "from the buffer)")

    def sb3_kwargs(self) -> dict:
        kw = super().sb3_kwargs()
        kw["policy_kwargs"] = {**kw["policy_kwargs"], "critic_observes": self.critic_observes}
        return {**kw, "policy_delay": self.policy_delay, "policy_gradient": self.policy_gradient,
                "actor_starts": self.actor_starts,
                "advice_weight": list(self.advice_weight_per_agent) or self.advice_weight}


@dataclass(frozen=True)
class MADDPGConfig(OffPolicyConfig):
    # Gaussian std on continuous actions; discrete actions explore by sampling the categorical actor instead
    exploration_noise: float = field(default=0.1, metadata={"range": (0.0, None)})
    policy_delay: int = field(default=1, metadata={"range": (1, None)})
    # the critic's inputs besides the joint action, as MADSAC's (no "own": MADDPG's critic sees the joint view)
    critic_observes: Literal["joint", "state", "privileged"] = "joint"

    def sb3_kwargs(self) -> dict:
        kw = super().sb3_kwargs()
        kw["policy_kwargs"] = {**kw["policy_kwargs"], "critic_observes": self.critic_observes}
        return {**kw, "policy_delay": self.policy_delay}


@dataclass(frozen=True)
class DistillConfig:
    """``distill:`` in an IPPO / MAPPO hparams entry. ``teacher: none`` (the default) distills nothing."""

    teacher: Literal["none", "greedy", "rule", "rollout", "plan"] = "none"
    # the teacher team's constructor parameters (``uavsearch.teams.make_team``), e.g. {horizon: 40} for rollout
    teacher_kwargs: dict = field(default_factory=dict)
    rounds: int = field(default=4, metadata={"range": (1, None)})  # round 0 teacher plays, then DAgger rounds
    episodes: int = field(default=60, metadata={"range": (1, None)})  # team episodes per round
    epochs: int = field(default=30, metadata={"range": (1, None)})  # passes over all labelled data per round
    batch_size: int = field(default=512, metadata={"range": (1, None)})
    learning_rate: float = field(default=1e-3, metadata={"range": (0.0, 1.0), "open": (True, False)})
    value_timesteps: int = field(default=0, metadata={"range": (0, None)})  # agent-steps of value-only PPO after
    # during PPO, this weight x the distillation loss on the labelled states beside PPO's loss (0: PPO alone), on
    # batches of keep_batch_size states (uavsearch.training.distill.KeepTeacher)
    keep: float = field(default=0.0, metadata={"range": (0.0, None)})
    keep_batch_size: int = field(default=512, metadata={"range": (1, None)})
    # every keep_relabel_every rollouts (0: never) the learner plays keep_relabel_episodes episodes and the teacher
    # labels them, added to the kept states (DAgger during PPO)
    keep_relabel_every: int = field(default=0, metadata={"range": (0, None)})
    keep_relabel_episodes: int = field(default=4, metadata={"range": (1, None)})


@dataclass(frozen=True)
class PPOConfig:
    """IPPO: SB3's PPO, parameter shared; defaults from MAPPO's paper (Yu et al. 2022) where this game is silent."""

    n_timesteps: int = field(default=3_000_000, metadata={"range": (1, None)})  # agent-steps
    n_envs: int = field(default=8, metadata={"range": (1, 256)})  # game copies
    learning_rate: float = field(default=3e-4, metadata={"range": (0.0, 1.0), "open": (True, False)})
    n_steps: int = field(default=256, metadata={"range": (1, None)})  # vec steps per rollout (x rows = samples)
    # agent samples per minibatch; SB3 normalizes the advantages over one, and one sample has no spread to divide by
    batch_size: int = field(default=512, metadata={"range": (2, None)})
    n_epochs: int = field(default=5, metadata={"range": (1, None)})
    gamma: float = field(default=0.99, metadata={"range": (0.0, 1.0)})
    gae_lambda: float = field(default=0.95, metadata={"range": (0.0, 1.0)})
    clip_range: float = field(default=0.2, metadata={"range": (0.0, None), "open": (True, False)})
    ent_coef: float = field(default=0.005, metadata={"range": (0.0, None)})
    vf_coef: float = field(default=0.5, metadata={"range": (0.0, None)})
    max_grad_norm: float = field(default=0.5, metadata={"range": (0.0, None), "open": (True, False)})
    target_kl: float | None = None
    # continuous: the Gaussian on (cos, sin) of the heading and one dimension a switch (SB3's Box, as SAC's);
    # discrete: one categorical per action dimension (heading, switches; SB3's MultiDiscrete), so that a teacher's
    # heading is a class the actor can put its mass on, not a point a regression averages between two headings
    action_mode: Literal["continuous", "discrete"] = "continuous"
    log_std_init: float = 0.0  # the Gaussian's initial log standard deviation
    # mask the action dimensions an agent type does not use (a UAV's a3) out of log-probability and entropy
    mask_unused_actions: bool = True
    normalize_reward: bool = False  # SB3's VecNormalize on the rewards only (a running return scale)
    distill: DistillConfig = DistillConfig()  # a planner team distilled into the actor before PPO (none by default)
    policy: PolicyConfig = PolicyConfig()
    env_kwargs: dict = field(default_factory=dict)

    def sb3_kwargs(self) -> dict:
        return {"learning_rate": self.learning_rate, "n_steps": self.n_steps, "batch_size": self.batch_size,
                "n_epochs": self.n_epochs, "gamma": self.gamma, "gae_lambda": self.gae_lambda,
                "clip_range": self.clip_range, "ent_coef": self.ent_coef, "vf_coef": self.vf_coef,
                "max_grad_norm": self.max_grad_norm, "target_kl": self.target_kl,
                "policy_kwargs": {**self.policy.to_kwargs(), "log_std_init": self.log_std_init}}


@dataclass(frozen=True)
class MAPPOConfig(PPOConfig):
    """MAPPO: PPO with the value function on the agent's own observation plus the copy's ``state()``
    (``critic_observes: state``) or the privileged state with the UUV's truth (``privileged``)."""

    critic_observes: Literal["state", "privileged"] = "state"


CONFIGS: dict[str, type] = {"sac": SACConfig, "madsac": MADSACConfig, "maddpg": MADDPGConfig,
                            "ippo": PPOConfig, "mappo": MAPPOConfig}


def hparams_path(algo: str) -> Path:
    return HPARAMS_DIR / f"{algo}.yml"


RECIPES_DIR = HPARAMS_DIR / "recipes"
RECIPE_KEYS = ("algo", "about")  # a recipe's own keys beside its entries


def recipe_path(name: str) -> Path:
    """``hparams/recipes/<name>.yml``: a named recipe (a shipped model's, a Table 8 row's)."""
    return RECIPES_DIR / f"{name}.yml"


def _entries(algo: str, file: Path, required: bool) -> dict:
    """A hyperparameter file's entries (scenario names and ``default`` -> field mappings). A recipe (a file with an
    ``algo`` key, as in ``hparams/recipes/``) holds only what differs from ``hparams/<algo>.yml``: its entries merge
    over that file's, and its ``algo`` must be the run's."""
    what = (f"hyperparameters: scenario names (and 'default') mapped to mappings of {CONFIGS[algo].__name__} fields, "
            "and in a recipe 'algo' and 'about'")
    if not file.exists():
        if required:
            raise ConfigError(f"hparams file {str(file)!r} does not exist")
        return {}
    data = read_yaml(file, what)
    recipe_algo = data.pop("algo", None)
    data.pop("about", None)
    if bad := [k for k, v in data.items() if not isinstance(v, dict) and v is not None]:
        raise ConfigError(f"{file}: {bad[0]!r} holds {data[bad[0]]!r}, not a mapping; allowed: {what}")
    data = {k: v or {} for k, v in data.items()}
    if recipe_algo is None:
        return data
    if recipe_algo != algo:
        raise ConfigError(f"{file}: a recipe for --algo {recipe_algo!r}, not {algo!r}; allowed: --algo {recipe_algo}")
    base = _entries(algo, hparams_path(algo), False)
    return {k: merge(base.get(k, {}), data.get(k, {})) for k in dict.fromkeys([*base, *data])}


def load_hparams(algo: str, scenario: str, path: str | Path | None = None, overrides: dict | None = None):
    """The typed config of ``algo`` for ``scenario`` from ``path`` (default ``hparams/<algo>.yml``; a recipe merges
    over that file, :func:`_entries`): its ``default`` entry, merged with the ``scenario`` entry if any, merged with
    ``overrides``."""
    if algo not in CONFIGS:
        raise ConfigError(f"unknown algorithm {algo!r}; allowed: {', '.join(CONFIGS)}")
    file = Path(path) if path is not None else hparams_path(algo)
    data = _entries(algo, file, path is not None)
    merged = merge(data.get("default", {}), data.get(scenario, {}))
    merged = merge(merged, overrides or {})
    return from_dict(CONFIGS[algo], merged, f"{file}[{scenario}]")

