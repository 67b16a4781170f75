"""Knowledge in the actor: distill a planner team into a PPO actor (DAgger), before PPO improves on it.

The paper's title promises knowledge-enhanced RL; the strongest knowledge this toolkit has is a planner team
(greedy search theory, or the rollout team that improves on it). :func:`distill` fits the shared actor's mean to the teacher's orders:

- round 0: the teacher plays and labels its own states (behaviour cloning);
- rounds 1..: the learner plays (its deterministic actions) and the teacher labels the states the learner visits
  (DAgger, Ross et al. 2011), so the actor learns what to do where its own mistakes take it;
- the loss, over the dimensions the agent's type uses: with continuous actions, the squared error between the
  actor's mean action and the teacher's order written as a continuous action ((cos, sin) of its heading, switches
  at +-0.5); with discrete actions (``action_mode: discrete``), the cross-entropy of each dimension's categorical
  against the teacher's heading class and switches. Held-out states of teacher-played episodes (surveillance level
  1, 120 episodes to train, 120 to test, the rollout teacher, UAV rows): the regression's heading matches the
  teacher's on 72-75%, the classifier's on 85-86% (docs/results.md);
- then (``value_timesteps``) PPO's value function alone learns on the distilled policy's own rollouts, so the first
  policy updates start from advantages of a value that knows the policy, not from noise;
- and during PPO (``keep`` > 0, :class:`KeepTeacher`), the same loss on DAgger's labelled states stays beside PPO's:
  each of PPO's gradient steps adds ``keep`` x the imitation loss of a batch of those states, so PPO improves on the
  teacher where its returns say so and is held to it elsewhere (PPO with a behaviour-cloning term, as DAPG, Rajeswaran
  et al. 2018). Measured: without it the surveillance students ended matching the planner on only 17-23% of the
  states they visit (docs/results.md).

The teacher reads the team's common picture only (``env.picture()``), as when it plays. Its episodes are seeded
from :data:`DISTILL_SEED_BASE` on, apart from training's, tuning's and evaluation's.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import torch as th

from stable_baselines3.common.callbacks import BaseCallback

from uavsearch.game.actions import mode_of
from uavsearch.training.hparams import DistillConfig

DISTILL_SEED_BASE = 200_000_000  # + run seed x 100,000 + episode


def _row_loss(policy, obs: th.Tensor, labels: th.Tensor, mask: th.Tensor, discrete: bool,
              clamp: bool = False) -> th.Tensor:
    """(B,): the masked sum over action dimensions of the cross-entropy of each categorical against the label
    (discrete), or of the squared error of the actor's mean (continuous; ``clamp``: the mean clipped to the box)."""
    dist = policy.get_distribution(obs).distribution
    if discrete:
        per_dim = th.stack([-c.log_prob(y) for c, y in zip(dist, th.unbind(labels.long(), dim=1))], dim=1)
    else:
        per_dim = ((dist.mean.clamp(-1, 1) if clamp else dist.mean) - labels) ** 2
    return (per_dim * mask).sum(1)


def _tensors(policy, obs: np.ndarray, labels: np.ndarray) -> tuple:
    """(X, Y, mask) on the policy's device: the rows as the policy reads them (padded where it pads), the labels, and
    the action dimensions each row's agent type uses (all, for a policy that masks none)."""
    pad = getattr(policy, "pad", None)
    X = th.as_tensor(pad(obs) if pad is not None else obs, dtype=th.float32, device=policy.device)
    Y = th.as_tensor(labels, dtype=th.float32, device=policy.device)
    mask = policy.used_dims(X)
    return X, Y, (th.ones_like(Y) if mask is None else mask)


def _heading_agreement(policy, obs: th.Tensor, labels: th.Tensor, discrete: bool, n_headings: int) -> float:
    """The fraction of rows whose deterministic heading is the teacher's (the sector of the mean's direction)."""
    dist = policy.get_distribution(obs)
    if discrete:
        return float((dist.distribution[0].probs.argmax(1) == labels[:, 0].long()).float().mean())
    mean = dist.distribution.mean.clamp(-1, 1)
    same = (th.atan2(mean[:, 1], mean[:, 0]) - th.atan2(labels[:, 1], labels[:, 0])).abs()
    return float((th.minimum(same, 2 * np.pi - same) < np.pi / n_headings).float().mean())


def actor_parameters(policy) -> list:
    """The shared actor's parameters (not the value function's, not a Gaussian's log_std)."""
    return [p for n, p in policy.named_parameters() if not n.startswith(("value_net", "mlp_extractor.value_net"))
            and n != "log_std"]


