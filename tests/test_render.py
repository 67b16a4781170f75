"""The renderer and the episode files (rgb_array on the Agg canvas; human under a non-interactive backend)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from PIL import Image

import uavsearch
from uavsearch.envs import render
from uavsearch.evaluation import recording


def _random_steps(env, n, seed=0):
    for k, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(seed + k)
    for _ in range(n):
        if not env.agents:
            break
        env.step({a: env.action_space(a).sample() for a in env.agents})


@pytest.mark.parametrize("mode", uavsearch.MODES)
def test_rgb_array_frame_shape_dtype_and_changes(mode):
    env = uavsearch.parallel_env(mode, render_mode="rgb_array")
    env.reset(seed=3)
    first = env.render()
    assert isinstance(first, np.ndarray) and first.dtype == np.uint8
    assert first.ndim == 3 and first.shape[2] == 3 and first.shape[0] > 100 and first.shape[1] > 100
    assert env.render().shape == first.shape  # same size every frame
    _random_steps(env, 6)
    later = env.render()
    assert later.shape == first.shape
    assert (np.abs(later.astype(np.int16) - first).sum(-1) > 0).sum() > 50
    assert len(env.trails) == 7
    env.close()
    assert env._renderer is None


def test_frame_after_buoys_and_new_episode():
    env = uavsearch.parallel_env("surveillance", render_mode="rgb_array")
    env.reset(seed=0)
    heli = env.possible_agents[-1]
    for _ in range(3):
        acts = {a: env.encode_action(a, 0, []) for a in env.agents}  # east, switches off
        acts[heli] = env.encode_action(heli, 2, [False, True])  # north, drop a buoy
        env.step(acts)
    assert len(env.game.buoys) == 3
    frame = env.render()
    assert len(env._renderer._circles) == 3
    env.reset(seed=1)  # buoys gone: the circles go too
    again = env.render()
    assert len(env._renderer._circles) == 0 and again.shape == frame.shape
    env.close()


def test_render_without_mode_warns_and_returns_none():
    env = uavsearch.parallel_env("surveillance")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_render_before_reset_raises():
    env = uavsearch.parallel_env("surveillance", render_mode="rgb_array")
    with pytest.raises(RuntimeError, match="reset"):
        render.Renderer(env).draw("rgb_array")


def test_human_mode_draws_and_closes(monkeypatch):
    import matplotlib.pyplot as plt

    pauses = []
    monkeypatch.setattr(plt, "pause", lambda interval: pauses.append(interval))
    env = uavsearch.parallel_env("interception", render_mode="human")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # a non-interactive backend cannot show a window
        env.reset(seed=0)  # human mode renders on reset and step
        _random_steps(env, 2)
        assert env.render() is None
    assert len(pauses) == 4 and pauses[0] == pytest.approx(1.0 / env.metadata["render_fps"])
    fig = env._renderer._fig
    assert plt.fignum_exists(fig.number)
    env.close()
    assert not plt.fignum_exists(fig.number)


def _frames(k=5, shape=(40, 60)):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 256, size=shape + (3,), dtype=np.uint8) for _ in range(k)]


def test_write_gif(tmp_path):
    frames = _frames()
    out = render.write_gif(frames, tmp_path / "a.gif", fps=5)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (60, 40)
        assert im.n_frames == 5
        assert im.info["duration"] == 200


def test_write_strip(tmp_path):
    frames = _frames(k=10)
    out = render.write_strip(frames, tmp_path / "s.png", n=4, gap_px=2)
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (4 * 60 + 3 * 2, 40)
        arr = np.asarray(im.convert("RGB"))
    assert np.array_equal(arr[:, :60], frames[0]) and np.array_equal(arr[:, -60:], frames[-1])
    with Image.open(render.write_strip(frames[:2], tmp_path / "t.png", n=6, gap_px=0)) as im:
        assert im.size == (120, 40)  # fewer frames than n


def test_writers_reject_bad_frames(tmp_path):
    with pytest.raises(ValueError, match="no frames"):
        render.write_gif([], tmp_path / "x.gif")
    with pytest.raises(ValueError, match="uint8"):
        render.write_strip([np.zeros((4, 4, 3), dtype=np.float32)], tmp_path / "x.png")


@pytest.mark.parametrize("suffix", [".gif", ".png"])
def test_record_episode(tmp_path, suffix):
    env = uavsearch.parallel_env("surveillance", render_mode="rgb_array", t_max_min=4.0)  # 8 steps
    out = recording.record_episode(env, seed=1, path=tmp_path / f"ep{suffix}")
    assert out.exists() and out.suffix == suffix
    with Image.open(out) as im:
        if suffix == ".gif":
            assert im.n_frames == 9  # the reset frame and one per step
        else:
            w, h = im.size
            assert w > 6 * h  # six 800 x 368 frames side by side
    env.close()


def test_record_episode_with_policy_and_centralized(tmp_path):
    env = uavsearch.parallel_env("countermeasures", render_mode="rgb_array", t_max_min=2.0)
    calls = []

    def policy(obs):
        calls.append(sorted(obs))
        return {a: env.encode_action(a, 1, []) for a in obs}

    recording.record_episode(env, policy=policy, seed=0, path=tmp_path / "p.gif")
    assert len(calls) == 4 and calls[0] == sorted(env.possible_agents)
    from uavsearch.envs.centralized import CentralizedSearchEnv

    cenv = CentralizedSearchEnv("surveillance", render_mode="rgb_array", t_max_min=2.0)
    with Image.open(recording.record_episode(cenv, seed=0, path=tmp_path / "c.gif")) as im:
        assert im.n_frames == 5


def test_record_episode_rejects(tmp_path):
    with pytest.raises(ValueError, match="rgb_array"):
        recording.record_episode(uavsearch.parallel_env("surveillance"), path=tmp_path / "a.gif")
    with pytest.raises(ValueError, match=".gif or .png"):
        recording.record_episode(uavsearch.parallel_env("surveillance", render_mode="rgb_array"), path=tmp_path / "a.mp4")


def test_record_episode_takes_a_team_or_a_model(tmp_path):
    """A team (or a trained model) is passed as it is: it plays as in evaluation, episode_start on step 1 only."""
    from stable_baselines3.common.base_class import BaseAlgorithm

    from uavsearch.teams import make_team

    env = uavsearch.parallel_env("surveillance", render_mode="rgb_array", shared_spaces=True, t_max_min=2.0)
    team = make_team("greedy", env)
    starts = []
    plan = team.predict

    def spy(obs, state=None, episode_start=None, deterministic=True):
        starts.append(bool(episode_start[0]))
        return plan(obs, state, episode_start, deterministic)

    team.predict = spy
    with Image.open(recording.record_episode(env, policy=team, seed=0, path=tmp_path / "g.gif")) as im:
        assert im.n_frames == 5
    assert starts == [True, False, False, False]

    class FakeModel(BaseAlgorithm):  # what TrainedTeam needs of an SB3 model, without training one
        def __init__(self, space, action_space):
            self.observation_space, self.action_space, self.policy = space, action_space, object()

        def predict(self, rows, state=None, episode_start=None, deterministic=False):
            return np.tile(np.array([1.0, 0.0, -1.0, -1.0], dtype=np.float32), (len(rows), 1)), None

        def _setup_model(self):
            pass

        def learn(self, *args, **kwargs):
            pass

    agent = env.possible_agents[0]
    model = FakeModel(env.observation_space(agent), env.action_space(agent))
    recording.record_episode(env, policy=model, seed=0, path=tmp_path / "m.gif")
    xs = [pos[0][:, 0] for pos in env.trails]
    assert np.all(np.diff(np.array(xs), axis=0) > 0)  # heading 0 (east) every step: every unit moved east
