"""Planning on learned terrain costs: the bird's-eye view, cost maps, a fused world cost grid and a DWA planner."""
