"""Analysis beyond the table: the search bound on detection (:mod:`~uavsearch.analysis.search_bound`) and the
critic probe (:mod:`~uavsearch.analysis.critic_probe`). Each is also a command line, ``python -m
uavsearch.analysis.NAME``. Above evaluation."""
