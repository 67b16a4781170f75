"""What the discrete off-policy learners share: one categorical over a unit's joint own action, and its encoding.

With discrete actions (``action_mode: discrete``) a unit's action is a MultiDiscrete vector: the heading out of 8,
then its switches (a UAV's MAD; the helicopter's release and buoy). With shared spaces every agent has the
helicopter's space, MultiDiscrete([8, 2, 2]), and a UAV's last switch does nothing. The learners here act on the
*joint* own action instead of one categorical per dimension: the index ``a = ravel_multi_index(digits, nvec)`` out of
``K = prod(nvec)`` (32 for the helicopter), with the joint actions a unit's type cannot tell apart masked out (a UAV
keeps the 16 whose dead digit is 0). Why joint, not factored (8 + 2 + 2 logits): K is small here, the critic then
gives one value per own action, so the expectations over the own action in the SAC target and actor loss are exact
sums over K terms, and the greedy action is the best joint action (a factored argmax takes each dimension's best on
its own, which need not be the best combination, e.g. of release and buoy). Its price: one entropy for the whole
action, which the heading alone can meet while a switch goes deterministic; ``uniform_exploration``
(:class:`DiscreteActionSpaces`) keeps such a switch tried.

- :class:`JointActions`: digits <-> joint index, the type masks, the one-hot input of the critic;
- :class:`CategoricalActor`: pi(a | o) over the K joint actions, shared by all agents;
- :class:`DiscreteActionSpaces`: lets an SB3 class that hard-codes Box actions (SAC, TD3) take discrete ones;
- :func:`saved_action_mode`, :func:`saved_class`: a saved model's action mode, read from its zip without loading
  it, and the class that loads it.
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from torch import nn

from uavsearch.algos.advice import used_dims

DISCRETE_SPACES = (spaces.Discrete, spaces.MultiDiscrete)


def nvec_of(action_space: spaces.Space) -> list[int]:
    """Each action dimension's number of choices: MultiDiscrete's ``nvec``, or ``[n]`` for Discrete(n)."""
    if isinstance(action_space, spaces.MultiDiscrete):
        if np.any(action_space.start != 0):
            raise ValueError(f"action space {action_space}: allowed: MultiDiscrete starting at 0")
        return [int(n) for n in action_space.nvec.ravel()]
    if isinstance(action_space, spaces.Discrete):
        if action_space.start != 0:
            raise ValueError(f"action space {action_space}: allowed: Discrete starting at 0")
        return [int(action_space.n)]
    raise ValueError(f"action space {action_space}; allowed: Discrete or MultiDiscrete (action_mode: discrete)")


class JointActions(nn.Module):
    """The joint own action of a MultiDiscrete (or Discrete) space: K = prod(nvec) indices, row-major
    (``np.ravel_multi_index``: for nvec [8, 2, 2], a = 4 heading + 2 release + buoy).

    With ``action_masks`` (one row per agent-type flag column of the observation, length dim(A), 1 where the type
    uses the dimension; see :func:`uavsearch.algos.advice.used_dims`) a joint action whose digit in an unused
    dimension is not 0 is invalid for that row: the same order as its valid twin, so it gets no probability, no
    entropy and no critic sample (:meth:`canonical` maps a stored action to that twin). Without masks all are valid.

    :param action_space: one agent's Discrete or MultiDiscrete space
    :param action_masks: per agent-type flag column, the action dimensions that type uses (None: all)
    """

    def __init__(self, action_space: spaces.Space, action_masks: list[list[float]] | None = None):
        super().__init__()
        self.nvec = nvec_of(action_space)
        self.n = int(np.prod(self.nvec))  # K, the joint own actions
        self.n_dims = len(self.nvec)
        self.n_one_hot = int(sum(self.nvec))  # the critic's one-hot input of one agent's action
        digits = np.stack(np.unravel_index(np.arange(self.n), self.nvec), axis=1)  # (K, D)
        strides = np.array([int(np.prod(self.nvec[d + 1:])) for d in range(self.n_dims)])
        self.register_buffer("digits", th.as_tensor(digits, dtype=th.long), persistent=False)
        self.register_buffer("strides", th.as_tensor(strides, dtype=th.long), persistent=False)
        self.register_buffer("offsets", th.as_tensor(np.cumsum([0] + self.nvec[:-1]), dtype=th.long),
                             persistent=False)
        # the dimension each one-hot column belongs to, to mask an unused dimension's columns
        self.register_buffer("column_dim", th.as_tensor(np.repeat(np.arange(self.n_dims), self.nvec), dtype=th.long),
                             persistent=False)
        self.action_masks = action_masks
        if action_masks is not None:
            masks = th.as_tensor(action_masks, dtype=th.float32)
            if masks.ndim != 2 or masks.shape[1] != self.n_dims:
                raise ValueError(f"action_masks of shape {tuple(masks.shape)}; allowed: (n_types, {self.n_dims})")
            self.register_buffer("_masks", masks, persistent=False)

    def used(self, obs: th.Tensor) -> th.Tensor | None:
        """(..., D) floats, 1 where the row's agent type uses the dimension; None without masks."""
        return None if self.action_masks is None else used_dims(obs, self._masks)

    def valid(self, obs: th.Tensor) -> th.Tensor | None:
        """(..., K) bools, True for the joint actions the row's type can take; None without masks (all valid)."""
        used = self.used(obs)
        if used is None:
            return None
        # a joint action is invalid when a digit is non-zero in a dimension the type does not use
        return ((1.0 - used) @ (self.digits > 0).float().T) < 0.5

    def index(self, actions: th.Tensor) -> th.Tensor:
        """Digits (..., D) -> joint index (...,)."""
        return (actions.long() * self.strides).sum(-1)

    def canonical(self, actions: th.Tensor, obs: th.Tensor) -> th.Tensor:
        """Digits (..., D) with each unused dimension's digit set to 0 (the valid twin; the env ignores it)."""
        used = self.used(obs)
        return actions.long() if used is None else actions.long() * (used > 0.5).long()

    def to_digits(self, index: th.Tensor) -> th.Tensor:
        """Joint index (...,) -> digits (..., D)."""
        return self.digits[index]

    def one_hot(self, actions: th.Tensor, obs: th.Tensor) -> th.Tensor:
        """Digits (..., D) -> one one-hot per dimension, concatenated (..., sum(nvec)); an unused dimension's
        columns are all 0, so that the critic cannot see the dead switch."""
        out = actions.new_zeros((*actions.shape[:-1], self.n_one_hot), dtype=th.float32)
        out.scatter_(-1, actions.long() + self.offsets, 1.0)
        used = self.used(obs)
        return out if used is None else out * used[..., self.column_dim]


