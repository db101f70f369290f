"""Recordings in, labeled paired vision/proprio samples out."""
