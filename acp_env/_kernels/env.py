"""Compiled env kernels: floor-plan point tests, the fused particle-filter step, sensor readings,
belief summaries and observation rasters.

Every kernel reproduces its numpy reference operation by operation (same formulas, same order
of floating-point operations, numpy's pairwise summation where numpy sums), so positions,
resampling indices, readings and rasters are bit for bit those of the reference. The exceptions
are ``log``/``exp``, which here are the C library's (numpy's SIMD versions may differ in the last
bit: the one-kernel filter step ``pf_step``, which computes both, runs only where they do not,
see ``libm_is_numpys``); ``erfc`` is a port of scipy's (cephes) so that it matches
``scipy.special.erfc`` exactly. The PCG64 section draws numpy's normals and uniforms from a
generator's own state (``acp_env._kernels.pcg64``).

Floor-plan arrays (from :class:`acp_env.maps.FloorPlan`, see ``FloorPlan.kernel_geometry``):
``blocks`` (⌈R/8⌉, ⌈C/8⌉) int16 the label shared by all cells of an 8 × 8 block, or -3 (a small
table that stays in cache: most points are answered by it),
``label`` (R·C,) int16 cell label (k: inside free rectangle k; -1: wall; -2: test exactly),
``ids`` (2, R·C) int16 the free rectangles overlapping each cell, ``bounds`` (K, 4) float64
``[x0, x1, y0, y1]`` [m], ``origin`` (2,) [m], ``inv_cell`` [1/m], ``rows``, ``cols``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic
from numba.np.random._constants import (  # numpy's ziggurat tables, as numba copied them
    fi_double,
    ki_double,
    wi_double,
    ziggurat_nor_inv_r,
    ziggurat_nor_r,
)

from acp_env._kernels import helper, inline, kernel
from acp_env._kernels.pcg64 import words_of  # noqa: F401 (the generators' state views)

# ------------------------------------------------------------------------------ numerics

# cephes ndtr.c coefficients (as in scipy.special.erfc)
_ERFC_P = np.array(
    [
        2.46196981473530512524e-10,
        5.64189564831068821977e-1,
        7.46321056442269912687e0,
        4.86371970985681366614e1,
        1.96520832956077098242e2,
        5.26445194995477358631e2,
        9.34528527171957607540e2,
        1.02755188689515710272e3,
        5.57535335369399327526e2,
    ]
)
_ERFC_Q = np.array(
    [
        1.32281951154744992508e1,
        8.67072140885989742329e1,
        3.54937778887819891062e2,
        9.75708501743205489753e2,
        1.82390916687909736289e3,
        2.24633760818710981792e3,
        1.65666309194161350182e3,
        5.57535340817727675546e2,
    ]
)
_ERFC_R = np.array(
    [
        5.64189583547755073984e-1,
        1.27536670759978104416e0,
        5.01905042251180477414e0,
        6.16021097993053585195e0,
        7.40974269950448939160e0,
        2.97886665372100240670e0,
    ]
)
_ERFC_S = np.array(
    [
        2.26052863220117276590e0,
        9.39603524938001434673e0,
        1.20489539808096656605e1,
        1.70814450747565897222e1,
        9.60896809063285878198e0,
        3.36907645100081516050e0,
    ]
)
_ERF_T = np.array(
    [
        9.60497373987051638749e0,
        9.00260197203842689217e1,
        2.23200534594684319226e3,
        7.00332514112805075473e3,
        5.55923013010394962768e4,
    ]
)
_ERF_U = np.array(
    [
        3.35617141647503099647e1,
        5.21357949780152679795e2,
        4.59432382970980127987e3,
        2.26290000613890934246e4,
        4.92673942608635921086e4,
    ]
)
_MAXLOG = 7.09782712893383996843e2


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


@inline
def _erfc(a: float) -> float:
    """``scipy.special.erfc`` (cephes), bit for bit."""
    if math.isnan(a):
        return a
    x = -a if a < 0.0 else a
    if x < 1.0:  # 1 - erf(a), with erf(-a) = -erf(a)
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


@kernel
def erfc_many(a: np.ndarray) -> np.ndarray:
    """(n,) ``erfc`` of (n,) float64 (for the tests)."""
    out = np.empty(a.size)
    for i in range(a.size):
        out[i] = _erfc(a[i])
    return out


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


@kernel
def pairwise_sum(a: np.ndarray, lo: int, n: int) -> float:
    """``a[lo:lo+n].sum()`` exactly as numpy sums float64 (pairwise, blocks of 128).

    numpy recurses, splitting n into ``n2 = n//2 - (n//2) % 8`` and ``n - n2``; this walks the
    same tree with an explicit stack (numba's cache mishandles recursive functions).
    """
    if n <= 128:
        return 0.0 + _sum_block(a, lo, n)
    starts = np.empty(64, np.int64)
    sizes = np.empty(64, np.int64)
    phase = np.zeros(64, np.int64)
    values = np.empty(64)
    top, n_values = 0, 0
    starts[0], sizes[0] = lo, n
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


# ------------------------------------------------------------------------------ PCG64 stream
# numpy's algorithms (``numpy/random/src/pcg64/pcg64.h``: step, then XSL-RR output;
# ``distributions.c``: ``random_standard_normal``, ``next_double``) with numpy's ziggurat tables
# (as numba ships them for its own ``Generator`` support); the ziggurat's rejection branches call
# the C library's ``exp`` and ``log1p``, as numpy does. ``words`` is a generator's state view
# (``acp_env._kernels.pcg64.words_of``), advanced in place.

_MULT_LO = np.uint64(0x4385DF649FCCF645)  # PCG_DEFAULT_MULTIPLIER_128, low and high words
_MULT_HI = np.uint64(0x2360ED051FC65DA4)
_U1, _U8, _U11, _U58, _U63 = (np.uint64(k) for k in (1, 8, 11, 58, 63))
_LOW52 = np.uint64(0x000FFFFFFFFFFFFF)
_BYTE = np.uint64(0xFF)
_TO_DOUBLE = 1.0 / 9007199254740992.0  # 2**-53
_SIGN = np.array([1.0, -1.0])  # by the ziggurat's sign bit


@intrinsic
def _mulhi(typingctx: object, a: types.Integer, b: types.Integer) -> tuple[Any, Any]:
    """The high 64 bits of the 128-bit product ``a * b`` (uint64): one ``mul`` on x86-64, as
    numpy's ``__uint128_t`` arithmetic compiles to."""

    def codegen(context: object, builder: ir.IRBuilder, signature: object, args: list[Any]) -> Any:
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))

    return types.uint64(types.uint64, types.uint64), codegen


