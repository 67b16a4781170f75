"""A trained run's model rebuilt from its ``config.yml``, its policy's weights read as tensors only.

SB3's ``load`` unpickles the ``data`` entry of a ``model.zip`` (the spaces, the policy class and its kwargs, the
learning-rate schedule: cloudpickled), and unpickling runs whatever code the pickle names: a model from elsewhere
could do anything as it loads. Here nothing of the zip is unpickled. The model is built as training builds it
(:func:`uavsearch.training.experiment.model_setup`: the algorithm and its action mode, the policy class, net_arch,
activation, action masks, the critic's inputs and the advice, all from the recorded hyperparameters, on the scenario
the run trained on), nothing is learned, and the policy's state dict (``policy.pth``) is read through
``torch.load(weights_only=True)`` (:func:`uavsearch.algos.run_folder.read_policy_state`) and loaded strictly: every
tensor of the rebuilt policy, each of the same shape, and no other. So a ``config.yml`` that does not describe its
model (another algorithm, other sizes) is refused, not played.

What this leaves out is what only training needs: the optimizers' state, SAC's temperature, the replay buffer and
the VecNormalize statistics (``train.py --resume`` loads those, with SB3's full load: one's own runs only).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from uavsearch.config import ConfigError, from_dict


def recorded_hparams(run_dir: Path, algo: str, config: dict):
    """The hyperparameter dataclass that a run's ``config.yml`` records (fields it predates take their defaults)."""
    from uavsearch.training.hparams import CONFIGS

    hparams = config.get("hparams")
    if not isinstance(hparams, dict):
        raise ConfigError(f"{run_dir}: config.yml's hparams = {hparams!r}; allowed: the mapping train.py writes")
    return from_dict(CONFIGS[algo], hparams, f"{run_dir}: config.yml's hparams")


def rebuild_model(run_dir: Path, scenario, device: str = "cpu", learn: bool = False, seed_base: int = 0,
                  model: str = "model.zip"):
    """The SB3 model of run folder ``run_dir`` (``config.yml`` + ``model.zip``) on ``scenario`` (the one it trained
    on, :func:`uavsearch.evaluation.trained_scenario`), rebuilt with no code of the zip run (see the module's
    docstring). ConfigError naming the folder when its config or its weights do not make a model. ``model``: the
    weights' file in the run folder (a checkpoint's, ``checkpoints/<name>.zip``; the final model by default).

    By default it is built to play (one game copy, no replay buffer worth the name, no env). ``learn``: built to go
    on learning from its weights, with its recorded hyperparameters as they are, on its ``n_envs`` game copies (their
    episodes seeded from ``seed_base``; :func:`uavsearch.envs.vec.make_vec_env`), the env kept."""
    from uavsearch.algos import ON_POLICY, algo_class
    from uavsearch.algos.run_folder import read_policy_state, run_algorithm, run_config
    from uavsearch.envs.vec import make_vec_env
    from uavsearch.training.experiment import model_setup, state_in_infos

    run_dir = Path(run_dir)
    algo, seed = run_algorithm(run_dir)
    cfg = recorded_hparams(run_dir, algo, run_config(run_dir))
    state = read_policy_state(run_dir / model, device)
    if algo not in ON_POLICY and not learn:
        # nothing is learned: a replay buffer of the run's size would take memory (~100 MB) for nothing
        cfg = dataclasses.replace(cfg, buffer_size=1, learning_starts=0)
    try:
        env = make_vec_env(scenario, scenario.level, n_envs=cfg.n_envs if learn else 1, seed=seed,
                           with_state=state_in_infos(cfg), seed_base=seed_base, action_mode=cfg.action_mode)
        if algo in ON_POLICY and not learn:  # one rollout of the single copy is a minibatch (SB3 warns of any other)
            cfg = dataclasses.replace(cfg, batch_size=cfg.n_steps * env.num_envs)
        env, policy, kwargs = model_setup(algo, cfg, scenario, env)
        model = algo_class(algo, cfg.action_mode)(policy, env, seed=seed, device=device, verbose=0, **kwargs)
        if not learn:
            env.close()
            model.env = None  # as SB3's load without an env: the model plays, it does not learn
    except (ValueError, TypeError, KeyError) as err:
        raise ConfigError(f"{run_dir}: config.yml's {algo} does not build a model on its scenario "
                          f"({type(err).__name__}: {' '.join(str(err).split())[:300]})") from None
    try:
        model.policy.load_state_dict(state)  # strict: the recorded config must be the model's own
    except RuntimeError as err:
        first = " ".join(str(err).split())[:300]
        raise ConfigError(f"{run_dir}: {model}'s weights are not those of the {algo} model its config.yml "
                          f"describes (algo, action_mode, net_arch, scenario): {first}") from None
    model.policy.set_training_mode(False)
    return model
