scenario: surveillance
level: 1
headings:
- [1, 0, 0, 1, 0, 0, 0, 0, 6, 5, 4, 3, 5, 6, 4, 6, 0, 0, 0, 0, 0, 7, 5, 5, 4, 4, 4, 4, 3, 3, 3, 2, 4, 2, 2, 0, 0, 1, 0, 0, 0, 0, 0, 2, 2, 2, 3, 5, 2, 2, 3, 4, 3, 3, 2, 4, 3, 5, 6, 7]
- [0, 0, 0, 0, 1, 1, 1, 1, 7, 6, 0, 0, 6, 6, 6, 5, 6, 7, 1, 1, 1, 2, 2, 2, 3, 3, 3, 3, 3, 4, 4, 4, 2, 1, 0, 0, 0, 7, 7, 0, 1, 7, 7, 6, 6, 3, 4, 4, 6, 6, 7, 6, 5, 6, 0, 0, 1, 2, 1, 1]
buoys:
- [40.2899, 28.9403]
- [46.1103, 27.9551]
made_by: {tool: out/diag/openloop.py (the prototype of python -m uavsearch.experiments.openloop), start: greedy, particles: 10000, alpha: 0.5, particle_seeds: 300000000..}
