r"""Reading YAML that may be hostile: libyaml's C parser where installed, a node budget against
alias bombs, numbers written with an exponent but no dot (``3e-4``) read as numbers, and reprs
of bounded length for error messages.

    >>> safe_load_yaml("lr: 3e-4\nsizes: &s [1, 2]\nagain: *s\n")
    {'lr': 0.0003, 'sizes': [1, 2], 'again': [1, 2]}

Every config of the project (scenarios, experiments, training configs, ``--set`` values) is read
through :func:`safe_load_yaml`.
"""

from __future__ import annotations

import re
import reprlib
from typing import Any

import yaml

__all__ = ["YAML_ALIAS_BUDGET", "safe_load_yaml", "short_repr"]

YAML_ALIAS_BUDGET = 100_000
"""Nodes that aliases may add to a YAML document beyond one per character of its text: a
document without aliases has fewer nodes than characters, so legitimate anchors fit easily and
an alias bomb (a few KB that expand to billions of nodes) is refused at load, not validated."""

_SAFE_LOADER: type[yaml.SafeLoader] = type(
    "_SafeLoader", (getattr(yaml, "CSafeLoader", yaml.SafeLoader),), {}
)
# YAML 1.1 (PyYAML) reads 3e-4 as text, since its floats need a dot; YAML 1.2 and every
# user mean a number, and numeric fields take no text, so read it as one
_SAFE_LOADER.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _tree_size(data: Any, limit: int) -> int:
    """Nodes of ``data`` counted as a tree (an aliased block once per use), at most ``limit``.

    Linear in the distinct containers (sizes are memoised by identity); raises ``ValueError``
    as soon as the count passes ``limit``, or on a recursive structure (``&a [*a]``).
    """
    sizes: dict[int, int] = {}
    open_: set[int] = set()
    stack: list[tuple[Any, bool]] = [(data, False)]

    def children(node: Any) -> list[Any]:
        return [*node.keys(), *node.values()] if isinstance(node, dict) else list(node)

    while stack:
        node, done = stack.pop()
        if not isinstance(node, dict | list):
            continue
        key = id(node)
        if done:
            size = 1 + sum(sizes.get(id(c), 1) for c in children(node))
            if size > limit:
                raise ValueError(
                    f"it expands through YAML aliases to more than {limit:,} nodes; "
                    "write the blocks out or use fewer aliases"
                )
            sizes[key] = size
            open_.discard(key)
            continue
        if key in sizes:
            continue
        if key in open_:
            raise ValueError("it holds a recursive YAML alias (a block that contains itself)")
        open_.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in children(node) if isinstance(c, dict | list))
    return sizes.get(id(data), 1)


def safe_load_yaml(text: str) -> Any:
    """``yaml.safe_load`` with libyaml's C parser where installed (~10x faster on big files)
    and a node budget: a document whose aliases expand it past ``len(text)`` +
    :data:`YAML_ALIAS_BUDGET` nodes is refused with a ``ValueError`` (bad YAML raises
    ``yaml.YAMLError``)."""
    data = yaml.load(text, Loader=_SAFE_LOADER)  # a SafeLoader (C or Python)
    if "*" in text:  # no alias without an asterisk: skip the walk for plain files
        _tree_size(data, len(text) + YAML_ALIAS_BUDGET)
    return data


def short_repr(value: Any, limit: int = 200) -> str:
    """``repr(value)`` cut to about ``limit`` characters, in bounded time on any structure."""
    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxdict, r.maxtuple, r.maxstring, r.maxother = 3, 8, 8, 8, 80, 80
    text = r.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
