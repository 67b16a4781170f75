# Coordinated countermeasures: the whole chain against an evading UUV: detect (UAV sensors), localize (sonar buoys),
# neutralize (a weapon release near the UUV). Success = neutralized. No weapon left = the team can no longer act.
mode: countermeasures
t_max_min: 40.0
step_min: 0.5
datum_km: [50.0, 25.0]
prior_sigma_km: 5.8
intel_error_km: 5.8
red_start_km: [40.0, 25.0]
helicopter:
  sonar_buoys: 8
  torpedoes: 3
  weapon_pk_max: 0.9
  weapon_sigma_km: 1.0     # a lightweight torpedo's seeker acquires within about a km of its entry point
uuv:
  speed_kmh: 9.26
  evasion_speed_kmh: 18.5
  detect_radius_km: 2.0
  evasion_radius_km: 3.0
levels:
  1: {}
  2:
    intel_error_km: 7.0
    prior_sigma_km: 7.0
    uuv: {speed_kmh: 14.8, evasion_speed_kmh: 25.9, detect_radius_km: 3.0}
    helicopter: {torpedoes: 2}
  3:
    intel_error_km: 9.0
    prior_sigma_km: 8.0
    uuv: {speed_kmh: 18.5, evasion_speed_kmh: 33.3, detect_radius_km: 4.0, evasion_duration_min: 10.0}
    helicopter: {torpedoes: 2, weapon_sigma_km: 0.7}
    uav: {camera: {pfa: 0.01}}
