# MADSAC (paper section 3.7, Algorithm 1, Table 7). Keyed by scenario name; every entry merges into `default`.
# Timesteps count agent-steps (rows of the VecEnv): one step of one game copy = n_agents timesteps.
default:
  n_timesteps: 360000       # ~2,000 team episodes of 60 steps with 3 agents (the paper trains 2,000 episodes)
  n_envs: 4
  learning_rate: 0.001      # Table 7: actor and critic
  buffer_size: 100000       # Table 7
  batch_size: 86            # joint transitions: 86 x 3 agents = 258 agent transitions, Table 7's 256 (as SAC)
  gamma: 0.95               # Table 7
  tau: 0.01                 # Table 7 says 0.001: with ~30k gradient steps in 2,000 episodes the target nets
                            # then lag ~1,000 steps and values barely propagate (measured, see docs/training.md)
  learning_starts: 3000
  train_freq: 1
  gradient_steps: 1
  action_mode: discrete     # the paper's actions: one categorical over the unit's joint own action (8 headings x
                            # its switches; uavsearch.algos.madsac.discrete); continuous: the relaxation (a Box)
  ent_coef: auto_0.02       # start alpha at 0.02, not 1: rewards are ~0.05 per step, so alpha = 1 keeps the policy
                            # random for ~25k steps (measured: SAC 22% vs 11% success in its first 100 episodes)
  target_entropy_ratio: 0.7 # discrete: the entropy target, a fraction of log |A| (16 actions a UAV, 32 the
                            # helicopter); at 60k agent-steps 0.3 collapsed, 0.5 and 0.7 learned on one seed of two
  uniform_exploration: 0.05 # discrete: 5% of an agent's steps at random, so that the helicopter's buoy is still
                            # tried once the policy gave it up (without: 0% success on one seed of two; with: 39-62%)
  target_entropy: -2.0      # continuous: -dim(A) / 2; at -dim(A) = -4 the policy turned near-deterministic within
                            # ~20k steps, before the critic knew anything (alpha fell to 0.001)
  n_critics: 2              # the twin critic (the min of the two is the target); 1 for the ablation
  actor_average: 0.0        # discrete: > 0 plays a Polyak average of the actor (this rate per actor update);
                            # 0.001 smoothed the checkpoints' swings but did not raise success (docs/tuning.md)
  policy_delay: 2           # delayed actor updates (section 3.7.1)
  policy_gradient: own      # actor loss with agent i's action from the actor, the others' from the buffer
                            # (MADDPG's form; 'joint', all from the actor, let the critic be exploited)
  critic_observes: joint    # the twin critic sees every agent's observation (own: only the agent's; state: the
                            # agent's own and the env's state(); the actions are joint in all three)
  n_steps: 1                # n-step returns (3 was tried: no gain, docs/research_log.md)
  actor_starts: 0           # gradient steps of the critic alone before the actor's first update
  advice_weight: 0.0        # the advised actor's price for leaving the advice (needs policy.advice_gain > 0)
  policy:
    net_arch: [256, 256]
    activation: relu
    advice_gain: 0.0        # > 0 with env_kwargs.obs_advice: true: the advised actor (docs/training.md)
surveillance: {}
interception: {}
countermeasures: {}
