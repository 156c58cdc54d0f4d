"""The "over" operator of sort-last compositing, and where mpi4py is imported (no MPI needed)."""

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


def test_mpi4py_is_loaded_only_when_a_communicator_is_needed():
    import subprocess
    import sys
    code = ("import sys, tetsprite, tetsprite.cli, tetsprite.sorter.partition, "
            "tetsprite.distributed, tetsprite.distributed.cli; "
            "print('mpi4py' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "False", r.stderr
