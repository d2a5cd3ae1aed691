"""The env suite of ``acp bench`` (``acp_bench.suites.bench_env``) on the numba backend alone.

    python docs/decentralised/bench_env_numba.py OUT.json

Prints one line per record (among them ``decentralised_step_cost_over_shared``) and writes the
records as JSON; ``acp bench --backends numba`` measures the same records with every suite.
"""

import json
import sys

from acp_bench.suites import bench_env
from acp_env.backend import use_backend, warmup

warmup()
with use_backend("numba"):
    records = bench_env(False)
for r in records:
    r.setdefault("params", {})["backend"] = "numba"
with open(sys.argv[1], "w") as f:
    json.dump(records, f, indent=1)
for r in records:
    print(r["name"], r["params"], round(r["value"], 3), r["unit"])
