"""Compiled growth loop of the entropy RRT* (:func:`baselines.rrt_star.plan` under numba).

:func:`grow` runs the iterations of one block of samples of the numpy reference's loop
(``baselines.rrt_star``): nearest → steer → clearance → near → the node's negative reading →
distance to the nearest particle → choose parent → add → rewire (each moved subtree recomputed
level by level) → the ``min_length`` stop rule, for both key rules (this project's growth cost
and the authors' :class:`~baselines.rrt_star.NodeCost`). The samples are drawn by the caller
with the plan's numpy ``Generator`` (one block of 64 at a time, as the reference draws them),
so the generator is consumed exactly as by the reference.

Every formula is the reference's, operation by operation: numpy's pairwise summation where
numpy sums a row, libm ``hypot`` where the reference calls ``np.hypot``, CPython's own
algorithm where it calls ``math.hypot``/``math.dist`` (:func:`_py_norm`), the same batch rules of
``edges_free`` and ``FloorPlan.inner_free`` (sample counts set by the longest edge of a batch),
the same padding of ragged readings. Trees are therefore the reference's node for node; only
``log``/``exp``/``expm1`` are the C library's, which may differ from numpy's SIMD versions in
the last bit (costs agree to ~1e-15).

State layout (arrays owned by the caller, updated in place; ``cap`` nodes, M particles in reach):
``nodes`` (cap, 2) [m]; ``fstate`` (6, cap) float64 rows ``KEY, LENGTH, PULL, S, B, CLEAR``;
``istate`` (7, cap) int64 rows ``PARENT, DEPTH, HEAD, NEXT, PREV, OWN_START, OWN_LEN`` (children
as doubly linked lists: first child, next and previous sibling; each node's own reading as a
slice of the flat buffers); ``rows`` (cap, M + 1) cumulative log-likelihood increments (column M:
the padding column, always 0); ``buf_cols`` (size,) int64 and ``buf_f`` (3, size) ``v, e^v − 1,
e^v·v`` of the own readings (slot 0: the padding entry); ``counts`` (4,) int64 ``n, buffer slots
used, rewires, informative``. Scalars travel in ``fparams``/``iparams`` (``F_*``/``I_*`` below).
"""

from __future__ import annotations

import math

import numpy as np

from acp_env._kernels import helper, inline, kernel
from acp_env._kernels.env import (
    _ERF_T,
    _ERF_U,
    _ERFC_P,
    _ERFC_Q,
    _ERFC_R,
    _ERFC_S,
    _MAXLOG,
)

# fstate rows
KEY, LENGTH, PULL, S, B, CLEAR = 0, 1, 2, 3, 4, 5
N_FSTATE = 6
# istate rows
PARENT, DEPTH, HEAD, NEXT, PREV, OWN_START, OWN_LEN = 0, 1, 2, 3, 4, 5, 6
N_ISTATE = 7
# counts
N_NODES, USED, REWIRES, INFORMATIVE = 0, 1, 2, 3
# buf_f rows
V, EM1, EVV = 0, 1, 2

# fparams
F_STEP = 0  # steering step [m]
F_R_NEAR = 1  # choose-parent / rewire radius [m]
F_RADIUS = 2  # robot radius [m]
F_SPACING = 3  # edge clearance sample spacing [m]
F_CELL = 4  # raster cell size [m]
F_OX, F_OY = 5, 6  # raster origin [m]
F_SLACK = 7  # radius + √2·cell [m]
F_MAX_RANGE = 8  # sensor range [m]
F_R50 = 9
F_SCALE = 10  # 1 / (√2·spread) [1/m]
F_FP = 11
F_GAIN = 12  # 1 − fp − fn
F_LOG_REST = 13  # log(1 − fp)
F_LOG_FLOOR = 14  # log of the negative-likelihood floor
F_WALL2 = 15  # wall thickness² [m²]
F_OFFSET = 16  # the root's Shannon entropy [nats]
F_W_H, F_W_D, F_W_L = 17, 18, 19  # NodeCost weights
F_RATIO_FLOOR = 20
F_REL_TOL = 21
F_INV_CELL = 22  # 1 / cell of the point test [1/m]
N_FPARAMS = 23
# iparams
I_DEPTH_LIMIT = 0
I_HORIZON = 1
I_MIN_LENGTH = 2  # horizon_rule == "min_length"
I_LEAST_COST = 3  # path_rule == "least_cost"
I_NODE_COST = 4  # keys are the NodeCost (else the growth cost)
I_OCCLUSION = 5
I_AXIS = 6  # the belief's sorted axis
I_USE_PULL = 7  # the key uses the distance to the nearest particle
I_ROWS, I_COLS = 8, 9  # raster shape
N_IPARAMS = 10

# grow's status
DONE, STOPPED, FULL = 0, 1, 2

_T27 = 134217729.0  # 2**27 + 1, Veltkamp's split


# ------------------------------------------------------------------------------ numerics


