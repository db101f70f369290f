"""Adaptation's choices and their defaults, light enough for the command line to import before any work."""

# Retraining's triplets and ranking pairs: "clusters" draws each label (known terrain, extrapolated cluster)
# equally often; "none" draws samples uniformly (the paper's).
BALANCE = ("clusters", "none")
DEFAULT_BALANCE = "clusters"
# An extrapolated cluster's samples in retraining: "train" all train; "stretches" the ordinary 75/25 rule.
NOVEL_SPLITS = ("train", "stretches")
DEFAULT_NOVEL_SPLIT = "train"
# PATERN⁺'s utility level: "base", shifted so that the known data's mean u_vis is the base model's (the planner
# reads exp(-u) against distance); "none", where retraining left it (the paper says nothing of it).
ANCHORS = ("base", "none")
DEFAULT_ANCHOR = "base"
