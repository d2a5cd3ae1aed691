"""Numba-compiled kernels of the planners (imported only by the numba backend, see
:mod:`acp_env.backend`).

One module per area (``rrt``: the entropy RRT* growth loop of :mod:`baselines.rrt_star`). Each
kernel and every compiled function it calls live in the same file (numba's on-disk cache is keyed
on the file); the decorators and the cache-dir fallback are :mod:`acp_env._kernels`'.
"""
