"""The joint own action of the discrete learners (uavsearch.algos.categorical): index and digits, the type masks,
the critic's one-hot, and a saved model's action mode."""

from __future__ import annotations

import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO

from uavsearch.algos import MADSAC, SAC, DiscreteMADSAC, DiscreteSAC
from uavsearch.algos.categorical import JointActions, saved_action_mode, saved_class
from uavsearch.envs.vec import make_vec_env
from uavsearch.training.experiment import type_action_masks

MASKS = type_action_masks(3, "discrete")  # [[1, 1, 0], [1, 1, 1]]: a UAV's third dimension is dead


def flags(is_uav: bool, obs_dim: int = 5) -> th.Tensor:
    """An observation row of shared spaces: the type flags [is_uav, is_helicopter], then anything."""
    row = th.zeros(obs_dim)
    row[0 if is_uav else 1] = 1.0
    return row


def test_joint_actions_index_digits_and_masks():
    joint = JointActions(spaces.MultiDiscrete([8, 2, 2]), MASKS)
    assert joint.n == 32 and joint.n_one_hot == 12
    digits = th.tensor([[5, 1, 1], [0, 0, 1], [7, 1, 0]])
    index = joint.index(digits)
    assert index.tolist() == [5 * 4 + 2 + 1, 1, 7 * 4 + 2]  # row-major, as np.ravel_multi_index
    assert th.equal(joint.to_digits(index), digits)
    uav, heli = flags(True), flags(False)
    valid = joint.valid(th.stack([uav, heli]))
    assert valid[0].sum() == 16 and valid[1].sum() == 32
    assert all(joint.digits[a, 2] == 0 for a in th.nonzero(valid[0]).flatten())  # a UAV keeps the buoy digit at 0
    # a stored UAV action with the dead digit set is read as its valid twin; the helicopter's is kept
    both = th.stack([uav, heli])
    assert joint.canonical(th.tensor([[3, 1, 1], [3, 1, 1]]), both).tolist() == [[3, 1, 0], [3, 1, 1]]
    one_hot = joint.one_hot(th.tensor([[3, 1, 1], [3, 1, 1]]), both)
    assert one_hot[0].tolist() == [0, 0, 0, 1, 0, 0, 0, 0] + [0, 1] + [0, 0]  # the dead switch unseen
    assert one_hot[1].tolist() == [0, 0, 0, 1, 0, 0, 0, 0] + [0, 1] + [0, 1]
    plain = JointActions(spaces.Discrete(5))
    assert plain.n == 5 and plain.valid(uav) is None and plain.to_digits(th.tensor([3])).tolist() == [[3]]


def test_saved_action_mode_reads_the_zip(tmp_path):
    for mode in ("continuous", "discrete"):
        PPO("MlpPolicy", make_vec_env(n_envs=1, action_mode=mode), n_steps=8, batch_size=8).save(tmp_path / mode)
        assert saved_action_mode(tmp_path / f"{mode}.zip") == mode
        assert saved_action_mode(tmp_path / mode) == mode  # a bare name, as SB3's save takes it
    (tmp_path / "junk.zip").write_text("not a zip")
    assert saved_action_mode(tmp_path / "junk.zip") == "continuous"  # SB3's load says what is wrong with it
    discrete = tmp_path / "discrete.zip"
    assert saved_class(SAC, discrete) is DiscreteSAC and saved_class(MADSAC, discrete) is DiscreteMADSAC
    assert saved_class(DiscreteSAC, tmp_path / "continuous.zip") is SAC and saved_class(PPO, discrete) is PPO
