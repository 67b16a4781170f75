# MADSAC search space for `train.py --algo madsac --optimize` (uavsearch/training/tune/space.py): each key a dotted hparams
# path as --set takes it, each value {low, high[, log, step]} or {choices: [...]}.
# MADSAC acts on discrete actions by default (hparams/madsac.yml): its entropy target is target_entropy_ratio x
# log|A| (16 actions a UAV, 32 the helicopter; 0.7 by default, 0.3 collapsed and 0.9 stayed near-uniform at 60k
# agent-steps), target_entropy being the continuous relaxation's. Then the learner's own settings (issue 33: a study
# able to find a better one searches more than the entropy target and the reward weights).
target_entropy_ratio: {low: 0.4, high: 0.95}
uniform_exploration: {low: 0.0, high: 0.2}                          # share of collection steps played at random
learning_rate: {low: 0.0001, high: 0.003, log: true}               # Table 7: 0.001
tau: {low: 0.002, high: 0.05, log: true}                            # polyak rate of the target critics
batch_size: {choices: [43, 86, 171]}                                # joint transitions (x 3 agents: 128, 256, 512)
gamma: {low: 0.9, high: 0.995}
n_steps: {choices: [1, 3]}                                          # n-step returns
gradient_steps: {choices: [1, 2]}                                   # per collection step of every row
policy.net_arch: {choices: [[128, 128], [256, 256], [256, 256, 256]]}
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