class CategoricalActor(BasePolicy):
    """pi(a | o): a categorical over one agent's K joint own actions (see :class:`JointActions`), on the agent's own
    observation; features -> MLP (``net_arch``) -> K logits, the row type's invalid actions masked out.

    Shapes: ``obs`` (B, obs_dim) -> logits, probabilities and log-probabilities (B, K); actions (B, D) digits.

    :param action_masks: per agent-type flag column, the action dimensions that type uses (None: all)
    :param other params: as SB3's SAC ``Actor`` (the Gaussian's options are not taken)
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space, net_arch: list[int],
                 features_extractor: BaseFeaturesExtractor, features_dim: int,
                 activation_fn: type[nn.Module] = nn.ReLU, normalize_images: bool = True,
                 action_masks: list[list[float]] | None = None):
        super().__init__(observation_space, action_space, features_extractor=features_extractor,
                         normalize_images=normalize_images, squash_output=False)
        self.net_arch, self.features_dim, self.activation_fn = net_arch, features_dim, activation_fn
        self.action_masks = action_masks
        self.joint = JointActions(action_space, action_masks)
        self.latent_pi = nn.Sequential(*create_mlp(features_dim, -1, net_arch, activation_fn))
        self.logits_net = nn.Linear(net_arch[-1] if net_arch else features_dim, self.joint.n)

    def logits(self, obs: th.Tensor) -> th.Tensor:
        """(B, K) logits, -inf on the row's invalid joint actions."""
        logits = self.logits_net(self.latent_pi(self.extract_features(obs, self.features_extractor)))
        valid = self.joint.valid(obs)
        return logits if valid is None else logits.masked_fill(~valid, -math.inf)

    def probs(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """pi(.|o) and log pi(.|o), each (B, K). An invalid action has probability 0 and log-probability 0 (not
        -inf), so that sums of pi * (anything * log pi) are exact and finite."""
        log_probs = th.log_softmax(self.logits(obs), dim=-1)
        probs = log_probs.exp()
        return probs, log_probs.masked_fill(probs == 0.0, 0.0)

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> th.Tensor:
        """Actions as digits (B, D): the most likely joint action, or one drawn from pi."""
        logits = self.logits(obs)
        index = logits.argmax(-1) if deterministic else th.distributions.Categorical(logits=logits).sample()
        return self.joint.to_digits(index)

    def _predict(self, observation: th.Tensor, deterministic: bool = False) -> th.Tensor:
        return self(observation, deterministic)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(net_arch=self.net_arch, features_dim=self.features_dim, activation_fn=self.activation_fn,
                    features_extractor=self.features_extractor, action_masks=self.action_masks)
        return data


def entropy_of(probs: th.Tensor, log_probs: th.Tensor) -> th.Tensor:
    """H(pi) = -sum_a pi(a) log pi(a) over the last axis, in nats."""
    return -(probs * log_probs).sum(-1)


def actor_kwargs_of(policy_kwargs: dict) -> dict:
    """The SB3 actor keyword arguments a :class:`CategoricalActor` takes (SAC's Gaussian options dropped)."""
    keep = ("observation_space", "action_space", "net_arch", "activation_fn", "normalize_images",
            "features_extractor", "features_dim")
    return {k: v for k, v in policy_kwargs.items() if k in keep}


class DiscreteActionSpaces(OffPolicyAlgorithm):
    """Put after an SB3 algorithm that hard-codes Box actions (``class D(MADSAC, DiscreteActionSpaces)``): Python's
    method order then puts it between that class and ``OffPolicyAlgorithm``, where it swaps the Box-only check for
    Discrete and MultiDiscrete. Nothing else of the SB3 class changes.

    A subclass names the algorithm of continuous actions it is the twin of in ``continuous_class``; the pairs are
    kept in :data:`TWINS` (continuous -> discrete), for :func:`saved_class`.

    Collection: with ``uniform_exploration`` = eps > 0, each agent row plays, on a fraction eps of its steps after
    ``learning_starts``, a uniformly random action instead of the policy's draw, and that is what the buffer keeps.
    Why: the entropy bonus is over the *joint* own action, so the policy can meet its target with the heading alone
    while a switch whose first uses cost more than they pay (the helicopter's buoy: a price per buoy, a reward only
    where one localizes the UUV) goes to probability 0 for good; its value is then never learned (measured on
    surveillance level 1: one training seed of two never dropped a buoy again). The losses need no correction: the
    critic's target is an expectation under pi itself, whatever played the step.
    """

    continuous_class: ClassVar[type | None] = None
    uniform_exploration: float = 0.0  # a class default: a model saved before the option loads without it

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("continuous_class") is not None:
            TWINS[cls.continuous_class] = cls

    def __init__(self, *args, supported_action_spaces=None, **kwargs):
        super().__init__(*args, supported_action_spaces=DISCRETE_SPACES, **kwargs)

    def _set_uniform_exploration(self, fraction: float) -> None:
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"uniform_exploration = {fraction}; allowed: a fraction of steps in [0, 1]")
        self.uniform_exploration = float(fraction)

    def _sample_action(self, learning_starts: int, action_noise=None, n_envs: int = 1) -> tuple[np.ndarray, np.ndarray]:
        action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        if self.uniform_exploration > 0.0 and self.num_timesteps >= learning_starts:
            rows = np.flatnonzero(np.random.random(n_envs) < self.uniform_exploration)
            if len(rows):
                action = np.array(action, copy=True)
                action[rows] = [self.action_space.sample() for _ in rows]
                buffer_action = action  # discrete actions are stored as played (SB3 scales only Box ones)
        return action, buffer_action


