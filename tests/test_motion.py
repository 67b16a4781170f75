"""Red unit motion: headings, clamped moves, collision avoidance, collision counts, fuel."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavsearch.game import motion

V8 = motion.heading_vectors(8)


def move(pos, headings, step, vectors, width, height):
    """``motion.move`` on lists: the new positions as an (n, 2) array."""
    out = np.empty((len(pos), 2))
    motion.move(np.array(pos, dtype=float), np.array(headings, dtype=np.int64), np.array(step, dtype=float), vectors,
                width, height, out)
    return out


def avoid_collisions(pos, headings, step, vectors, width, height, d_col):
    """``motion.avoid_collisions`` on lists: (the headings flown, the number of overrides)."""
    out = np.array(headings, dtype=np.int64)
    overrides = motion.avoid_collisions(np.array(pos, dtype=float), out, np.array(step, dtype=float), vectors, width,
                                        height, d_col)
    return out.tolist(), overrides


def collisions(pos, d_col):
    """``motion.collisions`` on a list of positions: the counts, checked against its own any-close answer."""
    out = np.zeros(len(pos), dtype=np.int64)
    close = motion.collisions(np.array(pos, dtype=float), d_col, out)
    assert close == bool(out.any())
    return out.tolist()


def test_heading_vectors():
    v = motion.heading_vectors(8)
    assert v.shape == (8, 2)
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), 1.0)
    np.testing.assert_allclose(v[0], [1.0, 0.0], atol=1e-12)  # east
    np.testing.assert_allclose(v[2], [0.0, 1.0], atol=1e-12)  # north
    np.testing.assert_allclose(v[4], [-1.0, 0.0], atol=1e-12)  # west
    np.testing.assert_allclose(v[6], [0.0, -1.0], atol=1e-12)  # south
    np.testing.assert_allclose(v[1], [math.sqrt(0.5), math.sqrt(0.5)], atol=1e-12)
    v12 = motion.heading_vectors(12)
    np.testing.assert_allclose(v12[3], [0.0, 1.0], atol=1e-12)  # N_h / 4 is north


@pytest.mark.parametrize(
    "dx, dy, n, expected",
    [(1, 0, 8, 0), (0, 1, 8, 2), (-1, 0, 8, 4), (0, -1, 8, 6), (1, 1, 8, 1), (-1, -1, 8, 5), (1, -1, 8, 7),
     (0, 0, 8, 0), (1, 0.1, 8, 0), (1, -0.1, 8, 0), (-1, 0.01, 8, 4), (-1, -0.01, 8, 4), (0.2, 1, 4, 1),
     (math.cos(math.radians(22)), math.sin(math.radians(22)), 16, 1)],
)
def test_heading_towards(dx, dy, n, expected):
    assert motion.heading_towards(float(dx), float(dy), n) == expected


def test_heading_towards_inverts_heading_vectors():
    for n in (4, 8, 16, 36):
        for k, (x, y) in enumerate(motion.heading_vectors(n).tolist()):
            assert motion.heading_towards(3.0 * x, 3.0 * y, n) == k


def test_move_flies_the_step_along_the_heading():
    new = np.asarray(move([[10.0, 5.0], [3.0, 3.0]], [0, 1], [1.5, 2.0], V8, 20.0, 10.0))
    np.testing.assert_allclose(new[0], [11.5, 5.0])
    np.testing.assert_allclose(new[1], [3.0 + 2.0 * math.sqrt(0.5), 3.0 + 2.0 * math.sqrt(0.5)])


def test_move_clamps_to_the_area():
    pos = [[0.5, 5.0], [19.5, 5.0], [10.0, 9.8], [10.0, 0.1], [19.9, 9.9]]
    new = np.asarray(move(pos, [4, 0, 2, 6, 1], [2.0] * 5, V8, 20.0, 10.0))
    np.testing.assert_allclose(new, [[0.0, 5.0], [20.0, 5.0], [10.0, 10.0], [10.0, 0.0], [20.0, 10.0]])


def test_move_with_zero_step_stays():
    new = np.asarray(move([[4.0, 4.0]], [3], [0.0], V8, 20.0, 10.0))
    np.testing.assert_allclose(new, [[4.0, 4.0]])


def _final(pos, headings, step):
    return np.asarray(move(pos, headings, step, V8, 20.0, 10.0))


def test_avoid_collisions_turns_a_unit_that_would_collide():
    pos, heads, step = [[5.0, 5.0], [7.0, 5.0]], [0, 4], [1.0, 1.0]  # head-on: both would end at (6, 5)
    out, overrides = avoid_collisions(pos, heads, step, V8, 20.0, 10.0, 0.5)
    out = [int(h) for h in out]
    assert overrides == 1
    assert out[0] == 0  # the first unit moves as it asked
    assert out[1] != 4
    assert out[1] in (3, 5)  # the nearest heading that keeps the separation
    p = _final(pos, out, step)
    assert math.dist(p[0], p[1]) >= 0.5
    # without avoidance they would have collided
    p0 = _final(pos, heads, step)
    assert math.dist(p0[0], p0[1]) < 0.5


def test_avoid_collisions_leaves_a_safe_move_alone():
    pos, heads, step = [[5.0, 5.0], [7.0, 5.0], [5.0, 8.0]], [4, 0, 2], [1.0, 1.0, 1.0]
    out, overrides = avoid_collisions(pos, heads, step, V8, 20.0, 10.0, 0.5)
    assert [int(h) for h in out] == heads
    assert overrides == 0


def test_avoid_collisions_counts_every_override():
    # three units in a column all heading for the same point
    pos, heads, step = [[5.0, 5.0], [7.0, 5.0], [6.0, 6.0]], [0, 4, 6], [1.0, 1.0, 1.0]
    out, overrides = avoid_collisions(pos, heads, step, V8, 20.0, 10.0, 0.5)
    assert overrides == 2
    p = _final(pos, [int(h) for h in out], step)
    for i in range(3):
        for j in range(i + 1, 3):
            assert math.dist(p[i], p[j]) >= 0.5


def test_avoid_collisions_uses_the_clamped_position_of_a_unit_at_the_edge():
    # unit 0 flies into the west edge and stays at x = 0; unit 1's move would end right on top of it
    pos, heads, step = [[0.0, 5.0], [1.0, 5.0]], [4, 4], [1.0, 1.0]
    out, overrides = avoid_collisions(pos, heads, step, V8, 20.0, 10.0, 0.5)
    assert overrides == 1
    p = _final(pos, [int(h) for h in out], step)
    assert math.dist(p[0], p[1]) >= 0.5


def test_avoid_collisions_ignores_a_unit_that_does_not_move():
    # unit 1 is out of fuel (step 0): it stays where it is even if unit 0 will end close to it
    pos, heads, step = [[5.0, 5.0], [6.2, 5.0]], [0, 4], [1.0, 0.0]
    out, overrides = avoid_collisions(pos, heads, step, V8, 20.0, 10.0, 0.5)
    assert int(out[1]) == 4 and overrides == 0


def test_collisions_counts_pairs():
    pos = [[0.0, 0.0], [0.3, 0.0], [5.0, 5.0], [5.0, 5.4], [5.3, 5.2], [9.0, 9.0]]
    c = [int(x) for x in collisions(pos, 0.5)]
    assert c == [1, 1, 2, 2, 2, 0]
    assert [int(x) for x in collisions(pos, 0.0)] == [0] * 6  # d_col = 0: nothing collides
    assert [int(x) for x in collisions(pos, 100.0)] == [5] * 6


def test_collisions_separation_is_strict():
    assert [int(x) for x in collisions([[0.0, 0.0], [0.5, 0.0]], 0.5)] == [0, 0]
    assert [int(x) for x in collisions([[0.0, 0.0], [0.49, 0.0]], 0.5)] == [1, 1]


def test_fuel_burn():
    b = motion.fuel_burn(0.5, np.array([120.0, 60.0]), np.array([0.0, 0.25]))
    np.testing.assert_allclose(b, [0.5 / 120.0, 0.5 / 60.0 * 1.25])
    assert motion.fuel_burn(1.0, 100.0, 0.0) == pytest.approx(0.01)
