"""Versioned on-disk datasets of paired samples: patches, proprioceptive features and labels, with provenance."""

from .checksums import full_verification
from .describe import describe, format_describe
from .info import FORMAT_VERSION, DatasetInfo, PatchInfo, SourceInfo
from .reader import Dataset, load
from .shards import merge
from .writer import DatasetWriter

__all__ = ["FORMAT_VERSION", "Dataset", "DatasetInfo", "DatasetWriter", "PatchInfo", "SourceInfo", "describe",
           "format_describe", "full_verification", "load", "merge"]