@inline
def _step(
    lo: np.uint64, hi: np.uint64, inc_lo: np.uint64, inc_hi: np.uint64
) -> tuple[np.uint64, np.uint64, np.uint64]:
    """``pcg64_next64``: the new state ``(lo, hi)`` = state · multiplier + increment
    (mod 2**128), and the XSL-RR output of the new state."""
    new_hi = _mulhi(lo, _MULT_LO) + lo * _MULT_HI + hi * _MULT_LO  # type: ignore[call-arg]
    new_lo = lo * _MULT_LO
    added = new_lo + inc_lo
    new_hi = new_hi + inc_hi + (_U1 if added < new_lo else np.uint64(0))
    x = new_hi ^ added
    rot = new_hi >> _U58
    return added, new_hi, (x >> rot) | (x << ((np.uint64(64) - rot) & _U63))


@inline
def _next64(words: np.ndarray) -> np.uint64:
    """One 64-bit output; the state is read from and written back to ``words``."""
    lo, hi, out = _step(words[0], words[1], words[2], words[3])
    words[0], words[1] = lo, hi
    return out


@inline
def _next_double(words: np.ndarray) -> float:
    return float(np.int64(_next64(words) >> _U11)) * _TO_DOUBLE


@helper
def _rejected(words: np.ndarray, idx: np.uint64, rabs: np.uint64, x: float) -> tuple[bool, float]:
    """The ziggurat's slow path for a first draw outside its layer's box (0.7 % of draws):
    ``(accepted, value)``; more draws come from ``words``."""
    if idx == 0:  # the tail beyond r
        while True:
            xx = -ziggurat_nor_inv_r * np.log1p(-_next_double(words))
            yy = -np.log1p(-_next_double(words))
            if yy + yy > xx * xx:
                if (rabs >> _U8) & _U1:
                    return True, -(ziggurat_nor_r + xx)
                return True, ziggurat_nor_r + xx
    u = _next_double(words)
    return (fi_double[idx - _U1] - fi_double[idx]) * u + fi_double[idx] < np.exp(-0.5 * x * x), x


@kernel
def standard_normal(words: np.ndarray, n: int) -> np.ndarray:
    """``rng.standard_normal(n)`` for the generator whose state view is ``words``: numpy's
    ``random_standard_normal`` (ziggurat, 256 layers) n times."""
    out = np.empty(n)
    lo, hi, inc_lo, inc_hi = words[0], words[1], words[2], words[3]
    for i in range(n):
        while True:
            lo, hi, r = _step(lo, hi, inc_lo, inc_hi)
            idx = r & _BYTE
            r = r >> _U8
            rabs = (r >> _U1) & _LOW52
            # rabs < 2**52: exact, and a signed conversion is one instruction; numpy's
            # `if (sign) x = -x` as a product with ±1 (exact): a branch taken half the time at
            # random was mispredicted half the time, and the normals took twice as long
            x = float(np.int64(rabs)) * wi_double[idx] * _SIGN[r & _U1]
            if rabs < ki_double[idx]:  # 99.3 % of the draws
                out[i] = x
                break
            words[0], words[1] = lo, hi
            accepted, x = _rejected(words, idx, rabs, x)
            lo, hi = words[0], words[1]
            if accepted:
                out[i] = x
                break
    words[0], words[1] = lo, hi
    return out


# ------------------------------------------------------------------------------ geometry

_BLOCK_SHIFT = 3  # blocks of 8 x 8 raster cells (FloorPlan.BLOCK)


