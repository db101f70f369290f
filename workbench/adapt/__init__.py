"""Adaptation (PATERN⁺): detect visually novel terrain, extrapolate its preference from how it feels, retrain."""
