"""Ingest many recordings: one task per recording on any executor, each writing its shard straight into the
dataset being built (`.OUT.incomplete`, beside OUT); a failed recording leaves the others' shards there, and
`resume` keeps every shard that is complete, verified by hash, and made from the same recording and settings."""

from __future__ import annotations

import fcntl
import json
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..datasets import load
from ..datasets.info import read_info
from ..datasets.shards import index_shards, place_shard, shard_folders, shard_name
from ..datasets.stats import per_terrain_counts
from ..datasets.writer import replaceable
from ..errors import WorkbenchError
from ..executors import Executor, Inline, Local, TaskFailed
from ..files import WriteError, check_out, install, remove, writing
from ..hashing import sha256
from . import labels as labelling
from .config import IngestConfig
from .groups import check_same_groups
from .pipeline import Labels, ShardReport, _config_dict, _size, ingest_recording

INCOMPLETE = ".incomplete"  # suffix of the folder a dataset is built in
logger = logging.getLogger("workbench.ingest")  # the package's; the command prints it on stderr


@dataclass(frozen=True)
class ShardTask:
    """One recording's work, plain data so that any executor can send it to a worker."""
    index: int  # position of the recording in the ingest
    path: str  # the recording
    out: str  # the shard folder to write (absolute, inside the dataset being built)
    config: IngestConfig
    labels: Labels
    dataset: str  # the dataset the shard is for (--out), which a write error names


def ingest_shard(task: ShardTask, progress: Callable[[str, float], None] | None = None) -> ShardReport:
    """Write one recording's shard (atomically: a shard folder is there complete or not at all)."""
    try:
        return ingest_recording(task.path, Path(task.out), task.config, task.labels, "0", progress=progress)
    except WriteError as e:  # named as the dataset asked for, not as its shard's folder under .OUT.incomplete
        raise WriteError(e.reason, task.dataset) from None


def building_path(out: Path) -> Path:
    """Where the dataset `out` is built, and where a failed ingest leaves its complete shards."""
    return out.with_name(f".{out.name}{INCOMPLETE}")


class IngestFailed(WorkbenchError):
    """Some recordings failed; the others' shards are kept for `resume`."""

    def __init__(self, failures: list[str], kept: int, building: Path):
        self.failures, self.kept, self.building = failures, kept, building
        more = f" (and {len(failures) - 1} more recordings failed, listed above)" if len(failures) > 1 else ""
        keep = (f"; the {kept} other shards are kept in {building}: fix or drop the failed recordings and rerun "
                "with --resume") if kept else ""
        # The first failure's own line, then what the command kept; what follows it (the topics present) after.
        first, _, rest = failures[0].partition("\n")
        super().__init__(f"{first}{more}{keep}" + (f"\n{rest}" if rest else ""))


def ingest(paths: Sequence[str | Path], out: str | Path, config: IngestConfig, labels: Labels,
           executor: Executor | None = None, force: bool = False, resume: bool = False, append: bool = False,
           on_shard: Callable[[ShardReport], None] | None = None,
           on_failure: Callable[[str], None] | None = None,
           progress: Callable[[str, float], None] | None = None) -> list[ShardReport]:
    """Ingest recordings into one dataset, a shard per recording, in input order.

    Same inputs, same bytes, whatever the executor.

    Args:
        paths: the recordings.
        out: the dataset folder to write (written beside it, then renamed into place).
        config: the ingest settings (`load_ingest_config`, or `IngestConfig()`: Spot, the paper's values).
        labels: `Labels(terrain=...)` for the whole of every recording, `Labels(ranges=...)` for stretches of it,
            `Labels()` for unlabeled data (adaptation's).
        executor: where the recordings' tasks run (`workbench.executors.make_executor`); default: this process.
        force: replace an existing dataset at `out`.
        resume: keep the complete shards an interrupted or failed run left, and ingest only what is missing.
        append: add the recordings as new shards after those of the dataset already at `out` (linked, not
            copied).
        on_shard: called with each finished shard's report.
        on_failure: called with the one-line message of each failed recording.
        progress: called as `progress(stage, fraction)` of the whole.

    Returns:
        One report per recording: its samples per terrain, dropped poses and warnings.

    Raises:
        WorkbenchError: for an unusable setting, recording or output; IngestFailed when recordings failed (the
            others' shards are kept for `resume`).
    """
    config.validate()
    out = Path(out)
    if not paths:
        raise WorkbenchError("no recordings to ingest")
    existing = _appending_to(out, config) if append else []
    if not append:
        check_out(out, force, replaceable=replaceable, what="dataset")
    check_same_groups(paths, config, (str(out), read_info(out).features.groups) if append else None)
    executor = executor or Inline()
    building = building_path(out)
    first = len(existing)  # index of the first new shard
    with writing(out, building), _locked(building, resume) as kept_before:
        for k, src in enumerate(existing):
            if not (building / shard_name(k) / "info.json").is_file():
                place_shard(src, building / shard_name(k))
        reports: dict[int, ShardReport] = {}
        tasks = []
        for i, p in enumerate(paths, start=first):
            shard = building / shard_name(i)
            report = _reusable(shard, Path(p), config, labels) if resume else None
            if report is not None:
                reports[i] = report
            else:
                remove(shard)
                tasks.append(ShardTask(i, str(p), str(shard.resolve()), config, labels, str(out)))
        if kept_before and not resume:
            logger.warning(f"workbench ingest: note: {building}: {kept_before} shards of an earlier ingest discarded "
                           "(--resume keeps them)")
        for i in sorted(reports):
            _tell(on_shard, reports[i])
        failures: list[str] = []
        done = len(reports)
        try:
            for k, result in _run(executor, tasks, progress, done, len(paths)):
                task = tasks[k]
                if isinstance(result, TaskFailed):
                    failures.append(result.message)
                    if on_failure:
                        on_failure(result.message)
                else:
                    assert isinstance(result, ShardReport)
                    reports[task.index] = result
                    _tell(on_shard, result)
                done += 1
                if progress and not _in_process(executor):
                    progress("shards", done / len(paths))
        except BaseException:
            _tidy(building)
            raise
        if failures:
            raise IngestFailed(failures, len(reports), building)
        index_shards(building, [shard_name(i) for i in range(first + len(paths))])
        if not append:  # again: another process may have written there meanwhile
            check_out(out, force, replaceable=replaceable, what="dataset")
        install(building, out)
    return [reports[i] for i in range(first, first + len(paths))]


