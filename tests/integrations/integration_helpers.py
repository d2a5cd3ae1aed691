"""``require``: import a library of the ``integrations`` extra, or skip/fail (see conftest)."""

from __future__ import annotations

import importlib
import os
from types import ModuleType

import pytest


def require(module: str) -> ModuleType:
    """``import module``; skip (or, under ``ACP_REQUIRE_INTEGRATIONS=1``, fail) if it is missing."""
    if os.environ.get("ACP_REQUIRE_INTEGRATIONS") == "1":
        return importlib.import_module(module)
    return pytest.importorskip(module, reason="install the integrations extra: .[integrations]")
