"""Draw the README's picture of the game: one episode of a team as a PNG strip of its first and last frames.

    python docs/make_game_picture.py                      # greedy, surveillance level 1, episode 5
    python docs/make_game_picture.py --team rule --scenario interception --level 2 --seed 3 --out /tmp/rule.png

Each frame is ``env.render()`` (``uavsearch.envs.render.Renderer``): the belief map with every unit's track, the buoys
with their range, the datum and the true UUV track (which the team never sees); the side panel is the pheromone
(visited ground). The first frame shows the knowledge prior before the search, the last the belief when the episode
ended. Everything comes from the seeded episode, so a rerun draws the same picture.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import uavsearch
from uavsearch.envs.render import write_strip
from uavsearch.teams import TEAMS, make_team

HERE = Path(__file__).resolve().parent


def draw(team: str, scenario: str, level: int, seed: int, out: Path, n_frames: int = 2) -> dict:
    """Play episode ``seed`` of ``scenario`` / ``level`` with ``team`` and write ``n_frames`` evenly spaced frames
    (first and last included) side by side to ``out``.

    :return: the last step's info of the first agent (detected, localized, success, completion_min, ...)
    """
    env = uavsearch.parallel_env(scenario, level=level, render_mode="rgb_array")
    policy = make_team(team, env, seed=seed)
    obs, infos = env.reset(seed=seed)
    frames = [env.render()]
    info = {}
    while env.agents:
        actions, _ = policy.predict(obs)
        obs, _, _, _, infos = env.step(actions)
        info = infos[env.possible_agents[0]]
        frames.append(env.render())
    out.parent.mkdir(parents=True, exist_ok=True)
    write_strip(frames, out, n=n_frames)
    env.close()
    return info


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--team", default="greedy", choices=sorted(TEAMS))
    p.add_argument("--scenario", default="surveillance")
    p.add_argument("--level", type=int, default=1)
    p.add_argument("--seed", type=int, default=5, help="the episode's reset seed (evaluation episode k is seed k)")
    p.add_argument("--frames", type=int, default=2, help="frames in the strip, first and last included")
    p.add_argument("--out", type=Path, default=HERE / "img" / "greedy_surveillance_1_episode5.png")
    a = p.parse_args(argv)
    info = draw(a.team, a.scenario, a.level, a.seed, a.out, a.frames)
    keys = ("detected", "localized", "neutralized", "success", "completion_min")
    print(f"wrote {a.out}: " + ", ".join(f"{k}={info.get(k)}" for k in keys))


if __name__ == "__main__":
    main()
