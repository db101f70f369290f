"""Adapt-only ablations: PATERN⁺'s out-of-sample u_vis ranking accuracy per environment and world seed, for each
row given (`patern+` and its ablation rows), adapted on PATERN⁻'s deployments as `evaluate` builds them (the models
are cached in out/full-w{0,1}, the work folders of the full tables, and reused there). No closed-loop trial runs.

Run: python bench/adapt_ablations.py patern+,patern+/balance=none,patern+/novel_split=stretches
"""

import json
import sys
import time
from pathlib import Path

from workbench.evaluate.closed_loop import LoopConfig
from workbench.evaluate.reference import ReferenceConfig
from workbench.evaluate.suite import Suite, SuiteConfig
from workbench.evaluate.worlds import OPERATOR_TRUTH, build

rows = sys.argv[1].split(",")
out = {}
known = ["out/demo/concrete", "out/demo/grass", "out/demo/marble_rocks"]
for ws in (0, 1):
    suite = Suite(Path(f"out/full-w{ws}"), "out/demo/patern-", known, OPERATOR_TRUTH, SuiteConfig(), LoopConfig(),
                  log=lambda m: print(m, file=sys.stderr, flush=True))
    for env in ("2-D", "2-N", "3-D", "3-N"):
        world = build(env, ws, OPERATOR_TRUTH, 1.0, ReferenceConfig())
        for row in rows:
            t0 = time.time()
            suite.model(row, world)
            p = suite.provenance[suite.name(row, world)]
            oos = p["metrics_out_of_sample"]
            rec = {"before": oos["before"]["rank_acc_vis"], "after": (oos.get("after") or {}).get("rank_acc_vis"),
                   "cost_after": (oos.get("after") or {}).get("cost_by_terrain"),
                   "in_sample_after": p["metrics_in_sample"].get("metrics_after", {}).get("rank_acc_vis"),
                   "clusters": [(c["name"], c["n_samples"], c["n_train"]) for c in p["clusters"]],
                   "novel_walked_m": p["novel_walked_m"], "s": round(time.time() - t0)}
            out[f"w{ws} {env} {row}"] = rec
            print(f"w{ws} {env} {row}: {json.dumps(rec)}", flush=True)
json.dump(out, open(f"out/campaign_a_{'_'.join(r.replace('/', '-') for r in rows)}.json", "w"), indent=1)