@helper
def _rects(
    xs: np.ndarray,
    ys: np.ndarray,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    ox: float,
    oy: float,
    inv_cell: float,
    rows: int,
    cols: int,
) -> np.ndarray:
    """(n,) int64 ``FloorPlan.free_rect_index`` of the points ``(xs, ys)`` (n,) each [m]: a free
    rectangle holding the point (the raster cell's first layer wins), or -1 (in a wall).

    A batch per call: a helper called per point would pay numba's reference counting of its
    array arguments at every call (~10x the lookup itself).
    """
    out = np.empty(xs.size, np.int64)
    for i in range(xs.size):
        x, y = xs[i], ys[i]
        u = min(max(int((x - ox) * inv_cell), 0), cols - 1)
        v = min(max(int((y - oy) * inv_cell), 0), rows - 1)
        f = v * cols + u
        k = blocks[v >> _BLOCK_SHIFT, u >> _BLOCK_SHIFT]  # small, stays in cache
        if k == -3:  # the block is not uniform: the cell's own label
            k = label[f]
        if k == -2:  # a rectangle edge cuts the cell: test the point exactly
            k = -1
            for layer in (1, 0):  # layer 0 wins
                r = ids[layer, f]
                if (
                    r >= 0
                    and bounds[r, 0] <= x <= bounds[r, 1]
                    and bounds[r, 2] <= y <= bounds[r, 3]
                ):
                    k = r
        out[i] = k
    return out


@helper
def _segments_clear(
    sx: np.ndarray,
    sy: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    n_inner: int,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    ox: float,
    oy: float,
    inv_cell: float,
    rows: int,
    cols: int,
) -> np.ndarray:
    """(n,) True where every inner sample ``s + (j / n_inner)·d``, 0 < j < n_inner, of segment
    ``s → s + d`` is in free space (``FloorPlan.inner_free``'s samples)."""
    n = sx.size
    k = max(n_inner - 1, 0)
    xs = np.empty(n * k)
    ys = np.empty(n * k)
    for i in range(n):
        for j in range(1, n_inner):
            f = j / n_inner
            xs[i * k + j - 1] = sx[i] + f * dx[i]
            ys[i * k + j - 1] = sy[i] + f * dy[i]
    hit = _rects(xs, ys, blocks, label, ids, bounds, ox, oy, inv_cell, rows, cols)
    clear = np.ones(n, np.bool_)
    for i in range(n):
        for j in range(k):
            if hit[i * k + j] < 0:
                clear[i] = False
                break
    return clear


@kernel
def free_rect_index(
    points: np.ndarray,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    ox: float,
    oy: float,
    inv_cell: float,
    rows: int,
    cols: int,
) -> np.ndarray:
    """(N,) int64 ``FloorPlan.free_rect_index`` of points (N, 2)."""
    xs = np.ascontiguousarray(points[:, 0])
    ys = np.ascontiguousarray(points[:, 1])
    return _rects(xs, ys, blocks, label, ids, bounds, ox, oy, inv_cell, rows, cols)