def fit_actor(policy, opt, data: tuple, discrete: bool, epochs: int, batch_size: int, rng,
              weights: th.Tensor | None = None) -> None:
    """``epochs`` passes of ``opt`` over ``data`` = (X, Y, mask) of :func:`_tensors` in shuffled minibatches of about
    ``batch_size`` rows, on the masked row loss (its mean, or its ``weights``-weighted mean: one weight a row); the
    policy is left in evaluation mode."""
    X, Y, mask = data
    policy.set_training_mode(True)
    for _ in range(epochs):
        for idx in np.array_split(rng.permutation(len(X)), max(1, len(X) // batch_size)):
            i = th.as_tensor(idx, device=policy.device)
            rows = _row_loss(policy, X[i], Y[i], mask[i], discrete)
            loss = rows.mean() if weights is None else (rows * weights[i]).sum() / weights[i].sum()
            opt.zero_grad()
            loss.backward()
            opt.step()
    policy.set_training_mode(False)


def _play(env, team, policy, episodes: int, seed: int, learner_plays: bool):
    """States and the teacher's labels over ``episodes`` episodes; returns (obs rows, labels, teacher successes)."""
    obs_rows, labels, successes = [], [], 0
    agents = env.possible_agents
    pad = getattr(policy, "pad", None)
    for k in range(episodes):
        obs, infos = env.reset(seed=seed + k)
        team.reset()
        while env.agents:
            orders, _ = team.predict(obs)
            rows = np.stack([obs[a] for a in agents])
            obs_rows.append(rows)
            labels.append(np.stack([orders[a] for a in agents]))
            if learner_plays:
                full = pad(rows) if pad is not None else rows
                acts, _ = policy.predict(full, deterministic=True)
                actions = {a: acts[i] for i, a in enumerate(agents)}
            else:
                actions = orders
            obs, _, _, _, infos = env.step(actions)
        successes += bool(infos[agents[0]].get("success"))
    return np.concatenate(obs_rows), np.concatenate(labels), successes


def distill(model, scenario, cfg: DistillConfig, seed: int = 0, log_path: str | Path | None = None,
            data_path: str | Path | None = None) -> list[dict]:
    """Fit ``model``'s actor (SB3 PPO with a policy of :mod:`uavsearch.algos.ppo`) to ``cfg.teacher``'s orders on
    ``scenario``; returns one dict per round (samples, loss, agreement with the teacher's heading, success of the
    episodes played), also written to ``log_path`` as CSV. ``data_path``: the labelled states of all rounds are
    saved there (NumPy ``.npz``: ``obs``, ``labels``), for :class:`KeepTeacher`."""
    import uavsearch
    from uavsearch.teams import make_team

    policy = model.policy
    mode = mode_of(model.action_space)
    discrete = mode == "discrete"
    env = uavsearch.parallel_env(scenario, scenario.level, mode, shared_spaces=True)
    team = make_team(cfg.teacher, env, seed=seed, **cfg.teacher_kwargs)
    opt = th.optim.Adam(actor_parameters(policy), lr=cfg.learning_rate)
    rng = np.random.default_rng(seed)
    data_obs, data_lab, log = [], [], []
    for r in range(cfg.rounds):
        base = DISTILL_SEED_BASE + seed * 100_000 + r * cfg.episodes
        obs, lab, succ = _play(env, team, policy, cfg.episodes, base, learner_plays=r > 0)
        data_obs.append(obs)
        data_lab.append(lab)
        Xt, Y, mask = _tensors(policy, np.concatenate(data_obs), np.concatenate(data_lab))
        n = len(Xt)
        fit_actor(policy, opt, (Xt, Y, mask), discrete, cfg.epochs, cfg.batch_size, rng)
        with th.no_grad():
            loss = float(_row_loss(policy, Xt, Y, mask, discrete, clamp=True).mean())
            agreement = _heading_agreement(policy, Xt, Y, discrete, scenario.n_headings)
        log.append({"round": r, "played_by": "learner" if r > 0 else cfg.teacher, "samples": n, "loss": loss,
                    "heading_agreement": agreement, "success": succ / cfg.episodes})
    env.close()
    if data_path is not None:
        np.savez_compressed(data_path, obs=np.concatenate(data_obs).astype(np.float32),
                            labels=np.concatenate(data_lab).astype(np.float32))
    if log_path is not None:
        with open(log_path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(log[0]))
            w.writeheader()
            w.writerows(log)
    return log


def warm_value(model, timesteps: int) -> None:
    """PPO with the actor frozen for ``timesteps`` agent-steps: only the value function learns (on the distilled
    policy's own rollouts). The step count is then reset, so the run's budget starts after it."""
    if timesteps <= 0:
        return
    frozen = [p for n, p in model.policy.named_parameters()
              if not n.startswith(("value_net", "mlp_extractor.value_net"))]
    for p in frozen:
        p.requires_grad_(False)
    model.learn(timesteps, progress_bar=False, reset_num_timesteps=True, tb_log_name="value_warmup")
    for p in frozen:
        p.requires_grad_(True)


RELABEL_SEED_OFFSET = 50_000  # KeepTeacher's relabelled episodes: after distillation's rounds in the run's block


class KeepTeacher(BaseCallback):
    """During PPO, ``weight`` x the distillation loss on DAgger's labelled states (``data_path``, saved by
    :func:`distill`) beside PPO's own loss: before each of PPO's optimizer steps, a random ``batch_size`` of those
    states adds the gradient of ``weight`` x its mean imitation loss (the same row loss as distillation's, over the
    action dimensions the agent's type uses). PPO's gradient is clipped as SB3 clips it; this term is not (its scale
    is ``weight``'s). Logged as ``train/keep_loss`` (the mean over the rollout's steps, unweighted).

    ``relabel`` = (env, team), a shared-spaces :class:`~uavsearch.envs.parallel.SearchParallelEnv` in the run's action
    mode and the teacher bound to it: every ``relabel_every`` rollouts the learner plays ``relabel_episodes``
    episodes (deterministic) and the teacher labels the states it visits, added to the labelled states (DAgger
    going on during PPO, on the states the current policy reaches); saved to ``data_path`` when training ends."""

    def __init__(self, data_path: str | Path, weight: float, batch_size: int = 512, seed: int = 0,
                 relabel: tuple | None = None, relabel_every: int = 0, relabel_episodes: int = 4, verbose: int = 0):
        super().__init__(verbose)
        if not weight > 0.0:
            raise ValueError(f"KeepTeacher weight must be > 0, got {weight!r}")
        if relabel is not None and (relabel_every < 1 or relabel_episodes < 1):
            raise ValueError(f"KeepTeacher relabel_every and relabel_episodes must be >= 1 with a teacher, got "
                             f"{relabel_every!r}, {relabel_episodes!r}")
        self.data_path = Path(data_path)
        with np.load(self.data_path) as data:
            self._obs, self._labels = [data["obs"]], [data["labels"]]
        self.weight, self.batch_size, self.seed = float(weight), int(batch_size), int(seed)
        self.relabel, self.relabel_every, self.relabel_episodes = relabel, int(relabel_every), int(relabel_episodes)
        self._rng = np.random.default_rng(seed)
        self._handle, self._losses, self._rollouts = None, [], 0
        self.relabelled = 0  # episodes the teacher has labelled during PPO

    def _on_training_start(self) -> None:
        self._discrete = mode_of(self.model.action_space) == "discrete"
        self._X, self._Y, self._mask = _tensors(self.model.policy, np.concatenate(self._obs), np.concatenate(self._labels))
        self._handle = self.model.policy.optimizer.register_step_pre_hook(self._add_imitation_gradient)

    def _add_imitation_gradient(self, optimizer, args, kwargs) -> None:
        i = th.as_tensor(self._rng.integers(len(self._X), size=self.batch_size), device=self._X.device)
        with th.enable_grad():
            loss = _row_loss(self.model.policy, self._X[i], self._Y[i], self._mask[i], self._discrete).mean()
            (self.weight * loss).backward()
        self._losses.append(float(loss.detach()))

    def _on_rollout_start(self) -> None:  # the updates on the last rollout have run by now
        if self._losses:
            self.logger.record("train/keep_loss", float(np.mean(self._losses)))
            self._losses = []

    def _on_rollout_end(self) -> None:  # before PPO's updates on this rollout
        self._rollouts += 1
        if self.relabel is None or self._rollouts % self.relabel_every:
            return
        env, team = self.relabel
        base = DISTILL_SEED_BASE + self.seed * 100_000 + RELABEL_SEED_OFFSET + self.relabelled
        obs, labels, successes = _play(env, team, self.model.policy, self.relabel_episodes, base, learner_plays=True)
        self.relabelled += self.relabel_episodes
        self._obs.append(obs)
        self._labels.append(labels)
        X, Y, mask = _tensors(self.model.policy, obs, labels)
        self._X, self._Y, self._mask = th.cat([self._X, X]), th.cat([self._Y, Y]), th.cat([self._mask, mask])
        self.logger.record("train/relabel_success", successes / self.relabel_episodes)
        self.logger.record("train/keep_states", len(self._X))

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        if self._handle is not None:
            self._handle.remove()
            self._handle = None
        if self.relabelled:  # a resumed run keeps the states labelled so far
            np.savez_compressed(self.data_path, obs=np.concatenate(self._obs), labels=np.concatenate(self._labels))


def keep_teacher(cfg: DistillConfig, scenario, data_path: str | Path, action_mode: str, seed: int = 0) -> KeepTeacher:
    """The :class:`KeepTeacher` callback that ``cfg`` (``distill:``) asks for: ``keep``, ``keep_batch_size``, and
    with ``keep_relabel_every`` > 0 the teacher relabelling the learner's own episodes during PPO."""
    relabel = None
    if cfg.keep_relabel_every > 0:
        import uavsearch
        from uavsearch.teams import make_team

        env = uavsearch.parallel_env(scenario, scenario.level, action_mode, shared_spaces=True)
        relabel = (env, make_team(cfg.teacher, env, seed=seed, **cfg.teacher_kwargs))
    return KeepTeacher(data_path, cfg.keep, cfg.keep_batch_size, seed=seed, relabel=relabel,
                       relabel_every=cfg.keep_relabel_every, relabel_episodes=cfg.keep_relabel_episodes)
