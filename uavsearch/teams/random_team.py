"""The random team: every agent samples its action space (seeded)."""

from __future__ import annotations

from uavsearch.teams.base import Team


class RandomTeam(Team):
    name = "random"
    # its action spaces are seeded once per call (reset at construction), not per episode: episode k's actions follow
    # from the samples of the episodes before it, so an evaluation plays its episodes in one block, in order
    episodes_carry_over = True

    def reset(self) -> None:
        for k, a in enumerate(self.env.possible_agents):
            self.env.action_space(a).seed(None if self.seed is None else self.seed + k)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        return {a: self.env.action_space(a).sample() for a in self.env.possible_agents}, None
