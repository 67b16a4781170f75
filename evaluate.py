"""Evaluate Red teams on a scenario and write the paper's table (OUT/table.md, OUT/table.csv).

    python evaluate.py --baselines rule,greedy,random --scenario surveillance --level 1 --episodes 200 --seed 0 --out OUT
"""

from __future__ import annotations

import sys

from uavsearch.cli import evaluate_main

if __name__ == "__main__":
    sys.exit(evaluate_main(sys.argv[1:]))
