"""numpy's ``PCG64`` stream and its standard-normal draws, compiled: the same numbers.

``np.random.default_rng`` is a ``Generator`` over a ``PCG64`` bit generator, whose 128-bit LCG
state and increment live in a C struct. :func:`state_words` gives a (4,) uint64 view of that
memory (``[state_lo, state_hi, inc_lo, inc_hi]``), and the kernels here advance it in place, so
draws made here and draws made by numpy before and after are one stream: a kernel's
``standard_normal(words, n)`` returns what ``rng.standard_normal(n)`` would have returned and
leaves ``rng`` where numpy would have left it.

Why: drawing the particle filter's 2·N normals was a third of its step under numba (numpy's
ziggurat calls its bit generator through a function pointer per draw); a ``Generator`` passed
into a jitted function costs ≈ 10 µs per call to unbox. The view is taken once per generator.

The algorithms are numpy's (``numpy/random/src/pcg64/pcg64.h``: step, then XSL-RR output;
``distributions.c``: ``random_standard_normal``, ``next_double``) with numpy's ziggurat tables
(as numba ships them for its own ``Generator`` support); the rejection branches call the C
library's ``exp`` and ``log1p`` as numpy does. :func:`state_words` returns None for any other
bit generator or a struct it does not recognise, and the caller then draws with numpy.
"""

from __future__ import annotations

import ctypes
from collections import OrderedDict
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

__all__ = ["draw_standard_normal", "standard_normal", "state_words"]

_MULT_LO = np.uint64(0x4385DF649FCCF645)  # PCG_DEFAULT_MULTIPLIER_128, low and high words
_MULT_HI = np.uint64(0x2360ED051FC65DA4)
_U1, _U8, _U11, _U58, _U63 = (np.uint64(k) for k in (1, 8, 11, 58, 63))
_LOW52 = np.uint64(0x000FFFFFFFFFFFFF)
_BYTE = np.uint64(0xFF)
_TO_DOUBLE = 1.0 / 9007199254740992.0  # 2**-53


def state_words(rng: np.random.Generator) -> np.ndarray | None:
    """(4,) uint64 view of ``rng``'s PCG64 state, or None if ``rng`` is not over ``PCG64``
    or its state struct is not laid out as expected (checked against ``bit_generator.state``).

    The view aliases memory owned by ``rng``'s bit generator: keep ``rng`` alive with it.
    """
    bit_generator = rng.bit_generator
    if type(bit_generator) is not np.random.PCG64:
        return None
    # pcg64_state {pcg64_random_t *pcg_state; ...}; pcg64_random_t {uint128 state, inc}
    inner = ctypes.c_void_p.from_address(bit_generator.ctypes.state_address).value
    if not inner:
        return None
    words = np.ctypeslib.as_array((ctypes.c_uint64 * 4).from_address(inner))
    state = bit_generator.state["state"]
    lo, hi, inc_lo, inc_hi = (int(w) for w in words)
    if lo | hi << 64 != state["state"] or inc_lo | inc_hi << 64 != state["inc"]:
        return None  # e.g. numpy built with emulated 128-bit math (high word first)
    return words


_VIEWS: OrderedDict[int, tuple[np.random.Generator, np.ndarray | None]] = OrderedDict()
_MAX_VIEWS = 64  # generators in use at once: one per env, 16 env copies in training


def draw_standard_normal(rng: np.random.Generator, n: int) -> np.ndarray:
    """``rng.standard_normal(n)``, drawn by :func:`standard_normal` when ``rng`` is over PCG64.

    The state view of each generator is made once and kept, with the generator itself (so that
    its ``id`` stays its own), for the last :data:`_MAX_VIEWS` generators used. A copy of a
    generator (``copy.deepcopy``, pickling) is another object and gets its own view.
    """
    key = id(rng)
    entry = _VIEWS.get(key)
    if entry is None:
        entry = _VIEWS[key] = (rng, state_words(rng))
        if len(_VIEWS) > _MAX_VIEWS:
            _VIEWS.popitem(last=False)
    else:
        _VIEWS.move_to_end(key)
    words = entry[1]
    return rng.standard_normal(n) if words is None else standard_normal(words, n)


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
    """``rng.standard_normal(n)`` for the generator whose :func:`state_words` is ``words``:
    numpy's ``random_standard_normal`` (ziggurat, 256 layers) n times."""
    out = np.empty(n)
    lo, hi, inc_lo, inc_hi = words[0], words[1], words[2], words[3]
    for i in range(n):
        while True:
            lo, hi, r = _step(lo, hi, inc_lo, inc_hi)
            idx = r & _BYTE
            r = r >> _U8
            rabs = (r >> _U1) & _LOW52
            x = (
                float(np.int64(rabs)) * wi_double[idx]
            )  # rabs < 2**52: exact, and a signed conversion is one instruction
            if r & _U1:
                x = -x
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
