"""Training throughput: agent-steps (and game steps) per second for every learner, same nets (and batch, off-policy).

    python benchmarks/bench_train.py [--scenario surveillance] [--steps 2400] [--batch 256] [--net 256,256]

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
dead switch masked as ``train.py`` does).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

ADVISED = Path(__file__).resolve().parents[1] / "models" / "mappo-plan4-advised"  # the shipped student


def bench(algo: str, scenario: str, steps: int, batch: int, net: list[int], n_envs: int = 4) -> float:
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
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False, callback=callback)
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="surveillance")
    p.add_argument("--steps", type=int, default=2400)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--net", default="256,256")
    p.add_argument("--algos", default="sac,madsac,madsac-discrete,sac-discrete,maddpg,maddpg-discrete,ippo,mappo,"
                                        "mappo-discrete,mappo-discrete-keep,mappo-discrete-keep-advised")
    p.add_argument("--rows", action="store_true", help="also time the multi-agent ones at batch / n_agents")
    args = p.parse_args()
    net = [int(x) for x in args.net.split(",")]
    print(f"# bench_train: {args.scenario}, nets {net}, batch {args.batch}, {args.steps} agent-steps, 1 torch thread\n")
    print("| algorithm | batch | agent-steps/s | game steps/s | vs sac |")
    print("|---|---|---|---|---|")
    results = {}
    for algo in args.algos.split(","):
        sps = bench(algo, args.scenario, args.steps, args.batch, net)
        results[algo] = sps
        base = results.get("sac")
        print(f"| {algo} | {args.batch} | {sps:,.0f} | {sps / 3:,.0f} | {sps / base:.2f} |" if base else
              f"| {algo} | {args.batch} | {sps:,.0f} | {sps / 3:,.0f} | |", flush=True)
        if args.rows and not algo.startswith("sac"):  # SAC (either mode) batches rows, not joint transitions
            b = max(1, args.batch // 3)
            sps = bench(algo, args.scenario, args.steps, b, net)
            print(f"| {algo} | {b} joint (= {3 * b} rows) | {sps:,.0f} | {sps / 3:,.0f} | "
                  f"{sps / base:.2f} |" if base else f"| {algo} | {b} | {sps:,.0f} | |", flush=True)


if __name__ == "__main__":
    main()
