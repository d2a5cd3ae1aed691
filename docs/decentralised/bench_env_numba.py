"""The env suite of `acp bench` (acp_bench.suites.bench_env) on the numba backend alone."""

import json, sys
from acp_env.backend import use_backend, warmup
from acp_bench.suites import bench_env

warmup()
with use_backend("numba"):
    records = bench_env(False)
for r in records:
    r.setdefault("params", {})["backend"] = "numba"
json.dump(records, open(sys.argv[1], "w"), indent=1)
for r in records:
    print(r["name"], r["params"], round(r["value"], 3), r["unit"])
