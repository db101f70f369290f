"""Review sessions in rerun: recordings, datasets and closed-loop trials written as .rrd files."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (workbench.lazy): the package itself imports nothing heavy
    from .dataset_review import DatasetSummary, review_dataset
    from .review import review_recording
    from .review_scene import ReviewConfig, ReviewSummary
    from .trials import TrialRecorder

__all__ = ["DatasetSummary", "ReviewConfig", "ReviewSummary", "TrialRecorder", "review_dataset", "review_recording"]

__getattr__ = lazy_exports(__name__, __file__)
