"""Functions stay short enough to read as their steps: none over 60 lines (docstring included).

The functions listed in ``LONGER`` are known exceptions, each with its reason; a new long
function fails here with its place and length.
"""

from __future__ import annotations

import ast
from pathlib import Path

MAX_LINES = 60
PACKAGES = ("acp_env", "acp_eval", "acp_bench", "baselines", "train")
ROOT = Path(__file__).resolve().parents[1]

LONGER = {
    # numba kernels: one compiled loop each, kept whole so the compiler sees it (issue 9);
    # pf_step's 26 arguments and its call of pf_predict_pairs with 23 are 50 of its lines
    "acp_env/_kernels/env.py": {
        "likelihood_pairs",
        "observations",
        "pf_predict",
        "pf_predict_pairs",
        "pf_step",
        "sample_readings",
    },
    "baselines/_kernels/rrt.py": {"_choose_parent", "_rewire", "grow"},
    # the printed Algorithm 2's divide loop, kept whole to read beside the paper
    "baselines/allocation.py": {"_divide"},
}


def long_functions(root: Path = ROOT) -> list[tuple[str, str, int]]:
    """``(path, name, lines)`` of every function of the packages over :data:`MAX_LINES`."""
    out = []
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    assert node.end_lineno is not None
                    lines = node.end_lineno - node.lineno + 1
                    if lines > MAX_LINES:
                        out.append((path.relative_to(root).as_posix(), node.name, lines))
    return out


def test_no_function_is_over_60_lines_but_the_known_exceptions() -> None:
    new = [
        f"{path}: {name} ({lines} lines)"
        for path, name, lines in long_functions()
        if name not in LONGER.get(path, set())
    ]
    assert not new, f"split these functions into their steps (<= {MAX_LINES} lines): {new}"


def test_the_check_finds_a_long_function(tmp_path: Path) -> None:
    (tmp_path / "baselines").mkdir()
    body = "\n".join(f"    x{k} = {k}" for k in range(MAX_LINES))
    (tmp_path / "baselines" / "m.py").write_text(f"def f() -> None:\n{body}\n")
    assert long_functions(tmp_path) == [("baselines/m.py", "f", MAX_LINES + 1)]
