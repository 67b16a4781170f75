"""Analysis beyond the table: the search bound on detection (:mod:`~uavsearch.analysis.search_bound`), the
critic probe (:mod:`~uavsearch.analysis.critic_probe`) and the rollout operator's probe
(:mod:`~uavsearch.analysis.operator_probe`). Each is also a command line, ``python -m
uavsearch.analysis.NAME``. Above evaluation."""
