"""PPO training speed of two checkouts of acp, measured alternately on the same machine.

``train_agent_steps_per_s`` is an absolute rate, so figures from different machines (or days on
a shared VM) do not compare; this script measures ``train.bench.measure(0)`` (the ``train``
suite's ``workers = 0`` figure) for each checkout in turn, in fresh interpreters with that
checkout first on ``PYTHONPATH``, ``--reps`` times, and prints each measure and the medians::

    git worktree add --detach /tmp/acp_b2485bf b2485bf   # the code issue 9 measured
    python docs/bench/train_ab.py /tmp/acp_b2485bf . --reps 3

Both checkouts run with the packages of the current environment.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

CODE = (
    "import json, train; from train.bench import measure; "
    "print('RESULT', json.dumps({'train': train.__file__, **measure(0, n_rollouts=5)}))"
)


def measure(tree: Path) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    proc = subprocess.run(
        [sys.executable, "-c", CODE], cwd=tree, env=env, capture_output=True, text=True
    )
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        raise SystemExit(f"{tree}: the measure failed:\n{proc.stderr[-3000:]}")
    result: dict[str, float] = json.loads(lines[0].removeprefix("RESULT "))
    if not Path(str(result.pop("train"))).resolve().is_relative_to(tree):
        raise SystemExit(f"{tree}: its train package was not the one imported")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("trees", nargs="+", type=Path, help="checkouts of acp")
    parser.add_argument("--reps", type=int, default=3, help="measures per checkout")
    args = parser.parse_args()
    trees = [t.resolve() for t in args.trees]
    rates: dict[Path, list[float]] = {t: [] for t in trees}
    for rep in range(args.reps):
        for tree in trees:
            m = measure(tree)
            rates[tree].append(m["agent_steps_per_s"])
            print(
                f"{rep} {tree}: {m['agent_steps_per_s']:,.0f} agent-steps/s (rollout"
                f" {m['rollout_agent_steps_per_s']:,.0f}, update fraction"
                f" {m['update_fraction']:.3f})",
                flush=True,
            )
    first = statistics.median(rates[trees[0]])
    for tree in trees:
        median = statistics.median(rates[tree])
        runs = ", ".join(f"{r:,.0f}" for r in rates[tree])
        print(f"{tree}: median {median:,.0f} ({runs}); {median / first:.2f}x the first")


if __name__ == "__main__":
    main()