@helper
def _norm_core(a: float, b: float, mx: float) -> float:
    """CPython 3.11's ``vector_norm`` for two finite non-negative coordinates, max ``mx`` > 0
    in the normal range."""
    max_e = math.frexp(mx)[1]
    scale = math.ldexp(1.0, -max_e)
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    for x in (a, b):
        x *= scale
        t = x * _T27
        hi = t - (t - x)
        lo = x - hi
        x = hi * hi
        old = csum
        csum += x
        frac1 += (old - csum) + x
        x = 2.0 * hi * lo
        old = csum
        csum += x
        frac2 += (old - csum) + x
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    x = h
    t = x * _T27
    hi = t - (t - x)
    lo = x - hi
    x = -hi * hi
    old = csum
    csum += x
    frac1 += (old - csum) + x
    x = -2.0 * hi * lo
    old = csum
    csum += x
    frac2 += (old - csum) + x
    x = -lo * lo
    old = csum
    csum += x
    frac3 += (old - csum) + x
    x = csum - 1.0 + (frac1 + frac2 + frac3)
    return (h + x / (2.0 * h)) / scale


@helper
def _py_norm(dx: float, dy: float) -> float:
    """``math.hypot(dx, dy)`` (= ``math.dist`` of two points) exactly as CPython computes it
    (its correctly rounded algorithm, not libm's ``hypot``)."""
    a, b = abs(dx), abs(dy)
    if math.isnan(a) or math.isnan(b):
        return math.inf if (math.isinf(a) or math.isinf(b)) else math.nan
    mx = a if a > b else b
    if math.isinf(mx) or mx == 0.0:
        return mx
    if math.frexp(mx)[1] < -1023:  # subnormal: 3.11 divides by the max instead of scaling
        csum, frac1 = 1.0, 0.0
        for x in (a, b):
            x /= mx
            x = x * x
            old = csum
            csum += x
            frac1 += (old - csum) + x
        return mx * math.sqrt(csum - 1.0 + frac1)
    return _norm_core(a, b, mx)


@inline
def _polevl(x: float, c: np.ndarray) -> float:
    acc = c[0]
    for i in range(1, c.size):
        acc = acc * x + c[i]
    return acc


@inline
def _p1evl(x: float, c: np.ndarray) -> float:
    acc = x + c[0]
    for i in range(1, c.size):
        acc = acc * x + c[i]
    return acc


@helper
def _erfc(a: float) -> float:
    """``scipy.special.erfc`` (cephes), bit for bit (as in ``acp_env._kernels.env``)."""
    if math.isnan(a):
        return a
    x = -a if a < 0.0 else a
    if x < 1.0:
        z = x * x
        e = x * _polevl(z, _ERF_T) / _p1evl(z, _ERF_U)
        return 1.0 - (-e if a < 0.0 else e)
    z = -a * a
    if z < -_MAXLOG:
        return 2.0 if a < 0.0 else 0.0
    z = math.exp(z)
    if x < 8.0:
        p = _polevl(x, _ERFC_P)
        q = _p1evl(x, _ERFC_Q)
    else:
        p = _polevl(x, _ERFC_R)
        q = _p1evl(x, _ERFC_S)
    y = (z * p) / q
    if a < 0.0:
        y = 2.0 - y
    if y != 0.0:
        return y
    return 2.0 if a < 0.0 else 0.0


