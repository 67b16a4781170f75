# Area surveillance: search from the knowledge prior; success = the UUV localized (a sonar buoy holds contact).
# Level 1 is the paper's setup (Table 6, section 4.1): 100 x 50 km in 1 km cells, 2 UAVs + 1 helicopter vs 1 UUV.
# Units: km, km/h, minutes; probabilities per look (one look per 0.5 min step).
mode: surveillance
width_km: 100.0
height_km: 50.0
cell_km: 1.0
step_min: 0.5
t_max_min: 30.0
datum_km: [50.0, 25.0]
# Calibrated (see docs/game.md, "Calibration"): with sigma = intel error = 5.8 km the rule team of Algorithm 2 lands at
# 51.0% +- 6.9 / 13.8 min over 200 episodes, next to the paper's 52.0% / 13 min. The prior is honest: its sigma is
# the true spread of the UUV's start around the datum.
prior_sigma_km: 5.8
intel_error_km: 5.8
red_start_km: [40.0, 25.0]
formation_spacing_km: 4.0
d_comm_km: 20.0
d_col_km: 0.5
uav:
  speed_kmh: 180.0        # ~100 kn, a tactical UAV's low-altitude search speed
  endurance_min: 120.0
  camera: {radius_km: 1.5, pd: 0.3, pfa: 0.002}   # EO/IR from ~1 km altitude; a shallow UUV is hard to see
  mad: {radius_km: 1.0, pd: 0.8, pfa: 0.001}      # MAD: short range but sure
helicopter:
  speed_kmh: 220.0        # ~120 kn ASW transit
  sonar_buoys: 6
  torpedoes: 2
  buoy: {radius_km: 2.0, pd: 0.8, pfa: 0.0005}   # passive sonobuoy vs a quiet UUV
uuv:
  speed_kmh: 9.26         # 5 kn patrol
  evasion_speed_kmh: 18.5 # 10 kn sprint
  detect_radius_km: 1.5
  evasion_radius_km: 3.0
levels:
  1: {}
  2:   # faster, warier UUV; worse intelligence; noisier sensors
    intel_error_km: 7.0
    prior_sigma_km: 7.0
    uuv: {speed_kmh: 14.8, evasion_speed_kmh: 25.9, detect_radius_km: 2.5}
    uav: {camera: {pfa: 0.005}, mad: {pfa: 0.002}}
  3:   # fast, wary UUV that keeps evading; poor intelligence that understates its error; false alarms
    intel_error_km: 9.0
    prior_sigma_km: 8.0
    uuv: {speed_kmh: 18.5, evasion_speed_kmh: 33.3, detect_radius_km: 3.5, evasion_duration_min: 10.0}
    uav: {camera: {pfa: 0.01}, mad: {pfa: 0.005}}
    helicopter: {buoy: {pfa: 0.002}}
