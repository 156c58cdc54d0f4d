"""The 'over' operator of sort-last compositing (numpy; no MPI needed)."""

import numpy as np

from tetsprite.distributed.composite import is_power_of_two, over


def _layer(rng, shape=(5, 7)):
    a = rng.random(shape + (1,)).astype(np.float32)
    rgb = rng.random(shape + (3,)).astype(np.float32) * a        # premultiplied
    return np.concatenate([rgb, a], axis=-1)


def test_over_is_associative_so_any_grouping_of_neighbours_works(rng):
    a, b, c = (_layer(rng) for _ in range(3))
    np.testing.assert_allclose(over(over(a, b), c), over(a, over(b, c)), atol=1e-6)


def test_over_matches_front_to_back_blending(rng):
    """The renderer's blend (ONE_MINUS_DST_ALPHA, ONE) accumulating a then b."""
    a, b = _layer(rng), _layer(rng)
    acc = np.zeros_like(a)
    for layer in (a, b):
        acc = acc + (1 - acc[..., 3:4]) * layer
    np.testing.assert_allclose(over(a, b), acc, atol=1e-6)
    opaque = a.copy()
    opaque[..., 3] = 1.0
    np.testing.assert_array_equal(over(opaque, b), opaque)


def test_power_of_two():
    assert [p for p in range(1, 17) if is_power_of_two(p)] == [1, 2, 4, 8, 16]