@inline
def _sum_block(a: np.ndarray, lo: int, n: int) -> float:
    """numpy's pairwise-sum leaf (n <= 128): 8 running sums, combined as a tree."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = lo + 8
    end8 = lo + n - n % 8
    while i < end8:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < lo + n:
        res += a[i]
        i += 1
    return res


@helper
def _pairwise_sum(a: np.ndarray, n: int) -> float:
    """``a[:n].sum()`` exactly as numpy sums a contiguous float64 row (pairwise, blocks of 128;
    numpy's recursion walked with an explicit stack)."""
    if n <= 128:
        return 0.0 + _sum_block(a, 0, n)
    starts = np.empty(64, np.int64)
    sizes = np.empty(64, np.int64)
    phase = np.zeros(64, np.int64)
    values = np.empty(64)
    top, n_values = 0, 0
    starts[0], sizes[0] = 0, n
    while top >= 0:
        s, k = starts[top], sizes[top]
        if k <= 128:
            values[n_values] = _sum_block(a, s, k)
            n_values += 1
            top -= 1
            continue
        half = k // 2
        half -= half % 8
        if phase[top] == 0:
            phase[top] = 1
            top += 1
            starts[top], sizes[top], phase[top] = s, half, 0
        elif phase[top] == 1:
            phase[top] = 2
            top += 1
            starts[top], sizes[top], phase[top] = s + half, k - half, 0
        else:
            values[n_values - 2] = values[n_values - 2] + values[n_values - 1]
            n_values -= 1
            top -= 1
    return 0.0 + values[0]


@helper
def _bisect(a: np.ndarray, x: float, right: bool) -> int:
    """``bisect.bisect_left`` (``right``: ``bisect_right``) of ``x`` in the sorted ``a``."""
    lo, hi = 0, a.size
    while lo < hi:
        mid = (lo + hi) // 2
        if a[mid] < x or (right and a[mid] == x):
            lo = mid + 1
        else:
            hi = mid
    return lo


@helper
def _stable_order(keys: np.ndarray) -> np.ndarray:
    """``np.argsort(keys, kind="stable")`` for a few keys (insertion sort; no NaN)."""
    n = keys.size
    order = np.empty(n, np.int64)
    for i in range(n):
        j = i
        while j > 0 and keys[order[j - 1]] > keys[i]:
            order[j] = order[j - 1]
            j -= 1
        order[j] = i
    return order


# ------------------------------------------------------------------------------ geometry


@inline
def _rect_of(
    x: float,
    y: float,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    ox: float,
    oy: float,
    inv_cell: float,
    rows: int,
    cols: int,
) -> int:
    """``FloorPlan.free_rect_index`` of one point: a free rectangle holding it, or -1."""
    u = min(max(int((x - ox) * inv_cell), 0), cols - 1)
    v = min(max(int((y - oy) * inv_cell), 0), rows - 1)
    f = v * cols + u
    k = blocks[v >> 3, u >> 3]
    if k == -3:
        k = label[f]
    if k == -2:
        k = -1
        for layer in (1, 0):  # layer 0 wins
            r = ids[layer, f]
            if r >= 0 and bounds[r, 0] <= x <= bounds[r, 1] and bounds[r, 2] <= y <= bounds[r, 3]:
                k = r
    return k


@inline
def _clearance_at(x: float, y: float, raster: np.ndarray, fparams: np.ndarray) -> float:
    """``FloorPlan.clearance_at`` (and ``point_clearance``) of one point [m]."""
    cs = fparams[F_CELL]
    rows, cols = raster.shape
    c = min(max(int((x - fparams[F_OX]) / cs), 0), cols - 1)
    r = min(max(int((y - fparams[F_OY]) / cs), 0), rows - 1)
    return np.float64(raster[r, c])


@helper
def _edges_free(
    sx: np.ndarray,
    sy: np.ndarray,
    ex: np.ndarray,
    ey: np.ndarray,
    sc: np.ndarray,
    ec: np.ndarray,
    k: int,
    free: np.ndarray,
    raster: np.ndarray,
    fparams: np.ndarray,
) -> None:
    """``rrt_star.edges_free`` of the k edges (sx, sy) → (ex, ey) with end clearances sc, ec,
    into ``free`` (k,): the raster samples every <= spacing, their count set by the longest
    unvouched stretch of the batch."""
    radius, slack, spacing = fparams[F_RADIUS], fparams[F_SLACK], fparams[F_SPACING]
    length = np.empty(k)
    t0 = np.empty(k)
    t1 = np.empty(k)
    check = np.zeros(k, np.bool_)
    span = -math.inf
    for i in range(k):
        length[i] = math.hypot(ex[i] - sx[i], ey[i] - sy[i])
        head = max(sc[i] - slack, 0.0)
        tail = max(ec[i] - slack, 0.0)
        free[i] = ec[i] >= radius
        if free[i] and length[i] > head + tail:
            check[i] = True
            t0[i] = min(head, length[i])
            t1[i] = max(length[i] - tail, t0[i])
            span = max(span, t1[i] - t0[i])
    if span == -math.inf:
        return
    n_samples = max(math.ceil(span / spacing) + 1, 2)
    lin = np.empty(n_samples)
    step = 1.0 / (n_samples - 1)
    for j in range(n_samples):
        lin[j] = j * step + 0.0
    lin[n_samples - 1] = 1.0
    for i in range(k):
        if not check[i]:
            continue
        den = max(length[i], 1e-300)
        ux = (ex[i] - sx[i]) / den
        uy = (ey[i] - sy[i]) / den
        low = sc[i] < radius
        for j in range(n_samples):
            t = t0[i] + (t1[i] - t0[i]) * lin[j]
            clear = _clearance_at(sx[i] + t * ux, sy[i] + t * uy, raster, fparams)
            need = sc[i] if (low and t < radius) else radius
            if not clear >= need:
                free[i] = False
                break


# ------------------------------------------------------------------------------ readings


@helper
def _reading(
    x: float,
    y: float,
    bel_pos: np.ndarray,
    bel_key: np.ndarray,
    r_cols: np.ndarray,
    r_f: np.ndarray,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    fparams: np.ndarray,
    iparams: np.ndarray,
) -> int:
    """``Belief.reading_at((x, y))`` into ``r_cols`` (columns) and ``r_f`` (3, ·) ``v, e^v − 1,
    e^v·v``; returns the number of particles in range."""
    r = fparams[F_MAX_RANGE]
    centre = x if iparams[I_AXIS] == 0 else y
    lo = _bisect(bel_key, centre - r, False)
    hi = _bisect(bel_key, centre + r, True)
    m = np.int64(0)
    dist = r_f[V]  # scratch for the distances, overwritten below
    for j in range(lo, hi):
        dx = bel_pos[j, 0] - x
        dy = bel_pos[j, 1] - y
        if abs(dx) < r and abs(dy) < r:
            d = math.hypot(dx, dy)
            if d < r:
                r_cols[m] = j
                dist[m] = d
                m += 1
    if m == 0:
        return 0
    visible = np.ones(m, np.bool_)
    if iparams[I_OCCLUSION]:
        _visibility(x, y, bel_pos, r_cols, m, visible, blocks, label, ids, bounds, fparams, iparams)
    r50, scale, fp, gain = fparams[F_R50], fparams[F_SCALE], fparams[F_FP], fparams[F_GAIN]
    log_rest, log_floor = fparams[F_LOG_REST], fparams[F_LOG_FLOOR]
    for j in range(m):
        d = dist[j]
        p_det = 0.5 * _erfc((d - r50) * scale) if d < r else 0.0
        p_det = p_det * (1.0 if visible[j] else 0.0)
        p_true = fp + gain * p_det
        v = math.log(1.0 - p_true) - log_rest
        if v < log_floor:
            v = log_floor
        em1 = math.expm1(v)
        r_f[V, j] = v
        r_f[EM1, j] = em1
        r_f[EVV, j] = (em1 + 1.0) * v
    return m


@helper
def _visibility(
    x: float,
    y: float,
    bel_pos: np.ndarray,
    r_cols: np.ndarray,
    m: int,
    visible: np.ndarray,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    fparams: np.ndarray,
    iparams: np.ndarray,
) -> None:
    """``RFIDSensor._visible`` from (x, y) to the m particles ``r_cols`` into ``visible``:
    ``FloorPlan.inner_free`` with samples every 0.1 m, their count set by the longest pair."""
    ox, oy, inv = fparams[F_OX], fparams[F_OY], fparams[F_INV_CELL]
    rows, cols = iparams[I_ROWS], iparams[I_COLS]
    a = _rect_of(x, y, blocks, label, ids, bounds, ox, oy, inv, rows, cols)
    if a < 0:
        visible[:m] = False
        return
    candidate = np.zeros(m, np.bool_)
    longest2 = -1.0
    for j in range(m):
        px, py = bel_pos[r_cols[j], 0], bel_pos[r_cols[j], 1]
        b = _rect_of(px, py, blocks, label, ids, bounds, ox, oy, inv, rows, cols)
        visible[j] = b >= 0
        dx, dy = px - x, py - y
        length2 = dx * dx + dy * dy
        if b >= 0 and length2 >= fparams[F_WALL2] and b != a:
            candidate[j] = True
            longest2 = max(longest2, length2)
    if longest2 < 0.0:
        return
    n_inner = math.ceil(math.sqrt(longest2) / 0.1)
    for j in range(m):
        if not candidate[j]:
            continue
        px, py = bel_pos[r_cols[j], 0], bel_pos[r_cols[j], 1]
        dx, dy = px - x, py - y
        for i in range(1, n_inner):
            f = i / n_inner
            if (
                _rect_of(
                    x + f * dx, y + f * dy, blocks, label, ids, bounds, ox, oy, inv, rows, cols
                )
                < 0
            ):
                visible[j] = False
                break


@inline
def _pull(x: float, y: float, pull_x: np.ndarray, pull_y: np.ndarray) -> float:
    """Distance [m] from (x, y) to the nearest particle (``cKDTree.query``'s value: the square
    root of the least dx² + dy²), by a sweep outwards along x (particles sorted by x)."""
    n = pull_x.size
    best = math.inf
    j0 = _bisect(pull_x, x, False)
    for j in range(j0, n):
        dx = pull_x[j] - x
        if dx * dx >= best:
            break
        dy = pull_y[j] - y
        best = min(best, dx * dx + dy * dy)
    for j in range(j0 - 1, -1, -1):
        dx = pull_x[j] - x
        if dx * dx >= best:
            break
        dy = pull_y[j] - y
        best = min(best, dx * dx + dy * dy)
    return math.sqrt(best)


# ------------------------------------------------------------------------------ entropy


@helper
def _child_stats(
    p: int,
    slots: np.ndarray,
    w: int,
    cols: np.ndarray,
    fbuf: np.ndarray,
    log_w0: np.ndarray,
    rows: np.ndarray,
    fstate: np.ndarray,
    tmp: np.ndarray,
    ratio_floor: float,
) -> tuple[float, float]:
    """``entropy_tree.child_stats`` of one child of ``p`` whose reading is the entries
    ``slots[:w]`` of ``cols`` and ``fbuf`` (3, ·) (padding entries included, as numpy pads)."""
    s_p, b_p = fstate[S, p], fstate[B, p]
    for j in range(w):
        k = slots[j]
        c = cols[k]
        lw = log_w0[c] + rows[p, c]
        q = math.exp(lw - s_p)
        qe = q * fbuf[EM1, k]
        tmp[0, j] = qe
        tmp[1, j] = qe * lw + q * fbuf[EVV, k]
    ratio = 1.0 + _pairwise_sum(tmp[0], w)
    if ratio < ratio_floor:
        ratio = ratio_floor
    b = (b_p + _pairwise_sum(tmp[1], w)) / ratio
    return s_p + math.log(ratio), b


@helper
def _key(
    p: int,
    x: float,
    y: float,
    pull: float,
    s: float,
    b: float,
    nodes: np.ndarray,
    fstate: np.ndarray,
    fparams: np.ndarray,
    node_cost: bool,
) -> float:
    """The key of a child at (x, y) of ``p`` (``GainKeys`` or ``NodeCost.child_keys``)."""
    if node_cost:
        edge = math.hypot(x - nodes[p, 0], y - nodes[p, 1])
        return (
            fparams[F_W_H] * (s - b)
            + fparams[F_W_D] * pull
            + fparams[F_W_L] * (fstate[LENGTH, p] + edge)
        )
    return fstate[KEY, p] + (s - b - fparams[F_OFFSET])


@helper
def _own_slots(k: int, w: int, istate: np.ndarray, slots: np.ndarray) -> None:
    """``Tree.own_slots`` of one node padded to width w (padding: slot 0)."""
    start, n = istate[OWN_START, k], istate[OWN_LEN, k]
    for j in range(w):
        slots[j] = start + j if j < n else 0


# ------------------------------------------------------------------------------ tree


@helper
def _link(child: int, parent: int, istate: np.ndarray) -> None:
    head = istate[HEAD, parent]
    istate[NEXT, child] = head
    istate[PREV, child] = -1
    if head >= 0:
        istate[PREV, head] = child
    istate[HEAD, parent] = child
    istate[PARENT, child] = parent


@inline
def _unlink(child: int, istate: np.ndarray) -> None:
    parent, nxt, prv = istate[PARENT, child], istate[NEXT, child], istate[PREV, child]
    if prv >= 0:
        istate[NEXT, prv] = nxt
    else:
        istate[HEAD, parent] = nxt
    if nxt >= 0:
        istate[PREV, nxt] = prv


@inline
def _subtree(top: int, istate: np.ndarray, queue: np.ndarray, bounds: np.ndarray) -> int:
    """The subtree of ``top`` level by level into ``queue`` (level i is
    ``queue[bounds[i]:bounds[i+1]]``); returns the number of levels."""
    queue[0] = top
    bounds[0], bounds[1] = 0, 1
    n_levels, end = np.int64(1), np.int64(1)
    while True:
        lo, hi = bounds[n_levels - 1], bounds[n_levels]
        for i in range(lo, hi):
            c = istate[HEAD, queue[i]]
            while c >= 0:
                queue[end] = c
                end += 1
                c = istate[NEXT, c]
        if end == hi:
            return n_levels
        n_levels += 1
        bounds[n_levels] = end


@helper
def _recompute(
    queue: np.ndarray,
    lbounds: np.ndarray,
    n_levels: int,
    nodes: np.ndarray,
    fstate: np.ndarray,
    istate: np.ndarray,
    rows: np.ndarray,
    buf_cols: np.ndarray,
    buf_f: np.ndarray,
    log_w0: np.ndarray,
    slots: np.ndarray,
    tmp: np.ndarray,
    fparams: np.ndarray,
    node_cost: bool,
) -> None:
    """``Tree.recompute``: depths, lengths, rows, stats and keys of the levels, top first (each
    level's readings padded to its widest)."""
    for lev in range(n_levels):
        lo, hi = lbounds[lev], lbounds[lev + 1]
        w = np.int64(0)
        for i in range(lo, hi):
            w = max(w, istate[OWN_LEN, queue[i]])
        for i in range(lo, hi):
            k = queue[i]
            p = istate[PARENT, k]
            _own_slots(k, w, istate, slots)
            s, b = _child_stats(
                p, slots, w, buf_cols, buf_f, log_w0, rows, fstate, tmp, fparams[F_RATIO_FLOOR]
            )
            for c in range(rows.shape[1]):  # element copies: no slice assignment (its error path
                rows[k, c] = rows[p, c]  # formats shapes, seconds of compile time)
            for j in range(w):
                rows[k, buf_cols[slots[j]]] += buf_f[V, slots[j]]
            istate[DEPTH, k] = istate[DEPTH, p] + 1
            edge = math.hypot(nodes[k, 0] - nodes[p, 0], nodes[k, 1] - nodes[p, 1])
            key = _key(
                p,
                nodes[k, 0],
                nodes[k, 1],
                fstate[PULL, k],
                s,
                b,
                nodes,
                fstate,
                fparams,
                node_cost,
            )
            fstate[LENGTH, k] = fstate[LENGTH, p] + edge
            fstate[S, k], fstate[B, k] = s, b
            fstate[KEY, k] = key


@helper
def _rewire(
    new: int,
    near_ids: np.ndarray,
    n_near: int,
    nodes: np.ndarray,
    fstate: np.ndarray,
    istate: np.ndarray,
    rows: np.ndarray,
    buf_cols: np.ndarray,
    buf_f: np.ndarray,
    log_w0: np.ndarray,
    raster: np.ndarray,
    fparams: np.ndarray,
    iparams: np.ndarray,
    scratch: np.ndarray,
    tmp: np.ndarray,
) -> int:
    """``rrt_star.rewire``; returns the number of rewires."""
    depth_limit = iparams[I_DEPTH_LIMIT]
    node_cost = iparams[I_NODE_COST] != 0
    rel_tol = fparams[F_REL_TOL]
    depth_new = istate[DEPTH, new]
    if depth_new >= depth_limit:
        return 0
    cap = nodes.shape[0]
    is_ancestor = np.zeros(cap, np.bool_)
    k = new
    while k >= 0:
        is_ancestor[k] = True
        k = istate[PARENT, k]
    cand = np.empty(n_near, np.int64)
    n_cand, w = np.int64(0), np.int64(0)
    for i in range(n_near):
        q = near_ids[i]
        if not is_ancestor[q]:
            cand[n_cand] = q
            n_cand += 1
            w = max(w, istate[OWN_LEN, q])
    if n_cand == 0:
        return 0
    slots = scratch
    better = np.empty(n_cand, np.int64)
    better_keys = np.empty(n_cand)
    n_better = np.int64(0)
    for i in range(n_cand):
        q = cand[i]
        _own_slots(q, w, istate, slots)
        s, b = _child_stats(
            new, slots, w, buf_cols, buf_f, log_w0, rows, fstate, tmp, fparams[F_RATIO_FLOOR]
        )
        key = _key(
            new, nodes[q, 0], nodes[q, 1], fstate[PULL, q], s, b, nodes, fstate, fparams, node_cost
        )
        if key < fstate[KEY, q] - rel_tol * (1.0 + abs(fstate[KEY, q])):
            better[n_better] = q
            better_keys[n_better] = key
            n_better += 1
    if n_better == 0:
        return 0
    sx = np.full(n_better, nodes[new, 0])
    sy = np.full(n_better, nodes[new, 1])
    sc = np.full(n_better, fstate[CLEAR, new])
    ex = np.empty(n_better)
    ey = np.empty(n_better)
    ec = np.empty(n_better)
    for i in range(n_better):
        q = better[i]
        ex[i], ey[i], ec[i] = nodes[q, 0], nodes[q, 1], fstate[CLEAR, q]
    free = np.empty(n_better, np.bool_)
    _edges_free(sx, sy, ex, ey, sc, ec, n_better, free, raster, fparams)
    queue = np.empty(cap, np.int64)
    lbounds = np.empty(cap + 1, np.int64)
    n_rewires = 0
    for i in range(n_better):
        if not free[i]:
            continue
        q, key = better[i], better_keys[i]
        if not key < fstate[KEY, q] - rel_tol * (1.0 + abs(fstate[KEY, q])):
            continue  # an earlier rewire of this call already made q cheaper
        n_levels = _subtree(q, istate, queue, lbounds)
        if depth_new + n_levels > depth_limit:
            continue
        _unlink(q, istate)
        _link(q, new, istate)
        _recompute(
            queue,
            lbounds,
            n_levels,
            nodes,
            fstate,
            istate,
            rows,
            buf_cols,
            buf_f,
            log_w0,
            slots,
            tmp,
            fparams,
            node_cost,
        )
        n_rewires += 1
    return n_rewires


@helper
def _choose_parent(
    x: float,
    y: float,
    clearance: float,
    pull: float,
    near_ids: np.ndarray,
    n_near: int,
    r_cols: np.ndarray,
    r_f: np.ndarray,
    m: int,
    nodes: np.ndarray,
    fstate: np.ndarray,
    istate: np.ndarray,
    rows: np.ndarray,
    log_w0: np.ndarray,
    raster: np.ndarray,
    fparams: np.ndarray,
    iparams: np.ndarray,
    slots: np.ndarray,
    tmp: np.ndarray,
) -> tuple[int, float, float, float]:
    """``rrt_star.choose_parent``: ``(parent or -1, s, b, key)``."""
    node_cost = iparams[I_NODE_COST] != 0
    cand = np.empty(n_near, np.int64)
    n_cand = np.int64(0)
    for i in range(n_near):
        if istate[DEPTH, near_ids[i]] < iparams[I_DEPTH_LIMIT]:
            cand[n_cand] = near_ids[i]
            n_cand += 1
    if n_cand == 0:
        return -1, 0.0, 0.0, 0.0
    for j in range(m):
        slots[j] = j
    ss = np.empty(n_cand)
    bs = np.empty(n_cand)
    keys = np.empty(n_cand)
    for i in range(n_cand):
        s, b = _child_stats(
            cand[i], slots, m, r_cols, r_f, log_w0, rows, fstate, tmp, fparams[F_RATIO_FLOOR]
        )
        ss[i], bs[i] = s, b
        keys[i] = _key(cand[i], x, y, pull, s, b, nodes, fstate, fparams, node_cost)
    order = _stable_order(keys)
    best = order[0]
    q = cand[best]
    radius, slack = fparams[F_RADIUS], fparams[F_SLACK]
    surplus = max(fstate[CLEAR, q] - slack, 0.0) + max(clearance - slack, 0.0)
    if clearance >= radius and _py_norm(nodes[q, 0] - x, nodes[q, 1] - y) <= surplus:
        return q, ss[best], bs[best], keys[best]  # edge_certified: no raster sample needed
    sx = np.empty(n_cand)
    sy = np.empty(n_cand)
    sc = np.empty(n_cand)
    for i in range(n_cand):
        c = cand[order[i]]
        sx[i], sy[i], sc[i] = nodes[c, 0], nodes[c, 1], fstate[CLEAR, c]
    ex = np.full(n_cand, x)
    ey = np.full(n_cand, y)
    ec = np.full(n_cand, clearance)
    free = np.empty(n_cand, np.bool_)
    _edges_free(sx, sy, ex, ey, sc, ec, n_cand, free, raster, fparams)
    for i in range(n_cand):
        if free[i]:
            j = order[i]
            return cand[j], ss[j], bs[j], keys[j]
    return -1, 0.0, 0.0, 0.0


@helper
def _add(
    x: float,
    y: float,
    clearance: float,
    parent: int,
    pull: float,
    s: float,
    b: float,
    key: float,
    r_cols: np.ndarray,
    r_f: np.ndarray,
    m: int,
    nodes: np.ndarray,
    fstate: np.ndarray,
    istate: np.ndarray,
    rows: np.ndarray,
    buf_cols: np.ndarray,
    buf_f: np.ndarray,
    counts: np.ndarray,
) -> int:
    """``Tree.add``: the new node under ``parent`` with its reading stored; returns its index."""
    k = counts[N_NODES]
    nodes[k, 0], nodes[k, 1] = x, y
    fstate[CLEAR, k] = clearance
    istate[DEPTH, k] = istate[DEPTH, parent] + 1
    fstate[LENGTH, k] = fstate[LENGTH, parent] + _py_norm(
        x - nodes[parent, 0], y - nodes[parent, 1]
    )
    fstate[PULL, k] = pull
    fstate[S, k], fstate[B, k] = s, b
    fstate[KEY, k] = key
    for c in range(rows.shape[1]):
        rows[k, c] = rows[parent, c]
    at = counts[USED]
    for j in range(m):
        rows[k, r_cols[j]] += r_f[V, j]
        buf_cols[at + j] = r_cols[j]
        buf_f[V, at + j] = r_f[V, j]
        buf_f[EM1, at + j] = r_f[EM1, j]
        buf_f[EVV, at + j] = r_f[EVV, j]
    istate[OWN_START, k], istate[OWN_LEN, k] = at, m
    istate[HEAD, k] = -1
    _link(k, parent, istate)
    counts[USED] = at + m
    counts[N_NODES] = k + 1
    return k


@inline
def _done(fstate: np.ndarray, istate: np.ndarray, n: int, iparams: np.ndarray) -> bool:
    """``rrt_star._done`` once informative: the rule's path has >= horizon edges."""
    leaf = 0
    if iparams[I_LEAST_COST]:
        if n >= 2:
            leaf = 1
            for k in range(2, n):
                if fstate[KEY, k] < fstate[KEY, leaf]:
                    leaf = k
    else:
        for k in range(1, n):
            if istate[DEPTH, k] > istate[DEPTH, leaf]:
                leaf = k
    return istate[DEPTH, leaf] >= iparams[I_HORIZON]


@inline
def _nearest(
    px: float, py: float, nodes: np.ndarray, istate: np.ndarray, n: int, depth_limit: int
) -> int:
    """``rrt_star.nearest``: the expandable node nearest to (px, py) (ties: lowest index)."""
    i_near, best = -1, math.inf
    for k in range(n):
        if istate[DEPTH, k] < depth_limit:
            dx, dy = nodes[k, 0] - px, nodes[k, 1] - py
            d2 = dx * dx + dy * dy
            if d2 < best:
                i_near, best = k, d2
    return i_near


@inline
def _steer(fx: float, fy: float, px: float, py: float, step: float) -> tuple[float, float]:
    """``rrt_star.steer``: ``step`` [m] from (fx, fy) towards (px, py), or (px, py) if closer."""
    dx, dy = px - fx, py - fy
    dist = _py_norm(dx, dy)
    if dist <= step:
        return px, py
    scale = step / dist
    return fx + dx * scale, fy + dy * scale


@inline
def _near(
    x: float, y: float, nodes: np.ndarray, n: int, r_near: float, i_near: int, out: np.ndarray
) -> int:
    """``rrt_star.near`` into ``out`` (sorted), ``i_near`` always included; returns the count."""
    n_near, found = np.int64(0), False
    for k in range(n):
        dx, dy = nodes[k, 0] - x, nodes[k, 1] - y
        if dx * dx + dy * dy <= r_near * r_near:
            out[n_near] = k
            n_near += 1
            found = found or k == i_near
    if not found:  # the steered point may fall at r_near by round-off
        j = n_near
        while j > 0 and out[j - 1] > i_near:
            out[j] = out[j - 1]
            j -= 1
        out[j] = i_near
        n_near += 1
    return n_near


@kernel
def grow(
    it: int,
    end: int,
    samples: np.ndarray,
    block_start: int,
    nodes: np.ndarray,
    fstate: np.ndarray,
    istate: np.ndarray,
    rows: np.ndarray,
    buf_cols: np.ndarray,
    buf_f: np.ndarray,
    counts: np.ndarray,
    bel_pos: np.ndarray,
    bel_key: np.ndarray,
    log_w0: np.ndarray,
    pull_x: np.ndarray,
    pull_y: np.ndarray,
    raster: np.ndarray,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    fparams: np.ndarray,
    iparams: np.ndarray,
) -> tuple[int, int]:
    """Iterations ``it .. end - 1`` of the growth loop (sample i is ``samples[i -
    block_start]``). Returns ``(status, next iteration)``: DONE (the block is used up), STOPPED
    (the reference's ``break``) or FULL (the reading buffers cannot take iteration ``it``'s
    reading: enlarge them and call again from there)."""
    cap = nodes.shape[0]
    n_bel = bel_pos.shape[0]
    depth_limit = iparams[I_DEPTH_LIMIT]
    step, r_near, radius = fparams[F_STEP], fparams[F_R_NEAR], fparams[F_RADIUS]
    near_ids = np.empty(cap + 1, np.int64)
    r_cols = np.empty(n_bel + 1, np.int64)
    r_f = np.empty((3, n_bel + 1))
    slots = np.empty(n_bel + 1, np.int64)
    tmp = np.empty((2, n_bel + 1))
    while it < end:
        px, py = samples[it - block_start, 0], samples[it - block_start, 1]
        it += 1
        n = counts[N_NODES]
        i_near = _nearest(px, py, nodes, istate, n, depth_limit)
        if i_near < 0:
            return STOPPED, it
        fx, fy = nodes[i_near, 0], nodes[i_near, 1]
        x, y = _steer(fx, fy, px, py, step)
        if _py_norm(x - fx, y - fy) < 1e-9:
            continue
        clearance = _clearance_at(x, y, raster, fparams)
        if clearance < radius:
            continue
        n_near = _near(x, y, nodes, n, r_near, i_near, near_ids)
        m = _reading(
            x, y, bel_pos, bel_key, r_cols, r_f, blocks, label, ids, bounds, fparams, iparams
        )
        if counts[USED] + m > buf_cols.size:
            return FULL, it - 1
        pull = _pull(x, y, pull_x, pull_y) if iparams[I_USE_PULL] else 0.0
        parent, s, b, key = _choose_parent(
            x,
            y,
            clearance,
            pull,
            near_ids,
            n_near,
            r_cols,
            r_f,
            m,
            nodes,
            fstate,
            istate,
            rows,
            log_w0,
            raster,
            fparams,
            iparams,
            slots,
            tmp,
        )
        if parent < 0:
            continue
        new = _add(
            x,
            y,
            clearance,
            parent,
            pull,
            s,
            b,
            key,
            r_cols,
            r_f,
            m,
            nodes,
            fstate,
            istate,
            rows,
            buf_cols,
            buf_f,
            counts,
        )
        counts[REWIRES] += _rewire(
            new,
            near_ids,
            n_near,
            nodes,
            fstate,
            istate,
            rows,
            buf_cols,
            buf_f,
            log_w0,
            raster,
            fparams,
            iparams,
            slots,
            tmp,
        )
        if iparams[I_MIN_LENGTH]:
            if counts[INFORMATIVE] == 0 and abs(s - b - fparams[F_OFFSET]) >= 1e-6:
                counts[INFORMATIVE] = 1
            if counts[INFORMATIVE] and _done(fstate, istate, counts[N_NODES], iparams):
                return STOPPED, it
    return DONE, it


@kernel
def block_samples(
    n: int,
    uniforms: np.ndarray,
    normals: np.ndarray,
    rect_ids: np.ndarray,
    rect_cdf: np.ndarray,
    bounds: np.ndarray,
    particle_cdf: np.ndarray,
    particle_xy: np.ndarray,
    bias: float,
    jitter: float,
) -> np.ndarray:
    """``baselines.rrt_star.sample_points`` from its draws: (n, 2) samples [m].

    ``uniforms`` (4n or 5n,) and ``normals`` (n, 2) are the block's draws (``_sample_draws``;
    the fifth n uniforms and the normals only when samples are biased to particles, else
    ``normals`` is empty): the accessible free rectangle ``rect_ids[searchsorted(rect_cdf,
    u, "right")]`` and the place in its ``bounds`` row; a biased sample is the particle
    ``searchsorted(particle_cdf, u, "right")`` of ``particle_xy`` plus ``jitter`` · normals.
    """
    points = np.empty((n, 2))
    for i in range(n):
        k = rect_ids[_bisect(rect_cdf, uniforms[n + i], True)]
        x0, x1, y0, y1 = bounds[k, 0], bounds[k, 1], bounds[k, 2], bounds[k, 3]
        points[i, 0] = x0 + uniforms[2 * n + 2 * i] * (x1 - x0)
        points[i, 1] = y0 + uniforms[2 * n + 2 * i + 1] * (y1 - y0)
    if normals.shape[0] == 0:
        return points
    for i in range(n):
        if uniforms[i] < bias:
            j = _bisect(particle_cdf, uniforms[4 * n + i], True)
            points[i, 0] = particle_xy[j, 0] + normals[i, 0] * jitter
            points[i, 1] = particle_xy[j, 1] + normals[i, 1] * jitter
    return points


@kernel
def path_sums(parents: np.ndarray, depths: np.ndarray, costs: np.ndarray) -> np.ndarray:
    """``baselines.rrt_star._path_sums``: (n,) the sum of ``costs`` (n,) over each node's path,
    root excluded, level by level (a node's sum is its parent's plus its own cost)."""
    n = parents.size
    acc = np.zeros(n)
    deepest = 0
    for k in range(n):
        deepest = max(deepest, depths[k])
    for depth in range(1, deepest + 1):
        for k in range(n):
            if depths[k] == depth:
                acc[k] = acc[parents[k]] + costs[k]
    return acc
