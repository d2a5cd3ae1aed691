"""Compiled DWAA allocation kernels: the paper's ``divide`` loop and the consistent variant.

Both reproduce :mod:`baselines.allocation` exactly: the same squared distances, the same stable
orders (a permutation sorted stably by a key is unique), the same running sums in the same order.
``divide``'s max-heaps hold distinct ranks, so the member they pop is the same whatever the heap's
layout.
"""

from __future__ import annotations

import math

import numpy as np

from acp_env._kernels import helper, inline, kernel


@inline
def _push(heap: np.ndarray, size: int, value: int) -> int:
    """Push ``value`` onto the min-heap ``heap[:size]``; returns the new size."""
    i = size
    heap[i] = value
    while i > 0:
        parent = (i - 1) // 2
        if heap[parent] <= heap[i]:
            break
        heap[parent], heap[i] = heap[i], heap[parent]
        i = parent
    return size + 1


@inline
def _pop(heap: np.ndarray, size: int) -> int:
    """Remove the smallest of ``heap[:size]`` (size > 0) into ``heap[size - 1]``."""
    last = size - 1
    heap[0], heap[last] = heap[last], heap[0]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= last:
            break
        child = left
        if left + 1 < last and heap[left + 1] < heap[left]:
            child = left + 1
        if heap[i] <= heap[child]:
            break
        heap[i], heap[child] = heap[child], heap[i]
        i = child
    return heap[last]


