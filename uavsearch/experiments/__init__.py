"""Experiment tools: a reproduction of the paper as lists of runs (:mod:`.runs`), its pieces and command line
(:mod:`.reproduce`, ``python -m uavsearch.reproduce``) and its figures (:mod:`.plots`)."""
