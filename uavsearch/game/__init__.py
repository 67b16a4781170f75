"""The game's dynamics as small pure functions on numpy arrays; ``world.py`` composes them into one step."""
