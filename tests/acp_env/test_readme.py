"""The README's Quick start runs as written, in a fresh interpreter outside the repository."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"


def quick_start_blocks() -> list[str]:
    """The ```python blocks of the README's "## Quick start" section, in order."""
    text = README.read_text(encoding="utf-8")
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, re.DOTALL)


def test_the_quick_start_has_the_random_and_the_planner_examples() -> None:
    blocks = quick_start_blocks()
    assert len(blocks) == 2
    assert "action_space(agent).sample()" in blocks[0] and "pf_dwaa" in blocks[1]


@pytest.mark.parametrize("index", [0, 1])
def test_quick_start_block_runs(index: int, tmp_path: Path) -> None:
    code = quick_start_blocks()[index]
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "PYTHONPATH": ""}
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    if index == 1:  # the planner clears the room: a completion time, then the contacts
        completion, contacts = result.stdout.split()
        assert float(completion) > 0 and int(contacts) >= 0
        assert "step " in result.stderr  # StepProgress reported on stderr
