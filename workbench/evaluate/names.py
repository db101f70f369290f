"""The tables' column and row keys, light enough for the command line to import before any work."""

ENVS = ("1", "2-D", "2-N", "3-D", "3-N")  # world number, then -D(ay) / -N(ight) lighting
METHODS = ("geometric", "rca", "fully_supervised", "patern-", "patern+")
METHOD_NAMES = {"geometric": "Geometric-Only", "rca": "RCA", "fully_supervised": "Fully-Supervised",
                "patern-": "PATERN⁻", "patern+": "PATERN⁺"}
# `evaluate --ablations`: PATERN⁺ with one of the workbench's deviations from the paper undone.
ABLATIONS = {"patern+/rule=paper": "PATERN⁺ rule=paper", "patern+/no_guard": "PATERN⁺ no feature guard",
             "patern+/no_familiar": "PATERN⁺ no keep_familiar", "patern+/no_jitter": "PATERN⁺ no f_pro jitter",
             "patern+/balance=none": "PATERN⁺ balance=none", "patern+/novel_split=stretches":
             "PATERN⁺ novel_split=stretches", "patern+/anchor=none": "PATERN⁺ anchor=none"}
# `evaluate --adapt-world-seed A`: PATERN⁺ adapted on deployments in world A, scored in the world evaluated.
CROSS_WORLD = "patern+/other_world"
# `evaluate --supplement S`: PATERN⁺ adapted on the deployments plus an S s unlabelled walk per novel terrain.
SUPPLEMENT = "patern+/supplement"
# `evaluate --rounds K`: PATERN⁺ round k adapts on PATERN⁻'s deployments and those of rounds 1 … k-1.
MAX_ROUNDS = 4
ROUNDS = {f"patern+/round={k}": f"PATERN⁺ round {k}" for k in range(2, MAX_ROUNDS + 1)}
ROWS = (*METHODS, *ROUNDS, *ABLATIONS, CROSS_WORLD, SUPPLEMENT)  # every row a table can have, in print order
ROW_NAMES = {**METHOD_NAMES, **ROUNDS, **ABLATIONS, CROSS_WORLD: "PATERN⁺ adapted in another world",
             SUPPLEMENT: "PATERN⁺ (deployments + supplement)"}


def round_row(k: int) -> str:
    """The row of adaptation round k (1: PATERN⁺ itself)."""
    return "patern+" if k == 1 else f"patern+/round={k}"


def round_of(row: str) -> int:
    """The adaptation round a PATERN⁺ row stands for: k for `patern+/round=k`, else 1."""
    return int(row.split("=")[1]) if row in ROUNDS else 1
# `evaluate --cost-backend`: the learned methods' cost maps from the model in torch, or from its exported ONNX graph.
COST_BACKENDS = ("torch", "onnx")
DEGENERATE_SPREAD = 0.02  # a cost model whose per-terrain mean costs span less than this is a constant
