"""Where a macro model leaves the top-ranked candidate: the features of its choice vs candidate 0.

    PYTHONPATH=. python docs/analysis/scorer_choices.py models/macro_scorer_two_rooms \
        3000000 3000001 3000002

Runs the model's mean action on the given seeds of two_rooms and prints, over the robot
decisions that did not take candidate 0, the mean of each goal feature (train.macro) of the
chosen candidate and of candidate 0, and of candidate 0 where it was taken (README, "A
candidate scorer from a uniform start"). The model must have extra_features.
"""
import sys
import numpy as np
import acp_env
from acp_env.policies import make_policy
from acp_env.rollout import run_episode

model = sys.argv[1]
seeds = [int(s) for s in sys.argv[2:]]
rec = []
env = acp_env.parallel_env("two_rooms")
policy = make_policy("sb3", env, model=model)
inner = policy.choose
def choose(batch):
    out = inner(batch)
    for j in range(len(out)):
        rec.append((batch["goals"][j], batch["goals_extra"][j], int(out[j])))
    return out
choose.reset = inner.reset
choose.top_probabilities = inner.top_probabilities
policy.choose = choose
for s in seeds:
    m = run_episode(env, policy, seed=s).metrics
    print(s, m["completion_time_s"], m["top_candidate_frac"])
ch = np.array([r[2] for r in rec])
print("robot decisions", len(ch), "off the top candidate", int((ch != 0).sum()))
print("choice histogram", np.bincount(ch, minlength=8) / len(ch))
names = ["mass/max", "own/max", "route", "mate_route", "mate_goal", "mate_in", "dx", "dy", "cur_goal", "mass_frac",
         "score/top", "own_share", "own/all", "nbhd_own", "d_mate_goal", "d_mate"]
off = [r for r in rec if r[2] != 0]
on = [r for r in rec if r[2] == 0]
def row(r, k):
    return np.concatenate([r[0][k], r[1][k]])
chosen = np.array([row(r, r[2]) for r in off]); top = np.array([row(r, 0) for r in off])
ontop = np.array([row(r, 0) for r in on])
print(f"{'feature':12s} {'off: chosen':>12s} {'off: top':>10s} {'on: top':>10s}")
for i, n in enumerate(names):
    print(f"{n:12s} {chosen[:, i].mean():12.3f} {top[:, i].mean():10.3f} {ontop[:, i].mean():10.3f}")
