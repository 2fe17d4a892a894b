"""The environments produce the numbers they produced before the env core was restructured.

``tests/data/envs_golden.npz`` was written by :mod:`tests.envs_golden` on the pre-refactor code (and
regenerated once for the issue-12 reward; see that module) (seeded
random-action, follow, push, hold, zero-action and replay episodes of both environments, both arms, and
rendered frames). Float64 results must agree to 1e-12, float32 observations to one unit in the last
place, booleans, integers and images exactly. The recording comes from one PyBullet build (3.2.7,
Linux x86-64); a different build of the physics may legitimately differ in the last bits.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.envs_golden import GOLDEN, collect


@pytest.fixture(scope="module")
def now() -> dict[str, np.ndarray]:
    return collect()


def test_the_same_cases_are_recorded(now):
    with np.load(GOLDEN) as golden:
        assert sorted(now) == sorted(golden.files)


@pytest.mark.parametrize("key", sorted(np.load(GOLDEN).files))
def test_numbers_are_unchanged(now, key):
    with np.load(GOLDEN) as golden:
        expected = golden[key]
    got = now[key]
    assert got.shape == expected.shape and got.dtype == expected.dtype
    if expected.dtype == np.float32:
        np.testing.assert_array_max_ulp(got, expected, maxulp=1)
    elif expected.dtype == np.float64:
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    else:
        np.testing.assert_array_equal(got, expected)
