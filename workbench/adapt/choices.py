"""Adaptation's choices and their defaults, light enough for the command line to import before any work."""

# Retraining's triplets and ranking pairs: "clusters" draws each label (known terrain, extrapolated cluster)
# equally often; "none" draws samples uniformly (the paper's).
BALANCE = ("clusters", "none")
DEFAULT_BALANCE = "clusters"
# An extrapolated cluster's samples in retraining: "train" all train; "stretches" the ordinary 75/25 rule.
NOVEL_SPLITS = ("train", "stretches")
DEFAULT_NOVEL_SPLIT = "train"
