"""Training throughput: agent-steps (and game steps) per second for every learner, same nets (and batch, off-policy).

    python benchmarks/bench_train.py [--scenario surveillance] [--steps 2400] [--batch 256] [--net 256,256] [--repeat 3]

Each algorithm trains on the same VecEnv (4 game copies x 3 agents = 12 rows) with the hparams file's settings,
except the nets, the batch and learning_starts, which the flags set for all alike. It first fills the buffer past
learning_starts, then times ``--steps`` agent-steps of collection plus updates (one gradient step per vec step).
torch runs one thread. IPPO and MAPPO run their hparams' rollout (8 copies x 256 steps) and minibatch (512
agent samples), timed over whole rollouts and updates; ``ippo-discrete`` / ``mappo-discrete`` are the same with
``action_mode: discrete`` (one categorical per action dimension); ``mappo-discrete-keep`` adds ``distill.keep``'s
imitation term (one batch of 512 labelled states per PPO step; the states from a short greedy distillation, not
timed), and ``mappo-discrete-keep-advised`` plays the game of the shipped student (``models/mappo-plan4-advised``):
the observation fields of its ``config.yml`` (the reports, and greedy's advice from the plan's helicopter).
MADSAC's and MADDPG's batch counts joint transitions (each holds n_agents rows); ``--rows`` also times them with
batch / n_agents joint transitions, the same number of agent rows per update as SAC. ``sac``, ``madsac`` and
``maddpg`` act on the continuous relaxation (``action_mode: continuous``, SB3's unmasked actors, as these rows have
always been timed); ``-discrete`` is the game's own actions (DiscreteSAC, DiscreteMADSAC, DiscreteMADDPG, the UAV's
dead switch masked as ``train.py`` does); the last column is a MADSAC row's rate over the continuous ``madsac``'s
at the same batch, in the same run. Every row is built first, then timed ``--repeat`` times in turns, so that
a machine busy with other work slows all rows alike; the table shows each row's median.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

ADVISED = Path(__file__).resolve().parents[1] / "models" / "mappo-plan4-advised"  # the shipped student


def setup(algo: str, scenario: str, batch: int, net: list[int], n_envs: int = 4):
    """(model, callback, env) of ``algo`` (a name of ``--algos``), past its warm-up: ready to be timed."""
    import torch

    from uavsearch.algos import ON_POLICY, algo_class
    from uavsearch.evaluation import observation_overrides
    from uavsearch.training.experiment import _maddpg_noise, _mask_off_policy, _on_policy, algorithms
    from uavsearch.scenario import load_scenario
    from uavsearch.training.hparams import load_hparams
    from uavsearch.envs.vec import make_vec_env

    torch.set_num_threads(1)
    algo, *variant = algo.split("-")
    mode, callback = ("discrete" if "discrete" in variant else "continuous"), None
    # the student's game: its run's observation fields, read as evaluate.py reads them
    game = observation_overrides(ADVISED) if "advised" in variant else {}
    if algo in ON_POLICY:  # PPO: the hparams' own rollout and minibatch (its batch counts agent samples anyway)
        cfg = load_hparams(algo, scenario, overrides={"policy": {"net_arch": net}, "action_mode": mode})
        env = make_vec_env(scenario, 1, n_envs=cfg.n_envs, seed=0, with_state=getattr(cfg, "critic_observes", False),
                           action_mode=cfg.action_mode, **game)
        kwargs = cfg.sb3_kwargs()
        env, policy = _on_policy(algo, cfg, load_scenario(scenario, 1, **game), env, kwargs)
        model = algorithms()[algo](policy, env, seed=0, **kwargs)
        if "keep" in variant:
            import tempfile

            from uavsearch.training.distill import KeepTeacher, distill
            from uavsearch.training.hparams import DistillConfig

            data = Path(tempfile.mkdtemp()) / "distill_data.npz"
            distill(model, load_scenario(scenario, 1, **game),
                    DistillConfig(teacher="greedy", rounds=1, episodes=4, epochs=1), data_path=data)
            callback = KeepTeacher(data, 1.0)
        model.learn(env.num_envs * cfg.n_steps, callback=callback)  # one rollout and update first (compiles, allocates)
    else:
        env = make_vec_env(scenario, 1, n_envs=n_envs, seed=0, action_mode=mode)
        cfg = load_hparams(algo, scenario, overrides={"batch_size": batch, "policy": {"net_arch": net},
                                                      "action_mode": mode})
        kwargs = cfg.sb3_kwargs()
        kwargs["learning_starts"] = 20 * env.num_envs
        if algo == "maddpg" and mode == "continuous":
            kwargs.update(_maddpg_noise(cfg, env))
        if mode == "discrete":  # as train.py: the UAV's dead switch masked (the continuous rows time SB3's actor)
            _mask_off_policy(algo, load_scenario(scenario, 1), env, kwargs, mode)
        model = algo_class(algo, mode)("MlpPolicy", env, seed=0, **kwargs)
        model.learn(kwargs["learning_starts"] + env.num_envs)
    return model, callback, env


def timed(model, callback, steps: int) -> float:
    """Agent-steps per second of at least ``steps`` more agent-steps of collection and updates (PPO collects whole
    rollouts: the steps it took are counted, not those asked for)."""
    start, t0 = model.num_timesteps, time.perf_counter()
    model.learn(steps, reset_num_timesteps=False, callback=callback)
    return (model.num_timesteps - start) / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="surveillance")
    p.add_argument("--steps", type=int, default=2400)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--net", default="256,256")
    p.add_argument("--algos", default="sac,madsac,madsac-discrete,sac-discrete,maddpg,maddpg-discrete,ippo,mappo,"
                                        "mappo-discrete,mappo-discrete-keep,mappo-discrete-keep-advised")
    p.add_argument("--rows", action="store_true", help="also time the multi-agent ones at batch / n_agents")
    p.add_argument("--repeat", type=int, default=3,
                   help="timings of each row, taken in turns over all rows (a busy machine slows them alike); the "
                        "median is shown")
    args = p.parse_args()
    net = [int(x) for x in args.net.split(",")]
    rows = []  # (algorithm, batch, label of the batch)
    for algo in args.algos.split(","):
        rows.append((algo, args.batch, str(args.batch)))
        if args.rows and not algo.startswith("sac"):  # SAC (either mode) batches rows, not joint transitions
            b = max(1, args.batch // 3)
            rows.append((algo, b, f"{b} joint (= {3 * b} rows)"))
    print(f"# bench_train: {args.scenario}, nets {net}, batch {args.batch}, {args.steps} agent-steps, 1 torch thread, "
          f"median of {args.repeat} timings taken in turns\n")
    built = [setup(algo, args.scenario, batch, net) for algo, batch, _ in rows]
    times = [[] for _ in rows]
    for _ in range(args.repeat):
        for k, (model, callback, _) in enumerate(built):
            times[k].append(timed(model, callback, args.steps))
    for _, _, env in built:
        env.close()
    print("| algorithm | batch | agent-steps/s | game steps/s | vs sac | vs madsac (same batch) |")
    print("|---|---|---|---|---|---|")
    sps = [float(np.median(t)) for t in times]
    base = next((v for (algo, _, _), v in zip(rows, sps) if algo == "sac"), None)
    # the continuous relaxation's MADSAC at each batch: discrete MADSAC's goal is at least 1.0x it (issue 33)
    madsac = {batch: v for (algo, batch, _), v in zip(rows, sps) if algo == "madsac"}
    for (algo, batch, label), v in zip(rows, sps):
        vs_madsac = f"{v / madsac[batch]:.2f}" if algo.startswith("madsac") and batch in madsac else ""
        print(f"| {algo} | {label} | {v:,.0f} | {v / 3:,.0f} | {f'{v / base:.2f}' if base else ''} | {vs_madsac} |")


if __name__ == "__main__":
    main()