@kernel
def neg_sq_distances(points: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """(2, N): minus the squared distances of the points to ``p1`` and to ``p2`` (sort keys)."""
    n = points.shape[0]
    keys = np.empty((2, n))
    for j in range(n):
        dx = points[j, 0] - p1[0]
        dy = points[j, 1] - p1[1]
        keys[0, j] = -(dx * dx + dy * dy)
        dx = points[j, 0] - p2[0]
        dy = points[j, 1] - p2[1]
        keys[1, j] = -(dx * dx + dy * dy)
    return keys


@helper
def _stable_argsort(key: np.ndarray) -> np.ndarray:
    """``np.argsort(key, kind="stable")`` of a float64 key without NaN (bottom-up merge sort: a
    few lines to compile instead of numpy's sort machinery; indices < 2**53 sort exactly)."""
    n = key.size
    order = np.arange(n)
    tmp = np.empty(n, np.int64)
    width = 1
    while width < n:
        for lo in range(0, n, 2 * width):
            mid, hi = min(lo + width, n), min(lo + 2 * width, n)
            i, j = lo, mid
            for k in range(lo, hi):
                if i < mid and (j >= hi or key[order[j]] >= key[order[i]]):
                    tmp[k] = order[i]
                    i += 1
                else:
                    tmp[k] = order[j]
                    j += 1
        order, tmp = tmp, order
        width *= 2
    return order


@inline
def _stabilise(order: np.ndarray, key: np.ndarray) -> None:
    """Make an ``argsort`` of ``key`` stable in place: runs of equal keys in index order.

    The result is the unique permutation ``np.argsort(key, kind="stable")`` returns.
    """
    n = order.size
    a = 0
    while a < n:
        b = a + 1
        while b < n and key[order[b]] == key[order[a]]:
            b += 1
        if b - a > 1:
            run = order[a:b][_stable_argsort(order[a:b].astype(np.float64))]
            for r in range(b - a):  # element copies: a slice assignment's error path formats
                order[a + r] = run[r]  # its shapes, which costs seconds of compile time
        a = b


@kernel
def divide(
    keys: np.ndarray,
    order_1: np.ndarray,
    order_2: np.ndarray,
    masses: np.ndarray,
    limit_1: float,
    limit_2: float,
) -> np.ndarray:
    """``baselines.allocation._divide`` (Algorithm 2 as printed): the (N,) bool mask of B1.

    ``keys`` from :func:`neg_sq_distances`, ``order_k`` any ``argsort`` of ``keys[k]`` (made
    stable here: farthest first, ties to the lower index), ``limit_k`` the guarded desired weights
    ``w_k + tol``.
    """
    n = masses.size
    _stabilise(order_1, keys[0])
    _stabilise(order_2, keys[1])
    rank_1 = np.empty(n, np.int64)
    rank_2 = np.empty(n, np.int64)
    for r in range(n):
        rank_1[order_1[r]] = r
        rank_2[order_2[r]] = r
    in_1 = np.zeros(n, np.bool_)
    heap_1 = np.empty(n, np.int64)
    heap_2 = np.empty(n, np.int64)
    size_1 = 0
    size_2 = 0
    wc_1 = 0.0
    wc_2 = 0.0
    for j in range(n):
        w_j = masses[j]
        if keys[0, j] >= keys[1, j]:  # sq1 <= sq2: nearer p1 (a tie goes to B1)
            in_1[j] = True
            size_1 = _push(heap_1, size_1, rank_1[j])
            wc_1 += w_j
            if wc_1 > limit_1:
                q = order_1[_pop(heap_1, size_1)]
                size_1 -= 1
                while not in_1[q]:
                    q = order_1[_pop(heap_1, size_1)]
                    size_1 -= 1
                in_1[q] = False
                size_2 = _push(heap_2, size_2, rank_2[q])
                wc_1 -= masses[q]
                wc_2 += masses[q]
        else:
            size_2 = _push(heap_2, size_2, rank_2[j])
            wc_2 += w_j
            if wc_2 > limit_2:
                q = order_2[_pop(heap_2, size_2)]
                size_2 -= 1
                while in_1[q]:
                    q = order_2[_pop(heap_2, size_2)]
                    size_2 -= 1
                in_1[q] = True
                size_1 = _push(heap_1, size_1, rank_1[q])
                wc_2 -= masses[q]
                wc_1 += masses[q]
    return in_1


@kernel
def axis_keys(points: np.ndarray, p_ini: np.ndarray, p_end: np.ndarray) -> np.ndarray:
    """(2, N): each particle's projection on ``p_ini -> p_end`` and its perpendicular coordinate
    (unnormalised, as ``baselines.allocation._axis_order``)."""
    n = points.shape[0]
    dx = p_end[0] - p_ini[0]
    dy = p_end[1] - p_ini[1]
    keys = np.empty((2, n))
    for j in range(n):
        ox = points[j, 0] - p_ini[0]
        oy = points[j, 1] - p_ini[1]
        keys[0, j] = ox * dx + oy * dy
        keys[1, j] = oy * dx - ox * dy
    return keys


@kernel
def consistent_owners(
    keys: np.ndarray, order: np.ndarray, masses: np.ndarray, n_robots: int
) -> np.ndarray:
    """``baselines.allocation._consistent_owners``: (N,) int64 owner of every particle.

    ``keys`` from :func:`axis_keys`, ``order`` any ``argsort`` of ``keys[0]``; runs of equal
    projections are reordered by the perpendicular coordinate, then the index, which makes it
    ``np.lexsort((across, along))``. Then the weighted midpoints' blocks, in the same arithmetic.
    """
    n = masses.size
    owners = np.empty(n, np.int64)
    if n == 0:
        return owners
    a = 0
    while a < n:
        b = a + 1
        while b < n and keys[0, order[b]] == keys[0, order[a]]:
            b += 1
        if b - a > 1:
            run = order[a:b][_stable_argsort(order[a:b].astype(np.float64))]
            across = np.empty(b - a)
            for r in range(b - a):
                across[r] = keys[1, run[r]]
            run = run[_stable_argsort(across)]
            for r in range(b - a):
                order[a + r] = run[r]
        a = b
    after = np.empty(n)
    acc = 0.0
    for r in range(n):
        acc += masses[order[r]]
        after[r] = acc
    total = after[n - 1]
    balance = total > 0.0
    if not balance:
        total = float(n)
    scale = n_robots / total
    for r in range(n):
        if balance:
            w = masses[order[r]]
            midpoint = (after[r] - w) + 0.5 * w
        else:
            midpoint = r + 0.5
        block = math.floor(midpoint * scale)
        owners[order[r]] = min(max(block, 0), n_robots - 1)
    return owners
