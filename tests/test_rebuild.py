"""Safe loading (issue 30, item 2): a run's model rebuilt from its config.yml with its weights read as tensors only
acts as SB3's full load does, and a model.zip whose pickles would run code runs none of it unless trusted."""

from __future__ import annotations

import base64
import io
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from test_train import TINY

from uavsearch import evaluation
from uavsearch.algos.run_folder import POLICY_FILE, read_policy_state
from uavsearch.cli import evaluate_main, prepare_evaluate, train_main
from uavsearch.config import ConfigError

pytestmark = pytest.mark.usefixtures("one_torch_thread")

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted(p.parent for p in (ROOT / "models").glob("*/model.zip"))
STUDENT = ROOT / "models" / "mappo-greedy-distill-countermeasures"  # a shipped PPO model of the plain observation


class Touch:
    """Unpickled, it creates the file ``path``: what an attacker's pickle could do instead (any code at all)."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def __reduce__(self):
        return Path.touch, (self.path,)


def _with_entry(src: Path, dst: Path, name: str, replace) -> None:
    """A copy of zip ``src`` at ``dst`` with entry ``name``'s bytes replaced by ``replace(bytes)``."""
    with zipfile.ZipFile(src) as a, zipfile.ZipFile(dst, "w") as b:
        for item in a.infolist():
            raw = a.read(item)
            b.writestr(item, replace(raw) if item.filename == name else raw)


def _malicious_copy(run: Path, dst: Path, marker: Path) -> Path:
    """``run`` (a real run folder) copied to ``dst``, its model.zip's ``data`` holding a pickle that touches
    ``marker`` where SB3 keeps one of its cloudpickled entries (the weights are left as they are)."""
    shutil.copytree(run, dst)

    def poison(raw: bytes) -> bytes:
        data = json.loads(raw)
        data["ep_info_buffer"][":serialized:"] = base64.b64encode(pickle.dumps(Touch(marker))).decode()
        return json.dumps(data).encode()

    _with_entry(run / "model.zip", dst / "model.tmp.zip", "data", poison)
    (dst / "model.tmp.zip").replace(dst / "model.zip")
    return dst


def _actions(model, env, episodes: int = 2) -> list:
    team = evaluation.TrainedTeam(model, env)
    out = []
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        while env.agents:
            actions, _ = team.predict(obs)
            out.append(np.stack([np.asarray(actions[a]) for a in env.possible_agents]))
            obs, *_ = env.step(actions)
    return out


def _same_as_sb3s_load(run: Path) -> None:
    _, _, full = evaluation.load_run(run, trust=True)
    _, _, safe = evaluation.load_run(run)
    assert type(safe) is type(full) and safe.action_space == full.action_space
    sc = evaluation.trained_scenario(run)
    env = evaluation.model_env(full, sc, sc.level)
    for a, b in zip(_actions(full, env), _actions(safe, env), strict=True):
        np.testing.assert_array_equal(a, b)
    ours, theirs = safe.policy.state_dict(), full.policy.state_dict()
    assert ours.keys() == theirs.keys() and all(torch.equal(ours[k], theirs[k]) for k in ours)


@pytest.mark.parametrize("run", SHIPPED, ids=[p.name for p in SHIPPED])
def test_a_shipped_model_rebuilt_acts_as_sb3s_load(run):
    _same_as_sb3s_load(run)


OFF = ["--set", "learning_starts=30", "--timesteps", "120"]
ON = ["--set", "n_steps=16", "--set", "batch_size=48", "--set", "n_epochs=1", "--timesteps", "96"]


@pytest.mark.parametrize("algo, extra", [
    ("sac", ["--set", "action_mode=continuous"]), ("sac", ["--set", "action_mode=discrete"]),
    ("madsac", ["--set", "action_mode=discrete", "--set", "critic_observes=privileged"]),
    ("madsac", ["--set", "action_mode=continuous", "--set", "critic_observes=state"]),
    ("maddpg", ["--set", "action_mode=continuous"]), ("maddpg", ["--set", "action_mode=discrete"]),
    ("ippo", ["--set", "action_mode=discrete", "--set", "policy.activation=tanh"]),
    ("ippo", ["--set", "action_mode=continuous", "--set", "normalize_reward=true"]),
])
def test_a_trained_model_rebuilt_acts_as_sb3s_load(tmp_path, algo, extra):
    budget = [*ON, *TINY[4:]] if algo == "ippo" else [*OFF, *TINY]  # TINY begins with two off-policy keys
    assert train_main(["--algo", algo, "--run-dir", str(tmp_path / "run"), *budget, *extra]) == 0
    _same_as_sb3s_load(tmp_path / "run")


