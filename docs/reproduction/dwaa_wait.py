"""Where a scripted team spends a two_rooms episode (REPRODUCTION.md, V-A).

Per robot: the share of the steps with more than half of its allocated belief mass in the small
room (which it cannot clear; allocating methods only), the share of the steps it stood still
(< 0.1 m/s), and the share it stood still although some (> 0), at least 1 % or at least 5 % of
its allocated mass was in the large room, where it could clear it ("parked with work"). For the
team: the times at which the belief mass left in the large room first fell below 50, 25, 10, 5,
2 and 1 % (the last is the completion time), which tell the end game from the sweep, and how
many robots had more than half of their allocated mass in the small room at each of those times.
With private beliefs (noPF-noDWAA): the mass each robot's own belief still puts in the large
room when the episode ends (the shared oracle filter, on which completion is measured, holds
every robot's readings; a robot's own holds only its own). Allocating every robot's subset at
every step for the count does not change the episode (a robot's plan only uses the subset
allocated right before it).

    python docs/reproduction/dwaa_wait.py SEED [METHOD] [OPTION=VALUE ...] [--scenario NAME]
    python docs/reproduction/dwaa_wait.py 0 pf_dwaa profile=authors
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import acp_env
from acp_env.policies import make_policy

LEVELS = (0.50, 0.25, 0.10, 0.05, 0.02, 0.01)
WORK = (0.0, 0.01, 0.05)  # reachable shares of a robot's subset ("parked with work" above them)


def _parse_value(text: str) -> object:
    """Policy options from the command line: numbers and booleans as such, else the string."""
    lowered = text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("seed", type=int)
    parser.add_argument("method", nargs="?", default="pf_dwaa")
    parser.add_argument("options", nargs="*", help="policy options NAME=VALUE")
    parser.add_argument("--scenario", default="two_rooms")
    args = parser.parse_args(argv)
    options = {k: _parse_value(v) for k, v in (item.split("=", 1) for item in args.options)}
    env = acp_env.parallel_env(args.scenario)
    policy = make_policy(args.method, env, **options)
    observations, infos = env.reset(seed=args.seed)
    policy.reset(args.seed)
    base = env.unwrapped
    small = base.floorplan.room_names.index("small")
    m = base.n_robots
    mostly_small, parked, steps = np.zeros(m), np.zeros(m), 0
    parked_with_work = np.zeros((len(WORK), m))
    crossed = dict.fromkeys(LEVELS, math.nan)
    idle_at: dict[float, int] = {}  # robots mostly allocated the small room, at each crossing
    previous = base.robot_positions.copy()
    allocating = hasattr(policy, "_subsets") and getattr(policy, "allocation", "none") != "none"
    while env.agents:
        observations, _, _, _, infos = env.step(policy.act(observations, infos))
        weights = base.belief.weights
        in_small = base.floorplan.room_of(base.belief.positions) == small
        reachable_share = np.ones(m)
        mostly_small_now = np.zeros(m, dtype=bool)
        if allocating:
            policy._allocate(list(range(m)))  # particle indices change at every resampling
            for i, subset in enumerate(policy._subsets):
                total = weights[subset].sum()
                small_mass = weights[subset][in_small[subset]].sum()
                if total > 0 and small_mass > 0.5 * total:
                    mostly_small[i] += 1
                    mostly_small_now[i] = True
                reachable_share[i] = 1.0 - small_mass / total if total > 0 else 0.0
        speed = np.hypot(*(base.robot_positions - previous).T) / base.dt
        still = speed < 0.1
        parked += still
        for k, share in enumerate(WORK):
            parked_with_work[k] += still & (
                reachable_share > share if share == 0 else reachable_share >= share
            )
        previous = base.robot_positions.copy()
        steps += 1
        mass = base.belief.accessible_mass()
        for level in LEVELS:
            if math.isnan(crossed[level]) and mass < level:
                crossed[level] = base.sim_time
                idle_at[level] = int(mostly_small_now.sum())
    metrics = base.episode_metrics()
    print(
        f"seed {args.seed}, {args.method} {options}: {base.sim_time:.1f} s, "
        f"{metrics['collisions_robot_robot']} robot-robot contacts"
    )
    print(
        "  large-room mass first below "
        + ", ".join(f"{100 * k:.0f} %: {v:.1f} s" for k, v in crossed.items())
    )
    if allocating:
        print(
            "  robots with > 50 % of their allocated mass in the small room then: "
            + ", ".join(f"{100 * k:.0f} %: {v}" for k, v in idle_at.items())
        )
        print(
            "  steps with > 50 % of the allocated mass in the small room:",
            np.round(mostly_small / steps, 2),
        )
    print("  steps parked (< 0.1 m/s):", np.round(parked / steps, 2))
    if allocating:
        for share, count in zip(WORK, parked_with_work, strict=True):
            bound = "> 0 %" if share == 0 else f">= {100 * share:.0f} %"
            print(
                f"  steps parked with {bound} of the allocated mass reachable:",
                np.round(count / steps, 2),
            )
    own = getattr(policy, "own_beliefs", [])
    if own:  # noPF-noDWAA: what each robot itself believes when the oracle filter is clear
        left = [pf.accessible_mass() for pf in own]
        print("  each robot's own belief, mass left in the large room:", np.round(left, 2))


if __name__ == "__main__":
    main()
