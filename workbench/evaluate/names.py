"""The tables' column and row keys, light enough for the command line to import before any work."""

ENVS = ("1", "2-D", "2-N", "3-D", "3-N")  # world number, then -D(ay) / -N(ight) lighting
METHODS = ("geometric", "rca", "fully_supervised", "patern-", "patern+")
METHOD_NAMES = {"geometric": "Geometric-Only", "rca": "RCA", "fully_supervised": "Fully-Supervised",
                "patern-": "PATERN⁻", "patern+": "PATERN⁺"}