def test_a_malicious_model_runs_no_code_unless_trusted(tmp_path, capsys):
    """A model.zip whose data holds a pickle that would create a file: evaluate.py plays it (its weights are a real
    model's) and no file appears, and so for a rollout team's base; with --trust-model, SB3's full load, the pickle
    runs (the help says so: that flag is for one's own models)."""
    marker = tmp_path / "pwned"
    bad = _malicious_copy(STUDENT, tmp_path / "bad", marker)
    with pytest.raises(FileNotFoundError):
        marker.stat()
    out = tmp_path / "eval"
    assert evaluate_main(["--baselines", "random", "--runs", str(bad), "--episodes", "1", "--out", str(out),
                          "--no-progress"]) == 0
    assert (out / "table.csv").is_file() and not marker.exists()
    # a rollout on that model as its base policy: its actor is read at the check stage
    job = prepare_evaluate(["--baselines", "rollout", "--team-set", f"rollout.base={bad}", "--episodes", "1",
                            "--scenario", str(yaml.safe_load((bad / "config.yml").read_text())["scenario"]["name"]),
                            "--out", str(tmp_path / "eval2"), "--no-progress"])
    assert callable(job) and not marker.exists()  # checked (its actor read and fitted to the game): no pickle ran
    capsys.readouterr()
    evaluate_main(["--baselines", "random", "--runs", str(bad), "--episodes", "1", "--out", str(tmp_path / "eval3"),
                   "--no-progress", "--trust-model"])
    assert marker.exists()  # what the default refuses to do: the model's pickle ran


def test_weights_that_are_not_tensors_are_refused(tmp_path):
    """policy.pth itself is a pickle (torch.save): torch.load(weights_only=True) refuses any object but tensors."""
    marker = tmp_path / "pwned"
    src = STUDENT / "model.zip"

    def poison(raw: bytes) -> bytes:
        state = torch.load(io.BytesIO(raw), weights_only=True)
        state["extra"] = Touch(marker)
        buf = io.BytesIO()
        torch.save(state, buf)
        return buf.getvalue()

    _with_entry(src, tmp_path / "model.zip", POLICY_FILE, poison)
    with pytest.raises(ConfigError, match="does not load as tensors alone"):
        read_policy_state(tmp_path / "model.zip")
    assert not marker.exists()


def test_a_config_that_is_not_its_models_is_one_line(tmp_path):
    """config.yml saying madsac for a PPO model (or other sizes): a ConfigError naming the folder, not a traceback
    half-way through a load."""
    run = tmp_path / "run"
    shutil.copytree(STUDENT, run)
    cfg = yaml.safe_load((run / "config.yml").read_text())
    cfg["hparams"]["policy"]["net_arch"] = [7]
    (run / "config.yml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    with pytest.raises(ConfigError, match="weights are not those of the mappo model its config.yml describes"):
        evaluation.load_run(run)
    cfg["algo"] = "madsac"
    (run / "config.yml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    with pytest.raises(ConfigError, match="config.yml's hparams"):
        evaluation.load_run(run)


@pytest.mark.parametrize("kept", [0.1, 0.3, 0.5, 0.97])
def test_a_model_cut_inside_its_weights_is_one_line(tmp_path, capsys, kept):
    """A model.zip whose policy.pth (a zip of its own, torch's) holds a pickle cut short while both zips still open:
    one line naming the run, exit status 2, no table (on 556e07b, depending on where the pickle ends, an IndexError
    or a struct.error traceback from the unpickler)."""
    run = tmp_path / "run"
    shutil.copytree(STUDENT, run)

    def cut_pickle(raw: bytes) -> bytes:
        out = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(raw)) as a, zipfile.ZipFile(out, "w") as b:
            for item in a.infolist():
                data = a.read(item)
                b.writestr(item, data[:int(len(data) * kept)] if item.filename.endswith("data.pkl") else data)
        return out.getvalue()

    _with_entry(STUDENT / "model.zip", run / "model.zip", POLICY_FILE, cut_pickle)
    rc = evaluate_main(["--baselines", "", "--runs", str(run), "--episodes", "1", "--out", str(tmp_path / "out"),
                        "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"evaluate.py: error: {run}: {run / 'model.zip'}: its policy.pth does not load as tensors "
                          "alone"), err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("cut", ["versions:", "  obs_patch_cells:"])
def test_a_config_yml_cut_short_is_one_line_naming_it(tmp_path, capsys, cut):
    """A run's config.yml cut at the start of a line is valid YAML: on 556e07b the run loaded without a word, its
    missing fields (here the versions, or half the scenario) at their defaults. train.py writes 'device' last."""
    run = tmp_path / "run"
    shutil.copytree(STUDENT, run)
    text = (run / "config.yml").read_text()
    (run / "config.yml").write_text(text[:text.index(f"\n{cut}") + 1])
    rc = evaluate_main(["--baselines", "", "--runs", str(run), "--episodes", "1", "--out", str(tmp_path / "out"),
                        "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert f"{run / 'config.yml'}: cut short: it ends at line " in err and "without 'device', the key train.py " \
                                                                           "writes last" in err, err
