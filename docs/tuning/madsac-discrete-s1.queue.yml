# Trials queued into the discrete MADSAC study (madsac-discrete-s1) by hand, session of 2026-12-25, after 20 complete
# trials: every TPE proposal had scored 0.22-0.34 against the untuned recipe's 0.4875 (trial 0), and TPE drew far
# from trial 0 (learning rate 1e-4..6e-4, n_steps 3, small execution weights). These ask which half of trial 0 makes
# its score: its learner settings or its reward weights (a 2x2 with trial 26, TPE's best), and two of its neighbours.
# The first four went in as trials 35-38; `train.py --optimize ... --enqueue docs/tuning/madsac-discrete-s1.queue.yml` queues
# them again only where the study lacks them (Optuna's skip_if_exists).
trials:
- why: 'factorial: trial 0''s learner settings, trial 26''s reward weights'
  from_trial: 0
  params:
    env_kwargs.reward.target: 2.776059679141975
    env_kwargs.reward.explore: 0.0022092356360352648
    env_kwargs.reward.execution: 0.15115595411480415
    env_kwargs.reward.collision: 1.4959612452874478
    env_kwargs.reward.stores: 0.9093428914973526
    env_kwargs.reward.detect_bonus: 0.837472004986953
    env_kwargs.reward.localize_bonus: 2.115980824879154
    env_kwargs.reward.neutralize_bonus: 1.4261060425142462
    env_kwargs.reward.team_share: 0.8730122132180007
- why: 'factorial: trial 26''s learner settings, trial 0''s reward weights'
  from_trial: 26
  params:
    env_kwargs.reward.target: 5.0
    env_kwargs.reward.explore: 0.02
    env_kwargs.reward.execution: 1.0
    env_kwargs.reward.collision: 1.0
    env_kwargs.reward.stores: 1.0
    env_kwargs.reward.detect_bonus: 0.0
    env_kwargs.reward.localize_bonus: 1.0
    env_kwargs.reward.neutralize_bonus: 1.0
    env_kwargs.reward.team_share: 0.0
- why: 'neighbour of trial 0: n_steps 3'
  from_trial: 0
  params:
    n_steps: 3
- why: 'neighbour of trial 0: learning_rate 3e-4'
  from_trial: 0
  params:
    learning_rate: 0.0003
# Then (05:30): trial 35 was pruned at its first evaluation (0.2225; its seeds 0.07 and 0.375) and trial 36 completed
# at 0.465 against trial 26's 0.3375: trial 0's reward weights, not its learner settings, carry its score. Which of
# them? The three where TPE's trials differ most from trial 0, one at a time (trials 39-41):
- why: 'one weight of trial 0 at a time: team_share 0.8 (TPE''s trials 0.4-0.9)'
  from_trial: 0
  params: {env_kwargs.reward.team_share: 0.8}
- why: 'one weight of trial 0 at a time: execution 0.2 (TPE''s trials 0.1-0.3)'
  from_trial: 0
  params: {env_kwargs.reward.execution: 0.2}
- why: 'one weight of trial 0 at a time: detect_bonus 1.0 (TPE''s trials 0.6-1.6)'
  from_trial: 0
  params: {env_kwargs.reward.detect_bonus: 1.0}
# Then (third session of 2026-12-25, 07:50): 28 complete, and the best four (0, 36, 41, 38) all
# hold trial 0's reward weights. Near them TPE has tried almost nothing of the learner's own settings: every complete
# trial has batch 86 or 43 and one gradient step, and none near trial 0's weights has a long horizon, a small entropy
# target or a deeper net. One of those at a time from trial 0 (a coordinate step around the incumbent; TPE draws the
# rest):
- why: 'one learner setting of trial 0 at a time: gamma 0.99 (trial 0 0.95)'
  from_trial: 0
  params: {gamma: 0.99}
- why: 'one learner setting of trial 0 at a time: target_entropy_ratio 0.5 (trial 0 0.7; alpha rising late was the seed-to-seed failure)'
  from_trial: 0
  params: {target_entropy_ratio: 0.5}
- why: 'one learner setting of trial 0 at a time: batch 171 joint transitions (trial 0 86)'
  from_trial: 0
  params: {batch_size: 171}
- why: 'one learner setting of trial 0 at a time: net [256, 256, 256] (trial 0 [256, 256])'
  from_trial: 0
  params: {policy.net_arch: [256, 256, 256]}
- why: 'one learner setting of trial 0 at a time: tau 0.003 (trial 0 0.01)'
  from_trial: 0
  params: {tau: 0.003}
- why: 'one reward weight of trial 0 at a time: target 10 (trial 0 5; the study''s range 0.5-20)'
  from_trial: 0
  params: {env_kwargs.reward.target: 10.0}
# Then (08:10): trial 49 (trial 0 with gamma 0.99) completed at 0.5575, the study's best, and TPE's trial 48
# (gamma 0.963, learning rate 4.9e-4, team_share 0.13) at 0.55. Two steps from trial 49, after the five above:
- why: 'one setting of trial 49 (trial 0, gamma 0.99) at a time: gamma 0.995, the top of the range'
  from_trial: 49
  params: {gamma: 0.995}
- why: 'one setting of trial 49 at a time: learning_rate 3e-4 (trial 38, trial 0 with it, peaked at 0.665 on a seed)'
  from_trial: 49
  params: {learning_rate: 0.0003}
