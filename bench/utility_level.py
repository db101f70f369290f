"""Trace of a utility's level: a model's mean u_vis per known terrain beside PATERN⁻'s, and its closed-loop aligned %
in one environment as it is and with u_vis shifted (its last bias) to PATERN⁻'s mean level.

Run: python bench/utility_level.py WORLD_SEED ENV MODEL_NAME [WORK]   (a model of WORK/models, e.g. out/full-w1)
"""
import sys

import numpy as np
import torch

from workbench.datasets import load as load_ds
from workbench.evaluate.closed_loop import LoopConfig, run_trial
from workbench.evaluate.metrics import trial_metrics
from workbench.evaluate.reference import ReferenceConfig
from workbench.evaluate.run import hash_seed
from workbench.evaluate.worlds import OPERATOR_TRUTH, build
from workbench.models import load

ws, env, name = int(sys.argv[1]), sys.argv[2], sys.argv[3]
work = sys.argv[4] if len(sys.argv) > 4 else f"out/full-w{ws}"
base = load("out/demo/patern-")
plus = load(f"{work}/models/{name}")
ds = load_ds(["out/demo/concrete", "out/demo/grass", "out/demo/marble_rocks"])
labels = np.array(ds.labels)
def level(m):
    _, u = m.embed_views(np.asarray(ds.patches), ds.views)
    return {t: float(u[labels == t].mean()) for t in ("concrete", "grass", "marble_rocks")}
lb, lp = level(base), level(plus)
shift = float(np.mean([lp[t] - lb[t] for t in lb]))
print("PATERN- u", lb, "PATERN+ u", lp, "shift", round(shift, 3))
world = build(env, ws, OPERATOR_TRUTH, 1.0, ReferenceConfig())
def drive(m):
    out = []
    for k in range(5):
        tr = run_trial(world.course, m, seed=hash_seed(0, k), cfg=LoopConfig())
        out.append(trial_metrics(tr.path, world.reference_from(tr.start), world.sim.world, world.rank,
                                 tr.reached_goal, tr.duration_s, goal=world.goal).aligned_pct)
    return out
print("as adapted: aligned", [round(a, 1) for a in drive(plus)])
with torch.no_grad():
    plus.u_vis.net[-1].bias -= shift
print("level shifted: u", level(plus))
print("level shifted: aligned", [round(a, 1) for a in drive(plus)])
