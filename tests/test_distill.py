"""Distilling a planner team into a PPO actor (DAgger): both action modes learn the teacher's headings, the log
is what the rounds did, and the value warm-up leaves the actor as it was."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO

from uavsearch.training.distill import KeepTeacher, _heading_agreement, _play, distill, keep_teacher, warm_value
from uavsearch.algos.ppo import MaskedActorCriticPolicy
from uavsearch.training.experiment import type_action_masks
from uavsearch.training.hparams import DistillConfig
from uavsearch.envs.parallel import SearchParallelEnv
from uavsearch.scenario import load_scenario
from uavsearch.teams import make_team
from uavsearch.envs.vec import make_vec_env
from conftest import TINY_LEARNING

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _model(mode: str):
    env = make_vec_env(n_envs=1, seed=0, action_mode=mode, **TINY_LEARNING)
    masks = type_action_masks(env.action_space.shape[0], mode)
    return PPO(MaskedActorCriticPolicy, env, seed=0, n_steps=16, batch_size=48, n_epochs=1,
               policy_kwargs={"net_arch": [64, 64], "action_masks": masks})


def _agreement_on_greedy_states(model, mode: str, episodes: int = 8, seed: int = 500):
    """The actor's heading agreement with greedy on held-out states greedy visits."""
    sc = load_scenario("surveillance", 1, **TINY_LEARNING)
    env = SearchParallelEnv(sc, 1, mode, shared_spaces=True)
    obs, lab, _ = _play(env, make_team("greedy", env), model.policy, episodes, seed, learner_plays=False)
    with th.no_grad():
        return _heading_agreement(model.policy, th.as_tensor(obs), th.as_tensor(lab, dtype=th.float32),
                                  mode == "discrete", sc.n_headings)


@pytest.mark.parametrize("mode", ["continuous", "discrete"])
def test_distill_learns_the_teachers_headings(mode, tmp_path):
    model = _model(mode)
    before = _agreement_on_greedy_states(model, mode)
    sc = load_scenario("surveillance", 1, **TINY_LEARNING)
    cfg = DistillConfig(teacher="greedy", rounds=2, episodes=16, epochs=30)
    log = distill(model, sc, cfg, seed=0, log_path=tmp_path / "distill.csv")
    after = _agreement_on_greedy_states(model, mode)
    assert after > before + 0.25 and after > 0.5, (before, after)  # on episodes it did not train on
    assert [r["played_by"] for r in log] == ["greedy", "learner"] and log[1]["samples"] > log[0]["samples"]
    rows = list(csv.DictReader(open(tmp_path / "distill.csv")))
    assert len(rows) == 2 and float(rows[1]["heading_agreement"]) == pytest.approx(log[1]["heading_agreement"])


def test_value_warm_up_leaves_the_actor():
    model = _model("discrete")
    actor = {n: p.detach().clone() for n, p in model.policy.named_parameters() if "value" not in n}
    value = model.policy.value_net.weight.detach().clone()
    warm_value(model, 96)
    for n, p in model.policy.named_parameters():
        if n in actor:
            assert th.equal(p, actor[n]), n
        assert p.requires_grad  # unfrozen again for PPO
    assert not th.equal(model.policy.value_net.weight, value)


def _agreement_on(policy, data_path, mode: str) -> float:
    data = np.load(data_path)
    with th.no_grad():
        return _heading_agreement(policy, th.as_tensor(data["obs"]), th.as_tensor(data["labels"]),
                                  mode == "discrete", load_scenario("surveillance", 1, **TINY_LEARNING).n_headings)


def test_keep_teacher_holds_ppo_to_the_labels(tmp_path):
    """The same distilled actor, the same PPO updates (a learning rate and entropy bonus that pull it away): with
    the imitation term it still plays the teacher's heading on the labelled states, without it it drifts."""
    sc = load_scenario("surveillance", 1, **TINY_LEARNING)
    cfg = DistillConfig(teacher="greedy", rounds=2, episodes=12, epochs=30)
    after = {}
    for keep in (0.0, 2.0):
        model = _model("discrete")
        model.learning_rate, model.ent_coef, model.n_epochs = 1e-2, 0.5, 10
        model._setup_lr_schedule()
        distill(model, sc, cfg, seed=0, data_path=tmp_path / "data.npz")
        distilled = _agreement_on(model.policy, tmp_path / "data.npz", "discrete")
        callbacks = [KeepTeacher(tmp_path / "data.npz", keep, batch_size=128)] if keep else []
        model.learn(480, callback=callbacks)
        after[keep] = _agreement_on(model.policy, tmp_path / "data.npz", "discrete")
        assert not model.policy.optimizer._optimizer_step_pre_hooks  # the term ends with its learn()
    assert distilled > 0.5
    assert after[2.0] > distilled - 0.1 and after[2.0] > after[0.0] + 0.2, (distilled, after)


