"""Where a scripted team spends a two_rooms episode (REPRODUCTION.md, V-A).

Per robot: the share of the steps with more than half of its allocated belief mass in the small
room (which it cannot clear; allocating methods only) and the share of the steps it stood still
(< 0.1 m/s). Allocating every robot's subset at every step for the count does not change the
episode (a robot's plan only uses the subset allocated right before it).

    python docs/reproduction/dwaa_wait.py SEED [METHOD] [OPTION=VALUE ...]
    python docs/reproduction/dwaa_wait.py 0 pf_dwaa profile=authors
"""

from __future__ import annotations

import sys

import numpy as np

import acp_env
from acp_env.policies import make_policy


def main(argv: list[str]) -> None:
    seed = int(argv[0])
    method = argv[1] if len(argv) > 1 else "pf_dwaa"
    options = dict(item.split("=", 1) for item in argv[2:])
    env = acp_env.parallel_env("two_rooms")
    policy = make_policy(method, env, **options)
    observations, infos = env.reset(seed=seed)
    policy.reset(seed)
    base = env.unwrapped
    small = base.floorplan.room_names.index("small")
    m = base.n_robots
    mostly_small, parked, steps = np.zeros(m), np.zeros(m), 0
    previous = base.robot_positions.copy()
    allocate = getattr(policy, "_allocate", None) if hasattr(policy, "_subsets") else None
    while env.agents:
        observations, _, _, _, infos = env.step(policy.act(observations, infos))
        weights = base.belief.weights
        in_small = base.floorplan.room_of(base.belief.positions) == small
        if allocate is not None and policy.allocation != "none":
            allocate(list(range(m)))  # particle indices change at every resampling
            for i, subset in enumerate(policy._subsets):
                total = weights[subset].sum()
                if total > 0 and weights[subset][in_small[subset]].sum() > 0.5 * total:
                    mostly_small[i] += 1
        speed = np.hypot(*(base.robot_positions - previous).T) / base.dt
        parked += speed < 0.1
        previous = base.robot_positions.copy()
        steps += 1
    metrics = base.episode_metrics()
    print(
        f"seed {seed}, {method} {options}: {base.sim_time:.1f} s, "
        f"{metrics['collisions_robot_robot']} robot-robot contacts"
    )
    print("  steps with > 50 % of the allocated mass in the small room:", mostly_small / steps)
    print("  steps parked (< 0.1 m/s):", np.round(parked / steps, 2))


if __name__ == "__main__":
    main(sys.argv[1:])
