"""The tables' column and row keys, light enough for the command line to import before any work."""

ENVS = ("1", "2-D", "2-N", "3-D", "3-N")  # world number, then -D(ay) / -N(ight) lighting
METHODS = ("geometric", "rca", "fully_supervised", "patern-", "patern+")
METHOD_NAMES = {"geometric": "Geometric-Only", "rca": "RCA", "fully_supervised": "Fully-Supervised",
                "patern-": "PATERN⁻", "patern+": "PATERN⁺"}
# `evaluate --ablations`: PATERN⁺ with one of the workbench's deviations from the paper undone.
ABLATIONS = {"patern+/rule=paper": "PATERN⁺ rule=paper", "patern+/no_guard": "PATERN⁺ no feature guard",
             "patern+/no_familiar": "PATERN⁺ no keep_familiar", "patern+/no_jitter": "PATERN⁺ no f_pro jitter"}
# `evaluate --adapt-world-seed A`: PATERN⁺ adapted on deployments in world A, scored in the world evaluated.
CROSS_WORLD = "patern+/other_world"
ROWS = (*METHODS, *ABLATIONS, CROSS_WORLD)  # every row a table can have, in print order
ROW_NAMES = {**METHOD_NAMES, **ABLATIONS, CROSS_WORLD: "PATERN⁺ adapted in another world"}
# `evaluate --cost-backend`: the learned methods' cost maps from the model in torch, or from its exported ONNX graph.
COST_BACKENDS = ("torch", "onnx")
DEGENERATE_SPREAD = 0.02  # a cost model whose per-terrain mean costs span less than this is a constant