@kernel
def first_outside(
    points: np.ndarray,
    rect_accessible: np.ndarray,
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
    """The first of the points (N, 2) in a wall or in a free rectangle that is not accessible
    (``rect_accessible`` (K,) bool), -1 if every point is in the accessible region."""
    rects = free_rect_index(points, blocks, label, ids, bounds, ox, oy, inv_cell, rows, cols)
    for i in range(rects.size):
        if rects[i] < 0 or not rect_accessible[rects[i]]:
            return i
    return -1


# ------------------------------------------------------------------------------ particle filter


@kernel
def pf_predict(
    positions: np.ndarray,
    rects: np.ndarray,
    normals: np.ndarray,
    sigma: float,
    wall2: float,
    step: float,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    ox: float,
    oy: float,
    inv_cell: float,
    rows: int,
    cols: int,
) -> None:
    """``ParticleFilter.predict`` in place: random walk ``positions + sigma·normals`` (N, 2);
    a move ending outside free space or whose inner samples (every ``step`` m, the count set by
    the longest candidate move, as in ``FloorPlan.inner_free``) hit a wall is rejected.

    ``wall2`` is the squared wall thickness: shorter moves, and moves within one free rectangle,
    need no inner samples.
    """
    n = positions.shape[0]
    px = np.empty(n)
    py = np.empty(n)
    for i in range(n):
        px[i] = normals[i, 0] * sigma + positions[i, 0]
        py[i] = normals[i, 1] * sigma + positions[i, 1]
    new_rect = _rects(px, py, blocks, label, ids, bounds, ox, oy, inv_cell, rows, cols)
    # moves between rectangles that are long enough to cross a wall: test their inner samples
    candidate = np.zeros(n, np.bool_)
    longest2 = -1.0
    n_candidates = 0
    for i in range(n):
        if new_rect[i] >= 0 and new_rect[i] != rects[i]:
            dx = px[i] - positions[i, 0]
            dy = py[i] - positions[i, 1]
            length2 = dx * dx + dy * dy
            if length2 >= wall2:
                candidate[i] = True
                n_candidates += 1
                longest2 = max(longest2, length2)
    clear = np.ones(n, np.bool_)
    if n_candidates:
        which = np.flatnonzero(candidate)
        sx = np.empty(n_candidates)
        sy = np.empty(n_candidates)
        dx_ = np.empty(n_candidates)
        dy_ = np.empty(n_candidates)
        for c in range(n_candidates):
            i = which[c]
            sx[c], sy[c] = positions[i, 0], positions[i, 1]
            dx_[c], dy_[c] = px[i] - sx[c], py[i] - sy[c]
        n_inner = math.ceil(math.sqrt(longest2) / step)
        ok = _segments_clear(
            sx, sy, dx_, dy_, n_inner, blocks, label, ids, bounds, ox, oy, inv_cell, rows, cols
        )
        for c in range(n_candidates):
            clear[which[c]] = ok[c]
    for i in range(n):
        if new_rect[i] >= 0 and clear[i]:
            positions[i, 0] = px[i]
            positions[i, 1] = py[i]
            rects[i] = new_rect[i]


@kernel
def likelihood_pairs(
    points: np.ndarray,
    robot_xy: np.ndarray,
    readings: np.ndarray,
    r2: float,
    r50: float,
    scale: float,
    fp: float,
    gain: float,
    occlusion: bool,
    wall2: float,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    ox: float,
    oy: float,
    inv_cell: float,
    rows: int,
    cols: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The in-range (robot, point) pairs of ``RFIDSensor.log_likelihood_many`` and the
    likelihood of each pair's reading: ``(robot (P,), point (P,), likelihood (P,))``.

    points (N, 2), robot_xy (m, 2) [m], readings (m,) bool; pairs in ``np.nonzero`` order
    (robot-major); ``r2`` squared range, ``gain`` = 1 - fp - fn. With ``occlusion`` a wall
    between reader and point (inner samples every 0.1 m, their count set by the longest pair of
    the batch) zeroes the detection probability. The caller takes numpy's ``log`` of the
    likelihoods (see the module docstring) and passes it to :func:`sum_log_likelihood`.
    """
    n = points.shape[0]
    m = robot_xy.shape[0]
    cap = n * m
    pair_robot = np.empty(cap, np.int64)
    pair_point = np.empty(cap, np.int64)
    pair_d2 = np.empty(cap)
    n_pairs = 0
    for i in range(m):
        rx, ry = robot_xy[i, 0], robot_xy[i, 1]
        for j in range(n):
            dx = points[j, 0] - rx
            dy = points[j, 1] - ry
            d2 = dx * dx
            d2 += dy * dy
            if d2 < r2:
                pair_robot[n_pairs] = i
                pair_point[n_pairs] = j
                pair_d2[n_pairs] = d2
                n_pairs += 1
    visible = np.ones(n_pairs, np.bool_)
    if occlusion and n_pairs > 0:
        robot_rect = _rects(
            np.ascontiguousarray(robot_xy[:, 0]),
            np.ascontiguousarray(robot_xy[:, 1]),
            blocks,
            label,
            ids,
            bounds,
            ox,
            oy,
            inv_cell,
            rows,
            cols,
        )
        qx = np.empty(n_pairs)
        qy = np.empty(n_pairs)
        for q in range(n_pairs):
            qx[q] = points[pair_point[q], 0]
            qy[q] = points[pair_point[q], 1]
        point_rect = _rects(qx, qy, blocks, label, ids, bounds, ox, oy, inv_cell, rows, cols)
        candidate = np.zeros(n_pairs, np.bool_)
        longest2 = -1.0
        for q in range(n_pairs):
            a, b = robot_rect[pair_robot[q]], point_rect[q]
            if a < 0 or b < 0:
                visible[q] = False
            elif a != b and pair_d2[q] >= wall2:
                candidate[q] = True
                longest2 = max(longest2, pair_d2[q])
        if longest2 >= 0.0:
            which = np.flatnonzero(candidate)
            sx = np.empty(which.size)
            sy = np.empty(which.size)
            dx_ = np.empty(which.size)
            dy_ = np.empty(which.size)
            for c in range(which.size):
                q = which[c]
                sx[c], sy[c] = robot_xy[pair_robot[q], 0], robot_xy[pair_robot[q], 1]
                dx_[c], dy_[c] = qx[q] - sx[c], qy[q] - sy[c]
            n_inner = math.ceil(math.sqrt(longest2) / 0.1)
            ok = _segments_clear(
                sx, sy, dx_, dy_, n_inner, blocks, label, ids, bounds, ox, oy, inv_cell, rows, cols
            )
            for c in range(which.size):
                visible[which[c]] = ok[c]
    likelihood = np.empty(n_pairs)
    for q in range(n_pairs):
        p_det = 0.5 * _erfc((math.sqrt(pair_d2[q]) - r50) * scale)
        if not visible[q]:
            p_det = p_det * 0.0
        p_true = fp + gain * p_det
        likelihood[q] = p_true if readings[pair_robot[q]] else 1.0 - p_true
    return pair_robot[:n_pairs], pair_point[:n_pairs], likelihood


@kernel
def sum_log_likelihood(
    prior: np.ndarray,
    pair_robot: np.ndarray,
    pair_point: np.ndarray,
    values: np.ndarray,
    readings: np.ndarray,
    fp: float,
    log_rest: np.ndarray,
) -> np.ndarray:
    """(N,) ``prior`` + the summed log-likelihood of every robot's reading.

    ``values`` (P,) are the pairs' log-likelihoods; out of range a reading's log-likelihood is
    ``log_rest[1]`` (positive) or ``log_rest[0]`` (negative), numpy's ``log(fp)`` and
    ``log(1 - fp)``; where that is impossible (``fp = 0``) the points out of this robot's range
    get -inf. The sums run in the reference's order (a ``bincount`` over the pairs, then numpy's
    pairwise sum of the per-robot rest).
    """
    n = prior.size
    m = readings.size
    finite_rest = np.empty(m)
    impossible = np.zeros(m, np.bool_)
    for i in range(m):
        rest = fp if readings[i] else 1.0 - fp
        impossible[i] = rest <= 0.0
        if impossible[i]:
            finite_rest[i] = 0.0
        else:
            finite_rest[i] = log_rest[1] if readings[i] else log_rest[0]
    total = np.zeros(n)
    for q in range(pair_point.size):
        total[pair_point[q]] += values[q] - finite_rest[pair_robot[q]]
    rest_sum = pairwise_sum(finite_rest, np.int64(0), np.int64(m))
    for j in range(n):
        total[j] += rest_sum
    for i in range(m):
        if impossible[i]:
            seen = np.zeros(n, np.bool_)
            for q in range(pair_point.size):
                if pair_robot[q] == i:
                    seen[pair_point[q]] = True
            for j in range(n):
                if not seen[j]:
                    total[j] = -math.inf
    for j in range(n):
        total[j] = prior[j] + total[j]
    return total


@kernel
def shift_by_max(log_w: np.ndarray) -> tuple[bool, np.ndarray]:
    """``(finite, log_w - max(log_w))``; ``finite`` is False if the max is not finite."""
    top = -math.inf
    for i in range(log_w.size):
        if log_w[i] > top or math.isnan(log_w[i]):
            top = log_w[i]
    if not math.isfinite(top):
        return False, log_w
    shifted = np.empty(log_w.size)
    for i in range(log_w.size):
        shifted[i] = log_w[i] - top
    return True, shifted


@helper
def _distinct(shifted: np.ndarray, pair_point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(distinct, slot)`` with ``shifted == distinct[slot]``: slot 0 holds the value of the
    first particle that no pair reaches, and every particle with exactly that value shares it;
    each other particle has a slot of its own. After a resampling the particles out of every
    robot's range all have one log-weight, so ``distinct`` is short: numpy's ``exp`` of it,
    indexed by ``slot``, is ``exp(shifted)`` bit for bit (equal inputs, equal outputs; -0.0
    and 0.0 both give 1) at the cost of a few exponentials instead of N."""
    n = shifted.size
    reached = np.zeros(n, np.bool_)
    for q in range(pair_point.size):
        reached[pair_point[q]] = True
    common = shifted[0]
    for j in range(n):
        if not reached[j]:
            common = shifted[j]
            break
    distinct = np.empty(n + 1)
    distinct[0] = common
    slot = np.empty(n, np.int64)
    k = 1
    for j in range(n):
        if shifted[j] == common:
            slot[j] = 0
        else:
            distinct[k] = shifted[j]
            slot[j] = k
            k += 1
    return distinct[:k], slot


@kernel
def pf_posterior(
    prior: np.ndarray,
    pair_robot: np.ndarray,
    pair_point: np.ndarray,
    values: np.ndarray,
    readings: np.ndarray,
    fp: float,
    log_rest: np.ndarray,
) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`sum_log_likelihood` then :func:`shift_by_max`, in one call, and the shifted
    values as :func:`_distinct` gives them: ``(finite, shifted, distinct, slot)``."""
    finite, shifted = shift_by_max(
        sum_log_likelihood(prior, pair_robot, pair_point, values, readings, fp, log_rest)
    )
    distinct, slot = _distinct(shifted, pair_point)
    return finite, shifted, distinct, slot


@kernel
def pf_predict_pairs(
    positions: np.ndarray,
    rects: np.ndarray,
    normals: np.ndarray,
    sigma: float,
    step: float,
    robot_xy: np.ndarray,
    readings: np.ndarray,
    r2: float,
    r50: float,
    scale: float,
    fp: float,
    gain: float,
    occlusion: bool,
    wall2: float,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    ox: float,
    oy: float,
    inv_cell: float,
    rows: int,
    cols: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`pf_predict` (in place) then :func:`likelihood_pairs` of the moved particles."""
    pf_predict(
        positions,
        rects,
        normals,
        sigma,
        wall2,
        step,
        blocks,
        label,
        ids,
        bounds,
        ox,
        oy,
        inv_cell,
        rows,
        cols,
    )
    return likelihood_pairs(
        positions,
        robot_xy,
        readings,
        r2,
        r50,
        scale,
        fp,
        gain,
        occlusion,
        wall2,
        blocks,
        label,
        ids,
        bounds,
        ox,
        oy,
        inv_cell,
        rows,
        cols,
    )


@kernel
def systematic_resample(weights: np.ndarray, u: float) -> np.ndarray:
    """``acp_env.belief.systematic_resample`` with the uniform draw ``u`` given: (N,) indices."""
    n = weights.size
    cumulative = np.empty(n)
    acc = 0.0
    for i in range(n):
        acc += weights[i]
        cumulative[i] = acc
    last = cumulative[n - 1]
    out = np.empty(n, np.int64)
    filled = 0
    previous = 0.0
    for i in range(n):
        edge = math.ceil((cumulative[i] / last) * n - u)
        edge = min(max(edge, 0.0), float(n))
        count = int(edge - previous)
        previous = edge
        for _ in range(count):
            out[filled] = i
            filled += 1
    return out[:filled]


@kernel
def pf_resample(
    positions: np.ndarray, rects: np.ndarray, weights: np.ndarray, u: float
) -> tuple[np.ndarray, np.ndarray]:
    """Systematic resampling of the particle set: the new ``(positions, rects)``."""
    idx = systematic_resample(weights, u)
    n = idx.size
    new_positions = np.empty((n, 2))
    new_rects = np.empty(n, rects.dtype)
    for i in range(n):
        j = idx[i]
        new_positions[i, 0] = positions[j, 0]
        new_positions[i, 1] = positions[j, 1]
        new_rects[i] = rects[j]
    return new_positions, new_rects


@kernel
def pf_normalise_resample(
    positions: np.ndarray,
    rects: np.ndarray,
    exp_distinct: np.ndarray,
    slot: np.ndarray,
    u: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``ParticleFilter._normalise_shifted`` then :func:`pf_resample`, given the exponentials
    ``exp_distinct[slot]`` (N,) = ``exp(log_w - max)`` (numpy's ``exp``, see
    :func:`_distinct`): the weights are the exponentials over their sum (numpy's pairwise
    sum), and systematic resampling with the uniform draw ``u`` gives the new
    ``(positions, rects)``."""
    n = slot.size
    exp_shifted = np.empty(n)
    for j in range(n):
        exp_shifted[j] = exp_distinct[slot[j]]
    total = pairwise_sum(exp_shifted, np.int64(0), np.int64(n))
    cumulative = np.empty(n)  # np.cumsum of the weights exp_shifted / total
    acc = 0.0
    for i in range(n):
        acc += exp_shifted[i] / total
        cumulative[i] = acc
    last = cumulative[n - 1]
    new_positions = np.empty((n, 2))
    new_rects = np.empty(n, rects.dtype)
    filled = 0
    previous = 0.0
    for i in range(n):  # systematic_resample's copies, written out in place
        edge = math.ceil((cumulative[i] / last) * n - u)
        edge = min(max(edge, 0.0), float(n))
        for _ in range(int(edge - previous)):
            new_positions[filled, 0] = positions[i, 0]
            new_positions[filled, 1] = positions[i, 1]
            new_rects[filled] = rects[i]
            filled += 1
        previous = edge
    return new_positions[:filled], new_rects[:filled]


@kernel
def pf_step(
    positions: np.ndarray,
    rects: np.ndarray,
    prior: np.ndarray,
    words: np.ndarray,
    resample: bool,
    sigma: float,
    step: float,
    robot_xy: np.ndarray,
    readings: np.ndarray,
    r2: float,
    r50: float,
    scale: float,
    fp: float,
    gain: float,
    occlusion: bool,
    wall2: float,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    ox: float,
    oy: float,
    inv_cell: float,
    rows: int,
    cols: int,
    log_rest: np.ndarray,
) -> tuple[bool, bool, np.ndarray, np.ndarray, np.ndarray]:
    """One whole ``ParticleFilter.step`` on a PCG64 generator's stream ``words``:
    ``(finite, resampled, positions, rects, log_w)``.

    The normals (:func:`standard_normal`), :func:`pf_predict_pairs` (``positions`` moved in
    place), the pairs' ``log``, :func:`pf_posterior`'s log-weights shifted by their max, and
    if they are finite and ``resample``: their ``exp``, the uniform draw and the systematic
    resampling (``resampled`` True, the new ``positions``, ``rects``). Otherwise the caller goes
    on from ``log_w`` (the collapse recovery, the ``ess`` rule) with the generator where numpy
    would have it. ``log`` and ``exp`` are the C library's: call this only where numpy's are
    too (:func:`libm_is_numpys`), or the weights could differ from the reference's in the last
    bit.
    """
    n = positions.shape[0]
    normals = standard_normal(words, 2 * n).reshape(n, 2)
    robot, point, likelihood = pf_predict_pairs(
        positions,
        rects,
        normals,
        sigma,
        step,
        robot_xy,
        readings,
        r2,
        r50,
        scale,
        fp,
        gain,
        occlusion,
        wall2,
        blocks,
        label,
        ids,
        bounds,
        ox,
        oy,
        inv_cell,
        rows,
        cols,
    )
    values = np.empty(likelihood.size)
    for q in range(likelihood.size):
        values[q] = math.log(likelihood[q])  # log 0 = -inf, as numpy's (an impossible reading)
    finite, shifted = shift_by_max(
        sum_log_likelihood(prior, robot, point, values, readings, fp, log_rest)
    )
    if not (finite and resample):
        return finite, False, positions, rects, shifted
    distinct, slot = _distinct(shifted, point)
    exp_distinct = np.empty(distinct.size)
    for k in range(distinct.size):
        exp_distinct[k] = math.exp(distinct[k])
    new_positions, new_rects = pf_normalise_resample(
        positions, rects, exp_distinct, slot, _next_double(words)
    )
    return True, True, new_positions, new_rects, shifted


@kernel
def log_exp(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The C library's ``(log(x), exp(y))``, elementwise, as the kernels compute them."""
    logs = np.empty(x.size)
    for i in range(x.size):
        logs[i] = math.log(x[i])
    exps = np.empty(y.size)
    for i in range(y.size):
        exps[i] = math.exp(y[i])
    return logs, exps


class _Libm:
    same: bool | None = None


def libm_is_numpys() -> bool:
    """True if numpy's float64 ``log`` and ``exp`` give the C library's results on this CPU
    (checked once, on 40,000 values over the ranges the filter meets).

    numpy computes them with its own SIMD code where the CPU has AVX-512 (``X86_V4``), and
    those may differ from the C library's in the last bit; elsewhere (AVX2, ARM) numpy calls the
    C library. :func:`pf_step` computes both in the kernel, so it is used only where they agree.
    """
    if _Libm.same is None:
        rng = np.random.default_rng(0)
        x = np.concatenate([rng.random(20_000), [1.0, 0.5, 1e-300, 5e-324, 0.0]])
        y = np.concatenate([-800.0 * rng.random(20_000) ** 3, [0.0, -0.0, -np.inf, -745.2]])
        logs, exps = log_exp(x, y)
        with np.errstate(divide="ignore"):
            _Libm.same = bool(np.array_equal(logs, np.log(x)) and np.array_equal(exps, np.exp(y)))
    return _Libm.same


# ------------------------------------------------------------------------------ sensor


@kernel
def sample_readings(
    robot_xy: np.ndarray,
    tx: float,
    ty: float,
    u: np.ndarray,
    max_range: float,
    r50: float,
    scale: float,
    fp: float,
    gain: float,
    occlusion: bool,
    wall2: float,
    blocks: np.ndarray,
    label: np.ndarray,
    ids: np.ndarray,
    bounds: np.ndarray,
    ox: float,
    oy: float,
    inv_cell: float,
    rows: int,
    cols: int,
) -> tuple[np.ndarray, np.ndarray]:
    """``RFIDSensor.sample`` for every robot with the uniforms ``u`` (m,): (readings, detections).

    ``math.hypot`` and ``math.erfc`` are the C library's, as in the reference.
    """
    m = robot_xy.shape[0]
    readings = np.zeros(m, np.bool_)
    detections = np.zeros(m, np.bool_)
    for i in range(m):
        rx, ry = robot_xy[i, 0], robot_xy[i, 1]
        d = math.hypot(tx - rx, ty - ry)
        p = 0.5 * math.erfc((d - r50) * scale) if d < max_range else 0.0
        if occlusion and p > 0:
            ends = _rects(
                np.array([rx, tx]),
                np.array([ry, ty]),
                blocks,
                label,
                ids,
                bounds,
                ox,
                oy,
                inv_cell,
                rows,
                cols,
            )
            seen = ends[0] >= 0 and ends[1] >= 0
            dx, dy = tx - rx, ty - ry
            length2 = dx * dx + dy * dy
            if seen and ends[0] != ends[1] and length2 >= wall2:
                n_inner = math.ceil(math.sqrt(length2) / 0.1)
                seen = _segments_clear(
                    np.array([rx]),
                    np.array([ry]),
                    np.array([dx]),
                    np.array([dy]),
                    n_inner,
                    blocks,
                    label,
                    ids,
                    bounds,
                    ox,
                    oy,
                    inv_cell,
                    rows,
                    cols,
                )[0]
            if not seen:
                p = 0.0
        p_tag = gain * p
        readings[i] = u[i] < p_tag + fp
        detections[i] = u[i] < p_tag
    return readings, detections


# ------------------------------------------------------------------------------ belief summaries


@kernel
def accessible_mass(weights: np.ndarray, rects: np.ndarray, rect_accessible: np.ndarray) -> float:
    """``ParticleFilter.accessible_mass``: numpy's sum of the weights of particles whose free
    rectangle (``rects`` (N,), -1 in a wall) is accessible (``rect_accessible`` (K,) bool)."""
    picked = np.empty(weights.size)
    n = np.int64(0)  # not 0: numba would first compile pairwise_sum for a Literal[int]
    for i in range(weights.size):
        k = rects[i]
        if k >= 0 and rect_accessible[k]:
            picked[n] = weights[i]
            n += 1
    return pairwise_sum(picked, np.int64(0), n)


@kernel
def grid_masses(
    positions: np.ndarray,
    weights: np.ndarray,
    ox: float,
    oy: float,
    inv: float,
    cols: int,
    rows: int,
) -> np.ndarray:
    """The non-zero cell masses of ``ParticleFilter.spatial_entropy``, in cell order.

    Cells of ``1 / inv`` m from ``(ox, oy)``; particles are inside the map, so their column and
    row are only clipped from above (as in the reference's ``bincount``).
    """
    mass = np.zeros(rows * cols)
    for i in range(weights.size):
        c = min(int((positions[i, 0] - ox) * inv), cols - 1)
        r = min(int((positions[i, 1] - oy) * inv), rows - 1)
        mass[r * cols + c] += weights[i]
    n = 0
    for k in range(mass.size):
        if mass[k] > 0:
            mass[n] = mass[k]
            n += 1
    return mass[:n]


@kernel
def belief_summaries(
    weights: np.ndarray,
    rects: np.ndarray,
    rect_accessible: np.ndarray,
    positions: np.ndarray,
    ox: float,
    oy: float,
    inv: float,
    cols: int,
    rows: int,
    plogp: bool,
) -> tuple[float, np.ndarray, float]:
    """:func:`accessible_mass` and :func:`grid_masses` in one call: ``(mass, cell masses,
    sum of c·log c over the cell masses c)``, the sum as numpy's ``(c * np.log(c)).sum()``
    where numpy's ``log`` is the C library's (``plogp``: :func:`libm_is_numpys`), else NaN."""
    cells = grid_masses(positions, weights, ox, oy, inv, cols, rows)
    total = math.nan
    if plogp:
        terms = np.empty(cells.size)
        for k in range(cells.size):
            terms[k] = cells[k] * math.log(cells[k])
        total = pairwise_sum(terms, np.int64(0), np.int64(cells.size))
    return accessible_mass(weights, rects, rect_accessible), cells, total


@inline
def _cell(x: float, y: float, ox: float, oy: float, inv: float, rows: int, cols: int) -> int:
    """``ObservationBuilder.cells`` of one point: flat raster index, clipped to the raster."""
    c = min(max(int((x - ox) * inv), 0), cols - 1)
    r = min(max(int((y - oy) * inv), 0), rows - 1)
    return r * cols + c


@kernel
def observations(
    particle_xy: np.ndarray,
    weights: np.ndarray,
    robot_xy: np.ndarray,
    velocities: np.ndarray,
    cos_heading: np.ndarray,
    sin_heading: np.ndarray,
    readings: np.ndarray,
    time_frac: float,
    center: np.ndarray,
    half_extent: np.ndarray,
    max_speed: float,
    obstacles: np.ndarray,
    ox: float,
    oy: float,
    inv: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``ObservationBuilder.build``: ``(rasters (m, 4, H, W), shared (3, H, W), states (m, 8))``.

    ``shared``: channel 0 the particle mass per cell over the largest, 1 ``obstacles`` (H, W),
    2 every robot's cell. Robot i's raster is ``shared`` with its own cell in channel 3, and in
    channel 2 only if another robot shares that cell. ``states`` as ``state_vectors`` with the
    heading's cosine and sine given (numpy's). float32, as the reference's casts.
    """
    rows, cols = obstacles.shape
    mass = np.zeros(rows * cols)
    for i in range(weights.size):
        mass[_cell(particle_xy[i, 0], particle_xy[i, 1], ox, oy, inv, rows, cols)] += weights[i]
    top = -math.inf
    for k in range(mass.size):
        top = max(top, mass[k])
    if top > 0:
        for k in range(mass.size):
            mass[k] /= top
    shared = np.empty((3, rows, cols), np.float32)
    for r in range(rows):
        for c in range(cols):
            shared[0, r, c] = np.float32(mass[r * cols + c])
            shared[1, r, c] = obstacles[r, c]
            shared[2, r, c] = 0.0
    m = robot_xy.shape[0]
    cells = np.empty(m, np.int64)
    counts = np.zeros(rows * cols, np.int64)
    for i in range(m):
        cells[i] = _cell(robot_xy[i, 0], robot_xy[i, 1], ox, oy, inv, rows, cols)
        counts[cells[i]] += 1
        shared[2, cells[i] // cols, cells[i] % cols] = 1.0
    hw = rows * cols
    rasters = np.empty((m, 4, rows, cols), np.float32)
    flat, source = rasters.reshape(m, 4 * hw), shared.reshape(3 * hw)  # flat loops: no slices
    for i in range(m):
        for k in range(3 * hw):
            flat[i, k] = source[k]
        for k in range(3 * hw, 4 * hw):
            flat[i, k] = 0.0
        flat[i, 2 * hw + cells[i]] = 1.0 if counts[cells[i]] > 1 else 0.0
        flat[i, 3 * hw + cells[i]] = 1.0
    states = np.empty((m, 8), np.float32)
    for i in range(m):
        row = (
            (robot_xy[i, 0] - center[0]) / half_extent[0],
            (robot_xy[i, 1] - center[1]) / half_extent[1],
            cos_heading[i],
            sin_heading[i],
            velocities[i, 0] / max_speed,
            velocities[i, 1] / max_speed,
            1.0 if readings[i] else 0.0,
            time_frac,
        )
        for k in range(8):
            states[i, k] = np.float32(min(max(row[k], -1.0), 1.0))
    return rasters, shared, states


# ------------------------------------------------------------------------------ actions


@kernel
def velocities(actions: np.ndarray, max_speed: float) -> tuple[bool, np.ndarray]:
    """``ACPParallelEnv._velocities`` after parsing: ``(finite, v)`` with ``actions`` (m, 2)
    clipped to [-1, 1], commands faster than 1 scaled to 1 (``math.hypot`` is numpy's), times
    ``max_speed`` [m/s]. ``finite`` False (and ``v`` to be ignored) on NaN/inf."""
    m = actions.shape[0]
    v = np.empty((m, 2))
    for i in range(m):
        for k in range(2):
            a = actions[i, k]
            if not math.isfinite(a):
                return False, v
            v[i, k] = min(max(a, -1.0), 1.0)
    for i in range(m):
        speed = math.hypot(v[i, 0], v[i, 1])
        for k in range(2):
            if speed > 1.0:
                v[i, k] /= speed
            v[i, k] = v[i, k] * max_speed
    return True, v
