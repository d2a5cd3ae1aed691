"""The compiled DWAA kernels against the numpy reference: identical allocations."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from acp_env.backend import numba_available, use_backend
from baselines.allocation import allocate, allocate_all, divide

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not available")


def _particles(seed: int, n: int, duplicates: bool, zeros: bool) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, 10.0, (n, 2))
    if duplicates and n > 4:  # ties in every distance and projection
        points[n // 2 :] = points[: n - n // 2]
        points = np.round(points, 1)
    weights = rng.random(n) ** 3
    if zeros:
        weights[rng.random(n) < 0.3] = 0.0
    return points, weights


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**31),
    st.integers(1, 600),
    st.integers(1, 6),
    st.booleans(),
    st.booleans(),
)
def test_allocations_match(seed: int, n: int, m: int, duplicates: bool, zeros: bool) -> None:
    points, weights = _particles(seed, n, duplicates, zeros)
    p_ini, p_end = np.array([0.5, 1.0]), np.array([9.0, 8.5])
    for variant in ("paper", "consistent"):
        with use_backend("numpy"):
            ref = allocate_all(points, weights, m, p_ini, p_end, variant)
            ref_one = allocate(points, weights, m, m // 2, p_ini, p_end, variant)
        with use_backend("numba"):
            got = allocate_all(points, weights, m, p_ini, p_end, variant)
            got_one = allocate(points, weights, m, m // 2, p_ini, p_end, variant)
        np.testing.assert_array_equal(got, ref)
        np.testing.assert_array_equal(got_one, ref_one)
        assert got_one.dtype == ref_one.dtype


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.integers(0, 400), st.floats(0.0, 1.0))
def test_divide_matches(seed: int, n: int, share: float) -> None:
    points, weights = _particles(seed, n, seed % 3 == 0, seed % 2 == 0)
    total = float(weights.sum())
    args = (points, weights, share * total, (1 - share) * total, [1.0, 2.0], [8.0, 3.0])
    with use_backend("numpy"):
        ref = divide(*args)
    with use_backend("numba"):
        got = divide(*args)
    np.testing.assert_array_equal(got, ref)
    assert got.dtype == ref.dtype == np.bool_


def test_paper_example_compiled() -> None:
    """The paper's worked example (section III-D) on the compiled loop."""
    points = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    with use_backend("numba"):
        in_b1 = divide(points, np.full(3, 1 / 3), 0.5, 0.5, [1.0, 0.0], [10.0, 0.0])
    assert in_b1.tolist() == [False, True, False]
