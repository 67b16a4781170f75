# MADDPG search space for `train.py --algo maddpg --optimize` (uavsearch/training/tune/space.py): each key a dotted hparams
# path as --set takes it, each value {low, high[, log, step]} or {choices: [...]}.
# MADDPG has no entropy target: its exploration is the Gaussian noise on the actions (default 0.1).
exploration_noise: {low: 0.02, high: 0.5, log: true}
# The reward weights (uavsearch/scenario.py RewardSpec; defaults 5, 0.02, 1, 1, 1, 0, 1, 1, 0), log-uniform where
# a weight spans decades. neutralize_bonus pays only where a kill can happen (countermeasures: surveillance and
# interception end at localization), so there it should come out unimportant.
env_kwargs.reward.target: {low: 0.5, high: 20.0, log: true}         # l1, R_target
env_kwargs.reward.explore: {low: 0.001, high: 0.2, log: true}       # l2, R_explore (pheromone)
env_kwargs.reward.execution: {low: 0.1, high: 5.0, log: true}       # l3, C_exec (time and fuel)
env_kwargs.reward.collision: {low: 0.1, high: 5.0, log: true}       # l4, C_collision
env_kwargs.reward.stores: {low: 0.0, high: 3.0}                     # price of a buoy or weapon let go (in C_exec)
env_kwargs.reward.detect_bonus: {low: 0.0, high: 2.0}               # first true detection
env_kwargs.reward.localize_bonus: {low: 0.0, high: 5.0}             # localization
env_kwargs.reward.neutralize_bonus: {low: 0.0, high: 5.0}           # neutralization
env_kwargs.reward.team_share: {low: 0.0, high: 1.0}                 # 0: own reward, 1: the team mean
