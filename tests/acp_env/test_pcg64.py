"""The compiled PCG64 draws (``acp_env._kernels.pcg64`` views, ``env.standard_normal``):
numpy's numbers from numpy's generator, and the generator left where numpy would have left it,
so that kernel and numpy draws interleave as one stream."""

from __future__ import annotations

import copy
import pickle
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from acp_env.backend import numba_available

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not available")


def _pcg64() -> Any:
    from acp_env._kernels import pcg64

    return pcg64


def _normals(rng: np.random.Generator, n: int) -> np.ndarray:
    """The compiled normals of ``rng`` (numpy's where ``rng`` has no PCG64 state view)."""
    from acp_env._kernels import env

    words = env.words_of(rng)
    return rng.standard_normal(n) if words is None else env.standard_normal(words, n)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**63 - 1), st.lists(st.integers(0, 5000), min_size=1, max_size=6))
def test_normals_are_numpys_and_leave_the_same_state(seed: int, sizes: list[int]) -> None:
    mine, theirs = np.random.default_rng(seed), np.random.default_rng(seed)
    for n in sizes:
        got = _normals(mine, n)
        np.testing.assert_array_equal(got, theirs.standard_normal(n))
        # numpy's own draws go on from where the kernel left the stream
        assert mine.random() == theirs.random()
        assert mine.integers(0, 1000) == theirs.integers(0, 1000)
    assert mine.bit_generator.state == theirs.bit_generator.state


def test_both_slow_paths_of_the_ziggurat_are_numpys() -> None:
    """200,000 draws take the rejection branch ~1,400 times and the tail (|x| > 3.65) ~50."""
    draws = _normals(np.random.default_rng(7), 200_000)
    expected = np.random.default_rng(7).standard_normal(200_000)
    np.testing.assert_array_equal(draws, expected)
    assert (np.abs(expected) > 3.6541528853610088).sum() > 10  # the tail was exercised


def test_other_bit_generators_are_drawn_by_numpy() -> None:
    pcg64 = _pcg64()
    for make in (np.random.MT19937, np.random.Philox, np.random.SFC64, np.random.PCG64DXSM):
        rng, twin = np.random.Generator(make(3)), np.random.Generator(make(3))
        assert pcg64.state_words(rng) is None
        got = _normals(rng, 100)
        np.testing.assert_array_equal(got, twin.standard_normal(100))


@pytest.mark.parametrize("duplicate", [copy.deepcopy, lambda g: pickle.loads(pickle.dumps(g))])
def test_a_copied_generator_draws_from_its_own_state(duplicate: object) -> None:
    rng = np.random.default_rng(11)
    _normals(rng, 10)  # rng's view is made and cached
    twin = duplicate(rng)  # type: ignore[operator]
    first = _normals(twin, 50)
    np.testing.assert_array_equal(first, _normals(rng, 50))
    assert twin.bit_generator.state == rng.bit_generator.state


def test_more_generators_than_the_cache_holds_stay_correct() -> None:
    pcg64 = _pcg64()
    n = pcg64._MAX_VIEWS + 5
    rngs = [np.random.default_rng(s) for s in range(n)]
    twins = [np.random.default_rng(s) for s in range(n)]
    for _ in range(2):  # the second round finds the first generators evicted
        for rng, twin in zip(rngs, twins, strict=True):
            got = _normals(rng, 7)
            np.testing.assert_array_equal(got, twin.standard_normal(7))
    assert len(pcg64._VIEWS) == pcg64._MAX_VIEWS
