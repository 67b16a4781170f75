scenario: surveillance
level: 1
headings:
- [1, 0, 0, 6, 0, 7, 0, 0, 0, 0, 1, 1, 0, 1, 2, 1, 3, 2, 2, 3, 3, 3, 3, 3, 5, 3, 4, 4, 6, 5, 6, 6, 6, 6, 6, 6, 6, 6, 0, 7, 7, 7, 0, 1, 0, 0, 2, 1, 2, 1, 0, 1, 1, 3, 3, 3, 3, 2, 4, 4]
- [0, 0, 1, 1, 1, 0, 0, 0, 0, 6, 0, 0, 2, 3, 3, 4, 4, 3, 4, 4, 3, 4, 5, 7, 7, 6, 5, 6, 5, 7, 6, 5, 3, 4, 6, 6, 7, 0, 7, 1, 0, 6, 5, 0, 0, 7, 0, 0, 1, 0, 0, 1, 1, 1, 7, 0, 0, 2, 1, 2]
buoys:
- [41.38226093733157, 28.56247312399724]
- [46.57265812454651, 26.28005330768031]
- [49.443546330080636, 23.23268478830707]
- [52.96587199357946, 23.93337423888998]
made_by:
  tool: python -m uavsearch.experiments.openloop
  start: uavsearch/teams/plans/surveillance-1-4buoys.yml
  particles: 30000
  iterations: 5000
  evasion: exact
  seed: 1
  played_with:
    helicopter_waits: uav
    buoy_drop: cover
    late_buoys: [26.0, 28.0]
  particle_seeds: 300000000..
  held_out_seeds: 300100000..
  score: 0.77411
