scenario: surveillance
level: 1
headings:
- [1, 1, 0, 0, 0, 0, 0, 0, 6, 6, 4, 5, 3, 4, 5, 6, 0, 0, 0, 0, 0, 7, 5, 5, 4, 4, 4, 4, 3, 4, 2, 3, 2, 3, 1, 1, 0, 0, 0, 0, 0, 0, 0, 2, 2, 2, 3, 3, 1, 2, 4, 4, 3, 3, 3, 4, 5, 3, 4, 7]
- [0, 1, 0, 0, 1, 1, 1, 0, 0, 7, 6, 0, 6, 6, 6, 5, 6, 7, 1, 1, 1, 2, 2, 2, 3, 3, 3, 3, 3, 4, 4, 4, 2, 1, 0, 0, 0, 7, 7, 1, 7, 6, 7, 0, 6, 6, 3, 4, 6, 6, 6, 6, 6, 7, 0, 0, 2, 2, 2, 1]
buoys:
- [43.2978, 28.647]
- [49.4239, 26.3679]
made_by: {tool: python -m uavsearch.experiments.openloop, start: greedy, particles: 10000, iterations: 3000, alpha: 0.7, seed: 0, particle_seeds: 300000000.., held_out_seeds: 300100000.., score: 0.73201}
