"""A view of a numpy ``Generator``'s PCG64 state, for kernels that draw from its stream.

``np.random.default_rng`` is a ``Generator`` over a ``PCG64`` bit generator, whose 128-bit LCG
state and increment live in a C struct. :func:`state_words` gives a (4,) uint64 view of that
memory (``[state_lo, state_hi, inc_lo, inc_hi]``). The kernels of ``acp_env._kernels.env``
(``standard_normal``, ``pf_step``) advance it in place with numpy's algorithms, so draws made
there and draws made by numpy before and after are one stream: ``standard_normal(words, n)``
returns what ``rng.standard_normal(n)`` would have returned and leaves ``rng`` where numpy would
have left it.

Why: drawing the particle filter's 2·N normals was a third of its step under numba (numpy's
ziggurat calls its bit generator through a function pointer per draw), and a ``Generator``
passed into a jitted function costs ≈ 10 µs per call to unbox. The view is made once per
generator (:func:`words_of`).
"""

from __future__ import annotations

import ctypes
from collections import OrderedDict

import numpy as np

__all__ = ["state_words", "words_of"]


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


def words_of(rng: np.random.Generator) -> np.ndarray | None:
    """:func:`state_words` of ``rng``, made once and kept, with the generator itself (so that
    its ``id`` stays its own), for the last :data:`_MAX_VIEWS` generators used. A copy of a
    generator (``copy.deepcopy``, pickling) is another object and gets its own view."""
    key = id(rng)
    entry = _VIEWS.get(key)
    if entry is None:
        entry = _VIEWS[key] = (rng, state_words(rng))
        if len(_VIEWS) > _MAX_VIEWS:
            _VIEWS.popitem(last=False)
    else:
        _VIEWS.move_to_end(key)
    return entry[1]
