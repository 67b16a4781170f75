"""Analysis beyond the table: the search bound on detection (:mod:`~uavsearch.analysis.search_bound`), the
critic probe (:mod:`~uavsearch.analysis.critic_probe`) and the rollout operator's probe
(:mod:`~uavsearch.analysis.operator_probe`) and rows of separate evaluations paired (:mod:`~uavsearch.analysis.paired`). Each is also a command line, ``python -m
uavsearch.analysis.NAME``. Above evaluation."""
