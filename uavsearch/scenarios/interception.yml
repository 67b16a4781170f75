# Summoned interception: the team is called from a base 45 km away by a cue that is cue_age_min old.
# The prior is the furthest-on circle (radius = UUV speed x cue age) around the cue; the UUV heads for the protected
# point. Success = localized before the UUV comes within protect_radius_km of the protected point, and before T_max.
mode: interception
t_max_min: 40.0
step_min: 0.5
datum_km: [55.0, 25.0]
prior_sigma_km: 2.0
intel_error_km: 1.0
cue_age_min: 10.0
reported_course_deg: 0.0
protected_point_km: [67.0, 25.0]
protect_radius_km: 2.0
red_start_km: [10.0, 25.0]
formation_spacing_km: 4.0
uav:
  camera: {radius_km: 1.5, pd: 0.3, pfa: 0.002}
  mad: {radius_km: 1.0, pd: 0.8, pfa: 0.001}
helicopter:
  sonar_buoys: 6
  torpedoes: 2
uuv:
  speed_kmh: 18.5         # 10 kn transit to the objective
  evasion_speed_kmh: 27.8 # 15 kn
  detect_radius_km: 1.5
  routes:
    - [[4.0, 3.0]]
    - [[4.0, -3.0]]
    - [[3.0, 0.0]]
levels:
  1: {}
  2:
    cue_age_min: 15.0
    intel_error_km: 2.0
    uuv: {detect_radius_km: 2.5}
    uav: {camera: {pfa: 0.005}}
  3:
    cue_age_min: 20.0
    intel_error_km: 3.0
    uuv: {speed_kmh: 22.2, evasion_speed_kmh: 33.3, detect_radius_km: 3.5, evasion_duration_min: 10.0}
    uav: {camera: {pfa: 0.01}, mad: {pfa: 0.005}}
