"""Which episodes serve what. Episode k of an evaluation is played with seed SEED + k; the seeds fall in blocks:

- ``table8``: 0..199, the paper's Table 8 and every other table;
- ``tuning``: 10,000..89,999, for tuning, screening and probes: anything that chooses;
- ``confirmation``: 90,000..94,999, for final claims only, never to choose anything (``evaluate.py
  --episodes-block confirmation``);
- training seeds (:data:`uavsearch.envs.vec.TRAIN_SEED_BASE`, 100,000,000 up) and the planners' own seeds
  (300,000,000 up) lie apart from all three.
"""

from __future__ import annotations

BLOCKS = {"table8": range(0, 200), "tuning": range(10_000, 90_000), "confirmation": range(90_000, 95_000)}


def block_text(name: str) -> str:
    r = BLOCKS[name]
    return f"{r.start:,}..{r.stop - 1:,}"


def check_inside(name: str, seed: int, episodes: int, what: str) -> None:
    """ValueError naming ``what`` unless episodes ``seed .. seed + episodes - 1`` all lie in block ``name``."""
    r = BLOCKS[name]
    if not (r.start <= seed and seed + episodes <= r.stop):
        raise ValueError(f"{what}: episodes {seed:,}..{seed + episodes - 1:,} leave the {name} block; allowed: "
                         f"seeds inside {block_text(name)} ({len(r):,} episodes)")