def test_keep_teacher_saves_the_labelled_states(tmp_path):
    model = _model("continuous")
    sc = load_scenario("surveillance", 1, **TINY_LEARNING)
    log = distill(model, sc, DistillConfig(teacher="greedy", rounds=2, episodes=3, epochs=1), seed=0,
                  data_path=tmp_path / "data.npz")
    data = np.load(tmp_path / "data.npz")
    assert data["obs"].shape[0] == data["labels"].shape[0] == log[-1]["samples"]
    assert data["labels"].shape[1] == model.action_space.shape[0]
    with pytest.raises(ValueError, match="weight must be > 0"):
        KeepTeacher(tmp_path / "data.npz", 0.0)


def test_train_cli_keeps_the_teacher(tmp_path, capsys):
    """``--set distill.keep`` trains through train.py, the labelled states saved in the run folder; without a
    teacher it is a clear error that writes nothing."""
    import yaml

    from uavsearch.cli import train_main
    from uavsearch.config import to_dict

    tiny = tmp_path / "tiny.yml"
    tiny.write_text(yaml.safe_dump(to_dict(load_scenario("surveillance", 1, **TINY_LEARNING))))
    common = ["--algo", "mappo", "--scenario", str(tiny), "--timesteps", "200", "--no-progress", "--set",
              "n_steps=16", "--set", "batch_size=48", "--set", "n_envs=2", "--set", "action_mode=discrete"]
    assert train_main([*common, "--log-dir", str(tmp_path / "bad"), "--set", "distill.keep=1.0"]) != 0
    assert "distill.keep" in capsys.readouterr().err and not (tmp_path / "bad").exists()
    assert train_main([*common, "--log-dir", str(tmp_path / "bad"), "--set", "distill.teacher=greedy", "--set",
                       "distill.keep_relabel_every=2"]) != 0
    assert "distill.keep_relabel_every" in capsys.readouterr().err and not (tmp_path / "bad").exists()
    assert train_main([*common, "--log-dir", str(tmp_path / "runs"), "--set", "distill.teacher=greedy", "--set",
                       "distill.rounds=1", "--set", "distill.episodes=2", "--set", "distill.epochs=1", "--set",
                       "distill.keep=1.0"]) == 0
    run = next((tmp_path / "runs" / "mappo").iterdir())
    assert np.load(run / "distill_data.npz")["obs"].shape[0] > 0
    assert yaml.safe_load((run / "config.yml").read_text())["hparams"]["distill"]["keep"] == 1.0


def test_keep_teacher_relabels_the_learners_episodes(tmp_path):
    """With a teacher to relabel, every ``relabel_every`` rollouts the learner's own episodes are labelled and join
    the kept states (and the saved file, for a resume)."""
    sc = load_scenario("surveillance", 1, **TINY_LEARNING)
    model = _model("discrete")
    cfg = DistillConfig(teacher="greedy", rounds=1, episodes=2, epochs=1, keep=1.0, keep_relabel_every=2,
                        keep_relabel_episodes=2)
    distill(model, sc, cfg, seed=0, data_path=tmp_path / "data.npz")
    before = len(np.load(tmp_path / "data.npz")["obs"])
    keep = keep_teacher(cfg, sc, tmp_path / "data.npz", "discrete", seed=0)
    model.learn(48 * 4, callback=keep)  # 4 rollouts of 16 steps x 3 rows: relabelled after the 2nd and the 4th
    assert keep.relabelled == 4
    after = np.load(tmp_path / "data.npz")
    assert len(after["obs"]) == len(after["labels"]) == len(keep._X) > before
    with pytest.raises(ValueError, match="relabel_every"):
        KeepTeacher(tmp_path / "data.npz", 1.0, relabel=keep.relabel, relabel_every=0)


def test_every_teacher_choice_is_a_team():
    """``distill.teacher`` offers the non-learned teams that can label a state (the plan team among them)."""
    import typing

    from uavsearch.teams import TEAMS

    choices = set(typing.get_args(typing.get_type_hints(DistillConfig)["teacher"]))
    assert choices - {"none"} <= set(TEAMS) and {"greedy", "rollout", "plan"} <= choices
