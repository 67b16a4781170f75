command: python train.py --algo mappo --hparams hparams/recipes/mappo-plan-resume-advised.yml
  --scenario interception --level 1 --seed 0 --threads 1 --log-dir out/resume-student
  --no-progress
args:
  algo: mappo
  scenario: interception
  level: 1
  timesteps: null
  episodes: null
  seed: 0
  log_dir: out/resume-student
  hparams: hparams/recipes/mappo-plan-resume-advised.yml
  set: []
  n_envs: null
  save_freq: 0
  resume: null
  overwrite: false
  device: cpu
  progress: false
  run_dir: null
  eval_freq: 0
  eval_episodes: 20
algo: mappo
level: 1
seed: 0
n_agents: 3
hparams:
  n_timesteps: 2000000
  n_envs: 8
  learning_rate: 0.0001
  n_steps: 256
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.1
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  action_mode: discrete
  log_std_init: 0.0
  mask_unused_actions: true
  normalize_reward: false
  distill:
    teacher: plan
    teacher_kwargs:
      path: interception-1  # written in on 2026-12-25: the plan team's default then, which it was trained with
      resume_after: 1
    rounds: 4
    episodes: 240
    epochs: 30
    batch_size: 512
    learning_rate: 0.001
    value_timesteps: 150000
    keep: 1.0
    keep_batch_size: 512
    keep_relabel_every: 0
    keep_relabel_episodes: 4
  policy:
    net_arch:
    - 256
    - 256
    activation: tanh
    advice_gain: 0.0
  env_kwargs:
    obs_reports: true
    buoy_reports_known_false: true
    obs_advice: true
    advisor:
      search_buoys: 3
  critic_observes: privileged
scenario:
  name: interception
  mode: interception
  level: 1
  width_km: 100.0
  height_km: 50.0
  cell_km: 1.0
  step_min: 0.5
  t_max_min: 40.0
  datum_km:
  - 55.0
  - 25.0
  prior_sigma_km: 2.0
  prior_uniform_weight: 0.001
  intel_error_km: 1.0
  belief_update: true
  buoy_reports_known_false: true
  reported_course_deg: 0.0
  cue_age_min: 10.0
  protected_point_km:
  - 67.0
  - 25.0
  protect_radius_km: 2.0
  n_uavs: 2
  n_helicopters: 1
  red_start_km:
  - 10.0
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
  obs_advice: true
  advisor:
    search_buoys: 3
    helicopter_waits: centre
    buoy_drop: peak
    late_buoys: []
  obs_reports: true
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
    speed_kmh: 18.5
    evasion_speed_kmh: 27.8
    evasion: true
    detect_radius_km: 1.5
    evasion_radius_km: 3.0
    evasion_duration_min: 5.0
    routes:
    - - - 4.0
        - 3.0
    - - - 4.0
        - -3.0
    - - - 3.0
        - 0.0
  reward:
    target: 5.0
    explore: 0.02
    execution: 1.0
    collision: 1.0
    gain: event
    stores: 1.0
    detect_bonus: 0.0
    localize_bonus: 1.0
    neutralize_bonus: 1.0
    pheromone_deposit: 1.0
    pheromone_evaporation_per_min: 0.02
    team_share: 0.0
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
