"""Closed-loop evaluation in the simulated worlds: reference paths, metrics, the paper's tables."""
