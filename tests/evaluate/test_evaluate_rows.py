"""`evaluate`'s extra rows (ablations, the other world's PATERN⁺, the supplement, a second round) in a file of their
own, so that a second test worker runs them beside the quick tables (`--dist loadfile` gives a file to a worker)."""

import json

import pytest

from tests.cli_helpers import run
from tests.evaluate.test_evaluate_cli import LONG_RUN_S


def test_ablations_and_a_held_out_world_are_rows_of_their_own(trained_model, known_datasets, tmp_path):
    out = tmp_path
    js = out / "ablations.json"
    res = run("evaluate", "--env", "3", "--lighting", "night", "--methods", "patern-,patern+", "--quick",
              "--ablations", "--adapt-world-seed", "1", "--supplement", "5", "--rounds", "2", "--model", trained_model,
              "--known", *known_datasets, "--work", out / "work", "--json", js, "--quiet", timeout=LONG_RUN_S)
    assert res.returncode == 0, res.stderr
    t = json.loads(js.read_text())
    rows = {"patern-", "patern+", "patern+/rule=paper", "patern+/no_guard", "patern+/no_familiar",
            "patern+/no_jitter", "patern+/balance=none", "patern+/novel_split=stretches", "patern+/anchor=none",
            "patern+/other_world",
            "patern+/supplement", "patern+/round=2"}
    assert set(t["aligned_pct"]) == rows and all(set(v) == {"3-N"} for v in t["aligned_pct"].values())
    for line in ("PATERN⁺ rule=paper", "PATERN⁺ no feature guard", "PATERN⁺ no keep_familiar",
                 "PATERN⁺ no f_pro jitter", "PATERN⁺ balance=none", "PATERN⁺ novel_split=stretches",
                 "PATERN⁺ anchor=none",
                 "PATERN⁺ adapted in world 1", "PATERN⁺ (deployments + 5 s)", "PATERN⁺ round 2",
                 "in-sample acc", "out-of-sample acc (before -> after)"):
        assert line in res.stdout
    models = t["provenance"]["models"]
    # The supplement: one walk per novel terrain of environment 3 (bush), 5 s of it walked, off the scored route.
    sup = models["patern+_supplement-3-N-world0"]["supplement"]
    assert [w["terrain"] for w in sup] == ["bush"] and sup[0]["walked_m"]["bush"] > 2.0
    assert sup[0]["duration_s"] == pytest.approx(5.0 + 3.0, abs=0.01)  # after the 3 s standstill
    # Round 2 adapted on PATERN⁻'s deployments and round 1's own, recorded with the round-1 model driving.
    drivers = [d.get("driver", "patern-") for d in models["patern+_round=2-3-N-world0"]["deployments"]]
    assert drivers == ["patern-", "patern-", "patern+", "patern+"] or \
        models["patern+_round=2-3-N-world0"].get("stopped_early")
    for name, p in models.items():  # every cluster's samples are accounted for
        for c in p.get("clusters", []):
            if c["assigned_terrain"]:
                assert c["n_train"] + c["n_val"] + c["n_dropped"] == c["n_samples"], (name, c)
    assert models["patern+-3-N-world1"]["adapted_in"] == {"env": "3-N", "world_seed": 1}
    assert t["provenance"]["adapt_worlds"]["3-N"]["world_seed"] == 1
    # rule=paper decides by μ alone: no cluster is settled by the feature guard.
    assert all("feature_guard" not in (c["decided_by"] or "")
               for c in models["patern+_rule=paper-3-N-world0"]["clusters"])
    assert all("feature_guard" not in (c["decided_by"] or "")
               for c in models["patern+_no_guard-3-N-world0"]["clusters"])
