"""The game as environments: the PettingZoo ParallelEnv (:mod:`~uavsearch.envs.parallel`), its drawing
(:mod:`~uavsearch.envs.render`), the single-controller gymnasium env (:mod:`~uavsearch.envs.centralized`) and the
SuperSuit / SB3 vectorization for parameter-shared learners (:mod:`~uavsearch.envs.vec`).

Below the teams, the learners, training and evaluation; above the game (:mod:`uavsearch.game`) and the scenario.
"""
