scenario: interception
level: 1
headings:
- [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 7, 0, 0, 2, 0, 0, 0, 1, 1, 2, 1, 0, 0, 1, 0, 7, 0, 6, 0, 1, 7, 5, 1, 2, 3, 1, 3, 4, 0, 4, 0, 3, 4, 0, 3, 0, 2, 6, 2, 2, 6, 5, 1, 2, 0,
  6, 2, 4, 6, 3, 6, 0, 4, 5, 6, 6, 3, 6]
- [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0, 7, 0, 7, 7, 7, 0, 0, 0, 3, 7, 0, 1, 5, 0, 7, 0, 4, 4, 6, 3, 1, 5, 1, 0, 7, 1, 5, 0, 0, 5, 2, 5, 2, 6, 2, 0, 4, 5, 6, 0,
  5, 3, 4, 0, 5, 1, 0, 7, 3, 1, 5, 4, 3]
buoys:
- [58.505014585194644, 23.60635709252017]
- [61.42800195870407, 24.821951347207985]
- [63.25428661998459, 25.164301803304095]
made_by:
  steps: [python -m uavsearch.experiments.openloop --scenario interception --level 1 --start uavsearch/teams/plans/interception-1.yml --particles 10000 --iterations 3000 --seed 0 --out interception-1-deadline.yml]
  why: interception-1 searched again on the score that stops at the step each particle reaches the protected point (openloop.arrival); interception-1's own search scored 1.0 without that cut
  played_with: {resume_after: 1}
  particle_seeds: 300000000..
  held_out_seeds: 300100000..
  score: 0.99656
  held_out_score: 0.9967
  held_out_p_detected: 0.9967
  start_held_out_p_detected: 0.994