TWINS: dict[type, type] = {}  # algorithm of continuous actions -> its discrete twin (filled by DiscreteActionSpaces)


def saved_class(algo_cls: type, path: str | Path) -> type:
    """The class that loads the model saved at ``path``: ``algo_cls``'s twin of the model's own action mode
    (SAC -> DiscreteSAC for a discrete model, DiscreteMADSAC -> MADSAC for a continuous one); else ``algo_cls``."""
    continuous = getattr(algo_cls, "continuous_class", None) or algo_cls
    return TWINS.get(continuous, continuous) if saved_action_mode(path) == "discrete" else continuous


def saved_action_mode(path: str | Path) -> str:
    """``discrete`` when the SB3 model saved at ``path`` acts on Discrete / MultiDiscrete actions, else
    ``continuous``; read from the zip's ``data`` (the action space's type), without loading the model."""
    path = Path(path)
    if path.suffix != ".zip" and not path.exists():
        path = path.with_suffix(".zip")  # SB3's save appends .zip to a bare name
    try:
        with zipfile.ZipFile(path) as archive:
            kind = json.loads(archive.read("data")).get("action_space", {}).get(":type:", "")
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return "continuous"  # not readable here: SB3's own load reports what is wrong
    return "discrete" if kind.endswith("Discrete'>") else "continuous"