def _appending_to(out: Path, config: IngestConfig) -> list[Path]:
    """The shard folders of the dataset `out` that new recordings are appended to, checked to be ingested alike."""
    if not (out / "info.json").is_file():
        raise WorkbenchError("--append needs an existing dataset there", out)
    ds = load(out)
    configs = ds.info.config.get("merged", [ds.info.config]) if isinstance(ds.info.config, dict) else []
    if any(c != _as_recorded(config) for c in configs):
        raise WorkbenchError("was ingested with other settings (its info.json's config differs from this ingest's: "
                             "give the same --topics file and workbench version)", out)
    return shard_folders(out)


def _run(executor: Executor, tasks: list[ShardTask], progress, done: int, total: int) -> Iterator[tuple[int, object]]:
    if not _in_process(executor) or progress is None:
        yield from executor.map(ingest_shard, tasks)
        return
    # In this process: progress within each recording too (stage by stage), not only as shards finish.
    for k, task in enumerate(tasks):
        def cb(stage: str, f: float, at: int = done + k) -> None:
            progress(stage, (at + f) / total)
        try:
            result: object = ingest_shard(task, progress=cb)
        except WorkbenchError as e:
            result = TaskFailed(k, str(e))
        yield k, result


def _in_process(executor: Executor) -> bool:
    return isinstance(executor, Inline) or (isinstance(executor, Local) and executor.workers == 1)


def _tell(on_shard, report: ShardReport) -> None:
    if on_shard:
        on_shard(report)


@contextmanager
def _locked(building: Path, resume: bool) -> Iterator[int]:
    """Hold the building folder for this ingest (two ingests of one dataset would trample each other's shards);
    yields how many complete shards it held already. It is removed unless complete shards are left in it."""
    building.mkdir(exist_ok=True)
    (building / "shards").mkdir(exist_ok=True)
    fd = os.open(building, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise WorkbenchError("another ingest is writing this dataset", building) from None
        _tidy(building)
        kept = _complete(building)
        if kept and not resume:
            for name in os.listdir(building / "shards"):
                remove(building / "shards" / name)
        try:
            yield kept
        except BaseException as e:
            left = _complete(building) if building.exists() else 0
            if not left:
                remove(building)
            elif not isinstance(e, WorkbenchError):  # stopped (Ctrl-C, SIGTERM): say where the work is
                logger.warning(f"workbench ingest: note: {left} complete shards kept in {building} "
                               "(rerun with --resume)")
            raise
    finally:
        os.close(fd)


def _complete(building: Path) -> int:
    shards = building / "shards"
    return sum(1 for p in shards.iterdir() if (p / "info.json").is_file()) if shards.is_dir() else 0


def _tidy(building: Path) -> None:
    """Remove what workers stopped mid-shard left (their partial folders); complete shards stay."""
    shards = building / "shards"
    if shards.is_dir():
        for p in shards.iterdir():
            if p.name.startswith(".") or not (p / "info.json").is_file():
                remove(p)


def _as_recorded(config: IngestConfig) -> dict:
    """The configuration as a shard's info.json records it (JSON: tuples read back as lists)."""
    return json.loads(json.dumps(_config_dict(config)))


def _reusable(shard: Path, recording: Path, config: IngestConfig, labels: Labels) -> ShardReport | None:
    """The report of a kept shard if it is complete, every file matches its hashes, and it was made from this
    very recording with these settings and labels; else None (it is made again)."""
    if not (shard / "info.json").is_file():
        return None
    try:
        ds = load(shard, verify=True)
    except WorkbenchError:
        return None
    if len(ds.info.sources) != 1 or ds.info.config != _as_recorded(config):
        return None
    src = ds.info.sources[0]
    try:
        if src.size_bytes != _size(recording) or src.sha256 != sha256(recording):
            return None
    except OSError:
        return None
    time_s = ds.samples["time_s"].to_numpy()
    want = labelling.assign(time_s, labels.terrain, list(labels.ranges) if labels.ranges is not None else None)
    have = ds.labels
    if len(want) != len(have) or any(a != b for a, b in zip(np.asarray(want, dtype=object), have)):
        return None
    return ShardReport(src.path, len(ds), per_terrain_counts(list(have)), dict(src.dropped), list(src.warnings),
                       float(src.duration_s or 0.0))
