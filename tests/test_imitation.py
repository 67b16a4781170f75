"""The offline imitation measurement: the teacher's states and scores, the regret, and that the fit learns."""

from __future__ import annotations

import numpy as np
import pytest

from uavsearch.experiments.imitation import collect, fit, main, regret
from uavsearch.scenario import load_scenario
from conftest import TINY_LEARNING

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_regret_counts_the_score_lost_and_untried_headings_as_the_worst():
    scores = np.array([[0.2, 0.5, np.nan], [0.1, 0.1, 0.4]])
    assert regret(np.array([1, 2]), scores) == 0.0
    assert regret(np.array([0, 0]), scores) == pytest.approx((0.3 + 0.3) / 2)
    assert regret(np.array([2, 1]), scores) == pytest.approx((0.3 + 0.3) / 2)  # the untried scores as 0.2


@pytest.fixture(scope="module")
def sets():
    sc = load_scenario("surveillance", 1, **TINY_LEARNING)
    return collect(sc, 4, 300_000_000, {"horizon": 6}), collect(sc, 3, 300_001_000, {"horizon": 6})


def test_collect_holds_the_teachers_choice_and_scores(sets):
    train, _ = sets
    n = len(train["heading"])
    assert n > 20 and train["obs"].shape[0] == train["scores"].shape[0] == train["greedy"].shape[0] == n
    assert train["scores"].shape[1] == 8
    assert regret(train["heading"], train["scores"]) == 0.0  # the teacher plays its best-scored heading
    assert 0.0 < float(np.mean(train["greedy"] != train["heading"])) < 1.0  # it departs from greedy, not always


def test_fit_learns_the_teacher_and_rejects_an_unknown_loss(sets):
    train, test = sets
    untrained = fit(train, test, "classification", epochs=1)
    trained = fit(train, train, "classification", epochs=200)
    assert trained["train_agreement"] > 0.9 > untrained["train_agreement"]  # it fits what it saw
    with pytest.raises(ValueError, match="allowed: regression, classification"):
        fit(train, test, "hinge")


def test_cli_writes_the_table(tmp_path, monkeypatch):
    import uavsearch.experiments.imitation as imitation

    sc = load_scenario("surveillance", 1, **TINY_LEARNING)
    monkeypatch.setattr(imitation, "collect", lambda _sc, n, seed, kw, progress=None: collect(sc, n, seed, {"horizon": 4}))
    assert main(["--episodes", "2", "--epochs", "2", "--out", str(tmp_path), "--no-progress"]) == 0
    table = (tmp_path / "imitation.md").read_text()
    assert "greedy's heading" in table and table.count("| classification |") == 2
    assert (tmp_path / "train.npz").is_file() and len((tmp_path / "imitation.csv").read_text().splitlines()) == 6


def test_on_student_states_scores_every_uav_state_of_its_episodes(tmp_path):
    import yaml

    from uavsearch.cli import train_main
    from uavsearch.config import to_dict
    from uavsearch.evaluation import find_runs
    from uavsearch.experiments.imitation import on_student_states

    tiny = tmp_path / "tiny.yml"
    tiny.write_text(yaml.safe_dump(to_dict(load_scenario("surveillance", 1, **TINY_LEARNING))))
    assert train_main(["--algo", "mappo", "--scenario", str(tiny), "--timesteps", "96", "--log-dir", str(tmp_path),
                       "--set", "n_steps=16", "--set", "batch_size=48", "--set", "n_envs=2", "--set",
                       "action_mode=discrete", "--no-progress"]) == 0
    run = find_runs([tmp_path])[0]
    r = on_student_states(run, 2, 10_000, {"horizon": 4})
    assert r["states"] > 0 and r["states"] % 2 == 0  # both UAVs at every step
    assert 0.0 <= r["student_regret"] and 0.0 <= r["greedy_regret"] and 0.0 <= r["student_agreement"] <= 1.0
