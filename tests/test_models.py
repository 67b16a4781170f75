"""The shipped models (``models/<name>/``) load and play the scenario they were trained on, from local observations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uavsearch import evaluation

MODELS = sorted(p for p in (Path(__file__).resolve().parents[1] / "models").glob("*") if (p / "model.zip").exists())
pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.mark.parametrize("run", MODELS, ids=[p.name for p in MODELS])
def test_shipped_model_plays_its_scenario(run):
    algo, seed, model = evaluation.load_run(run)
    sc = evaluation.trained_scenario(run)
    env = evaluation.model_env(model, sc, sc.level)  # in the model's own action mode
    team = evaluation.TrainedTeam(model, env)
    eps = [evaluation.run_episode(env, team, s) for s in (0, 1)]
    assert all(e.steps > 0 for e in eps)
    # the same episode twice gives the same outcome (a deterministic team on a seeded game)
    again = evaluation.run_episode(env, team, 0)
    assert (again.success, again.steps, again.team_return) == (eps[0].success, eps[0].steps, eps[0].team_return)
    obs, _ = env.reset(seed=3)
    acts, _ = team.predict(obs)
    assert set(acts) == set(env.possible_agents)
    assert all(env.action_space(a).contains(np.asarray(v, dtype=env.action_space(a).dtype)) for a, v in acts.items())


def test_models_are_shipped():
    assert MODELS, "models/ holds no shipped model"


ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("run", MODELS, ids=[p.name for p in MODELS])
def test_every_shipped_model_has_a_card_whose_recipe_retrains_it(run):
    """The card's `train.py --algo A --hparams RECIPE` command resolves to the hyperparameters the model was trained
    with (its config.yml), its budget included; fields added since then take their defaults."""
    import re

    import yaml

    from uavsearch.config import to_dict
    from uavsearch.training.hparams import load_hparams

    card = (run / "README.md").read_text()
    algo, recipe = re.search(r"python train\.py --algo (\w+) --hparams (hparams/recipes/[\w-]+\.yml)", card).groups()
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert algo == cfg["algo"]
    got = to_dict(load_hparams(algo, cfg["scenario"]["name"], ROOT / recipe))
    budget = cfg["args"]["timesteps"] or cfg["hparams"]["n_timesteps"]
    given = re.search(r"python train\.py [^\n]*--timesteps (\d+)", card)  # the command's own budget, if it names one
    assert (int(given.group(1)) if given else got["n_timesteps"]) == budget
    got.pop("n_timesteps")
    if re.search(r"python train\.py [^\n]*--episodes (\d+)", card):
        assert int(re.search(r"--episodes (\d+)", card).group(1)) == cfg["args"]["episodes"]
    trained = {k: v for k, v in cfg["hparams"].items() if k != "n_timesteps"}
    if trained.get("action_mode") == "discrete":
        got.pop("log_std_init", None), trained.pop("log_std_init", None)  # a Gaussian's width: unused by discrete
    for key, value in trained.items():  # every recorded field as the recipe resolves it (nested: the recorded keys)
        if isinstance(value, dict):
            assert {k: got[key].get(k) for k in value} == value, key
        elif value is not None:
            assert got[key] == value, key
    assert f"]({run.name}/README.md)" in (ROOT / "models" / "README.md").read_text()  # listed
    if "exit" in cfg:  # a student of expert iteration: the card's loop recipe is the one it was fitted with
        import dataclasses

        from uavsearch.experiments.expert_iteration import load_recipe

        if "fit" in cfg["exit"]:  # a refit: the recipe it was fitted with, named with --refit
            exit_recipe = re.search(r"expert_iteration --recipe (hparams/exit/[\w-]+\.yml)[\s\\]*--refit", card).group(1)
            fitted = load_recipe(ROOT / exit_recipe)
            assert dataclasses.asdict(fitted) == cfg["exit"]["fit"] and (ROOT / fitted.start) in MODELS
        else:  # a loop's student: the card's loop recipe has the operator that labelled it, from a shipped start
            loop = load_recipe(ROOT / re.search(r"expert_iteration --recipe (hparams/exit/[\w-]+\.yml)", card).group(1))
            assert dataclasses.asdict(loop)["operator"] == cfg["exit"]["operator"] and (ROOT / loop.start) in MODELS


def test_a_recipe_is_for_its_own_algorithm():
    from uavsearch.config import ConfigError
    from uavsearch.training.hparams import load_hparams, recipe_path

    assert load_hparams("madsac", "surveillance", recipe_path("madsac-continuous")).action_mode == "continuous"
    with pytest.raises(ConfigError, match=r"a recipe for --algo 'mappo', not 'sac'; allowed: --algo mappo"):
        load_hparams("sac", "surveillance", recipe_path("mappo-plan4-advised"))


def test_every_recipe_loads_for_every_mode():
    from uavsearch.config import read_yaml
    from uavsearch.training.hparams import RECIPES_DIR, load_hparams

    recipes = sorted(RECIPES_DIR.glob("*.yml"))
    assert len(recipes) >= 17
    for path in recipes:
        algo = read_yaml(path, "a recipe")["algo"]
        for mode in ("surveillance", "interception", "countermeasures"):
            load_hparams(algo, mode, path)  # a ConfigError naming the file and field otherwise
