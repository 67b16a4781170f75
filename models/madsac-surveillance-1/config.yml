command: python train.py --algo madsac --scenario surveillance --level 1 --seed 100
  --timesteps 1000000 --episodes 2000 --hparams out/tune/optuna/madsac-discrete-s1/retrain/trial_0058.yml
  --save-freq 50000
args:
  algo: madsac
  scenario: surveillance
  level: 1
  timesteps: 1000000
  episodes: 2000
  seed: 100
  log_dir: out/tune/optuna/madsac-discrete-s1/retrain/trial_0058
  hparams: out/tune/optuna/madsac-discrete-s1/retrain/trial_0058.yml
  set: []
  n_envs: null
  save_freq: 50000
  resume: null
  overwrite: false
  device: cpu
  progress: false
  run_dir: null
  eval_freq: 0
  eval_episodes: 200
algo: madsac
level: 1
seed: 100
n_agents: 3
hparams:
  n_timesteps: 1000000
  n_envs: 4
  learning_rate: 0.0008796917192554915
  buffer_size: 100000
  batch_size: 86
  gamma: 0.9582755867590277
  tau: 0.008121587032677543
  learning_starts: 3000
  train_freq: 1
  gradient_steps: 1
  n_steps: 1
  action_mode: discrete
  uniform_exploration: 0.04692013804265949
  mask_unused_actions: true
  policy:
    net_arch:
    - 256
    - 256
    activation: relu
    advice_gain: 0.0
  env_kwargs:
    reward:
      target: 9.247254534613244
      explore: 0.014982981547372758
      execution: 1.62561017447111
      collision: 1.404094711952346
      stores: 1.2693485487613585
      detect_bonus: 0.04815211617430612
      localize_bonus: 0.14484082019994993
      neutralize_bonus: 0.32634794986984383
      team_share: 0.12102468579745271
  ent_coef: auto_0.02
  target_entropy: -2.0
  target_entropy_ratio: 0.4267137813472529
  n_critics: 2
  policy_delay: 2
  policy_gradient: own
  critic_observes: joint
  actor_starts: 0
  advice_weight: 0.0
  advice_weight_per_agent: []
scenario:
  name: surveillance
  mode: surveillance
  level: 1
  width_km: 100.0
  height_km: 50.0
  cell_km: 1.0
  step_min: 0.5
  t_max_min: 30.0
  datum_km:
  - 50.0
  - 25.0
  prior_sigma_km: 5.8
  prior_uniform_weight: 0.001
  intel_error_km: 5.8
  belief_update: true
  buoy_reports_known_false: false
  reported_course_deg: null
  cue_age_min: 0.0
  protected_point_km: null
  protect_radius_km: 2.0
  n_uavs: 2
  n_helicopters: 1
  red_start_km:
  - 40.0
  - 25.0
  formation_spacing_km: 4.0
  d_comm_km: 20.0
  d_col_km: 0.5
  collision_avoidance: true
  n_headings: 8
  obs_patch_cells: 11
  state_pool_cells: 5
  obs_context_cells: 5
  obs_context_block_cells: 5
  peak_radius_km: 2.0
  obs_advice: false
  advisor:
    search_buoys: 0
    helicopter_waits: centre
    buoy_drop: peak
    late_buoys: []
  obs_reports: false
  uav:
    speed_kmh: 180.0
    endurance_min: 120.0
    mad_extra_burn: 0.25
    camera:
      radius_km: 1.5
      pd: 0.3
      pfa: 0.002
    mad:
      radius_km: 1.0
      pd: 0.8
      pfa: 0.001
  helicopter:
    speed_kmh: 220.0
    endurance_min: 120.0
    sonar_buoys: 6
    torpedoes: 2
    buoy:
      radius_km: 2.0
      pd: 0.8
      pfa: 0.0005
    weapon_pk_max: 0.9
    weapon_sigma_km: 0.7
  uuv:
    speed_kmh: 9.26
    evasion_speed_kmh: 18.5
    evasion: true
    detect_radius_km: 1.5
    evasion_radius_km: 3.0
    evasion_duration_min: 5.0
    routes:
    - - - 12.0
        - 0.0
      - - 24.0
        - 4.0
    - - - -12.0
        - 0.0
      - - -24.0
        - -4.0
    - - - 6.0
        - 10.0
      - - 12.0
        - 20.0
    - - - -6.0
        - -10.0
      - - -12.0
        - -20.0
    - - - 6.0
        - -10.0
      - - 12.0
        - -20.0
    - - - -6.0
        - 10.0
      - - -12.0
        - 20.0
  reward:
    target: 9.247254534613244
    explore: 0.014982981547372758
    execution: 1.62561017447111
    collision: 1.404094711952346
    gain: event
    stores: 1.2693485487613585
    detect_bonus: 0.04815211617430612
    localize_bonus: 0.14484082019994993
    neutralize_bonus: 0.32634794986984383
    pheromone_deposit: 1.0
    pheromone_evaporation_per_min: 0.02
    team_share: 0.12102468579745271
resumed_from: null
start_timesteps: 0
resumes: []
versions:
  python: 3.11.7
  uavsearch: 0.1.0
  stable_baselines3: 2.9.2
  supersuit: 3.11.0
  gymnasium: 1.4.0
  pettingzoo: 1.27.0
  torch: 2.13.0+cpu
device: cpu
