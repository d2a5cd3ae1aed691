"""How close each fusion strategy keeps the robots' filters to the oracle (issue 15).

    python docs/decentralised/fusion_quality.py [--seeds 2] [--steps 1500] [--out FILE.md]

The same episodes (two_rooms, 4 robots, N = 1000, the ``lawnmower`` baseline, whose motion does
not depend on any belief, so every strategy sees the same robot paths and readings) are run with
``comms.fusion`` = readings | particles | geometric on three networks, and every step compares
each robot's filter with the oracle (the filter fed every reading, on which completion is
measured). Columns, means over robots, steps and seeds:

* ``|mass - oracle|``: absolute difference of the belief mass in the accessible region (what
  ``clear`` mode ends on);
* ``TV``: total-variation distance between the robot's and the oracle's belief histograms on a
  1 m grid (0 = the same, 1 = disjoint);
* ``late clearing [s]``: per robot, the time its own belief cleared the accessible region
  minus the oracle's (episodes where both cleared);
* ``payload / msg``: items per delivered message (readings, particles, cells).
"""

from __future__ import annotations

import argparse
import statistics
from typing import Any

import numpy as np

import acp_env
import baselines
from acp_env.fusion import BeliefGrid

NETWORKS: dict[str, dict[str, Any]] = {
    "range 10 m, 30 % loss": {"comms.range": 10.0, "comms.drop": 0.3},
    "range 5 m + walls, 30 % loss, 0.4 s": {
        "comms.range": 5.0,
        "comms.line_of_sight": True,
        "comms.drop": 0.3,
        "comms.latency": 0.4,
    },
    "range inf, 30 % loss, period 1 s": {"comms.drop": 0.3, "comms.period": 1.0},
}
FUSIONS = ("readings", "particles", "geometric")


def payload_items(payload: Any) -> int:
    if isinstance(payload, tuple) and len(payload) == 2 and np.ndim(payload[1]) == 1:
        return len(payload[0])  # readings: (entries, ack); geometric: (cells, masses)
    return len(payload)  # particles: (k, 2) positions


def run(fusion: str, network: dict[str, Any], seed: int, steps: int) -> dict[str, float]:
    env = acp_env.parallel_env(
        "two_rooms", **{"belief.mode": "decentralised", "comms.fusion": fusion, **network}
    )
    obs, infos = env.reset(seed=seed)
    u = env.unwrapped
    grid = BeliefGrid(u.floorplan, 1.0)
    policy = baselines.make_policy("lawnmower", env)
    threshold = u.config.episode.clear_threshold
    mass_err, tv = [], []
    cleared: dict[int, float] = {}
    oracle_cleared = None
    items = delivered = 0
    net = u._beliefs.network
    deliver = net.deliver

    def counting_deliver(step: int, receivers: Any) -> Any:
        nonlocal items, delivered
        out = deliver(step, receivers)
        delivered += len(out)
        items += sum(payload_items(m.payload) for m in out)
        return out

    net.deliver = counting_deliver  # type: ignore[method-assign]
    for _ in range(steps):
        if not env.agents:
            break
        obs, _, _, _, infos = env.step(policy.act(obs, infos))
        oracle = u.belief
        h0 = grid.masses(grid.index(oracle.positions), oracle.weights)
        m0 = oracle.accessible_mass()
        if oracle_cleared is None and m0 < threshold:
            oracle_cleared = u.sim_time
        for i, pf in enumerate(u.beliefs):
            h = grid.masses(grid.index(pf.positions), pf.weights)
            tv.append(0.5 * float(np.abs(h - h0).sum()))
            m = pf.accessible_mass()
            mass_err.append(abs(m - m0))
            if i not in cleared and m < threshold:
                cleared[i] = u.sim_time
    late = [t - oracle_cleared for t in cleared.values()] if oracle_cleared is not None else []
    return {
        "mass": statistics.fmean(mass_err),
        "tv": statistics.fmean(tv),
        "late": statistics.fmean(late) if late else float("nan"),
        "items": items / max(delivered, 1),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--out", default=None)
    args = p.parse_args()
    lines = [
        "| network | fusion | \\|mass − oracle\\| | TV to oracle | late clearing [s] "
        "| payload / msg |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for name, network in NETWORKS.items():
        for fusion in FUSIONS:
            rows = [run(fusion, network, seed, args.steps) for seed in range(args.seeds)]
            late = [r["late"] for r in rows if not np.isnan(r["late"])]
            cells = [
                f"{statistics.fmean(r['mass'] for r in rows):.4f}",
                f"{statistics.fmean(r['tv'] for r in rows):.3f}",
                f"{statistics.fmean(late):.1f} ({len(late)}/{len(rows)})" if late else "—",
                f"{statistics.fmean(r['items'] for r in rows):.0f}",
            ]
            lines.append(f"| {name} | {fusion} | " + " | ".join(cells) + " |")
            print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
