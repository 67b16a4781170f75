"""Command lines behind the thin top-level scripts ``evaluate.py`` (and, later, ``train.py``)."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from uavsearch.config import ConfigError
from uavsearch.scenario import load_scenario


def _parse_list(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def evaluate_parser() -> argparse.ArgumentParser:
    from uavsearch.teams import TEAMS

    p = argparse.ArgumentParser(prog="evaluate.py", description="Evaluate Red teams; writes OUT/table.md and OUT/table.csv.")
    p.add_argument("--baselines", default="rule,greedy,random",
                   help=f"comma-separated non-learned teams, from: {', '.join(TEAMS)} (default: %(default)s)")
    p.add_argument("--scenario", default="surveillance", help="a shipped scenario name or a YAML path")
    p.add_argument("--level", type=int, default=1)
    p.add_argument("--episodes", type=int, default=200, help="episodes per team (and per seed)")
    p.add_argument("--seed", type=int, default=0, help="episode k runs with seed SEED + k")
    p.add_argument("--action-mode", default="continuous", choices=["continuous", "discrete"])
    p.add_argument("--out", default="out/eval", help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def evaluate_main(argv: list[str]) -> int:
    from tqdm.auto import tqdm

    from uavsearch import evaluation
    from uavsearch.parallel import SearchParallelEnv
    from uavsearch.teams import TEAMS, make_team

    args = evaluate_parser().parse_args(argv)
    teams = _parse_list(args.baselines)
    bad = [t for t in teams if t not in TEAMS]
    if bad or not teams:
        print(f"evaluate.py: error: --baselines: unknown team(s) {bad}; allowed: {', '.join(TEAMS)}", file=sys.stderr)
        return 2
    if args.episodes < 1:
        print("evaluate.py: error: --episodes must be at least 1", file=sys.stderr)
        return 2
    try:
        sc = load_scenario(args.scenario, args.level)
    except ConfigError as err:
        print(f"evaluate.py: error: {err}", file=sys.stderr)
        return 2

    def make_env():
        return SearchParallelEnv(sc, sc.level, args.action_mode)

    rows = []
    with tqdm(total=args.episodes * len(teams), desc="evaluate", unit="ep", disable=args.no_progress) as bar:
        for name in teams:
            bar.set_postfix_str(name)
            eps = evaluation.evaluate(make_env, lambda env, seed, name=name: make_team(name, env, seed), args.episodes,
                                      args.seed, progress=bar)
            rows.append(evaluation.summarize(name, sc.name, sc.level, {args.seed: eps}))
    csv_path, md_path = evaluation.write_table(rows, args.out)
    out = Path(args.out)
    (out / "command.txt").write_text(" ".join(shlex.quote(a) for a in ["python", "evaluate.py", *argv]) + "\n")
    (out / "args.json").write_text(json.dumps(vars(args), indent=2) + "\n")
    print(evaluation.format_summary(rows))
    print(f"wrote {md_path} and {csv_path}")
    return 0
