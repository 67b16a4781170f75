scenario: surveillance
level: 1
headings:
- [0, 0, 0, 0, 1, 2, 4, 2, 2, 2, 1, 1, 0, 7, 1, 0, 6, 0, 2, 0, 6, 0, 6, 6, 6, 6, 6, 6, 6, 5, 4, 5, 5, 5, 4, 3, 5, 4, 3, 4, 2, 1, 7, 2, 2, 3, 2, 3, 2, 2, 3, 1, 0, 1, 7, 1, 0, 7, 0, 0]
- [0, 0, 6, 5, 6, 7, 0, 0, 0, 7, 7, 0, 1, 1, 1, 1, 7, 1, 7, 0, 2, 2, 1, 1, 4, 2, 2, 3, 3, 4, 3, 4, 4, 5, 2, 2, 4, 4, 6, 3, 4, 4, 2, 1, 0, 1, 0, 1, 0, 6, 0, 0, 0, 5, 7, 6, 5, 7, 6, 5]
buoys:
- [41.38226093733157, 28.56247312399724]
- [46.57265812454651, 26.28005330768031]
- [51.02487460397033, 22.551473181444496]
- [52.96587199357946, 23.93337423888998]
made_by:
  steps: ['python -m uavsearch.experiments.beam --start uavsearch/teams/plans/surveillance-1-4buoys-late.yml --fresh --score detection --particles 10000 --beam 2000 --bin-km 0.5 --alpha 0.5 --rounds 3 --helicopter-waits
      uav --buoy-drop cover --late-buoys 26,28 --out beam.yml', 'python -m uavsearch.experiments.openloop --start beam.yml --helicopter-waits uav --buoy-drop cover --late-buoys 26,28 --particles 10000 --iterations
      3000 --seed 0 --out surveillance-1-beam.yml']
  played_with:
    helicopter_waits: uav
    buoy_drop: cover
    late_buoys: [26, 28]
  particle_seeds: 300000000..
  held_out_seeds: 300100000..
  score: 0.80342
  held_out_score: 0.7976
  held_out_p_detected: 0.8218
