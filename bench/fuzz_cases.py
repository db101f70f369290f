"""What bench/fuzz.py mutates and runs: seed inputs made with the workbench itself (short simulated logs in each
format, a ROS2 bag folder of each storage, an ingested dataset, a saved model), seeded mutations of their bytes
(bit flips, overwritten bytes, truncations, splices, length-field edits of each format's records, edits of the
JSON/YAML they hold), and the readers and loaders each case runs.

A case is (target, seed, index): its mutations come from random.Random(f"{seed}:{target}:{index}"), so a case
found once is found again (`bench/fuzz.py --target T --case I --show`)."""

from __future__ import annotations

import hashlib
import json
import math
import random
import shutil
import struct
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' log tools, beside workbench

SEED_DURATION_S = 0.5  # the recordings fuzzed: every topic and record kind of a log, in ~300 KB
DATASET_DURATION_S = 6.0  # long enough for an ingest to find samples (a few)


# --------------------------------------------------------------------------------------------------- seed inputs


def make_seeds(root: Path) -> dict[str, Path]:
    """target -> the seed input it mutates, made under `root` (once: kept where already made)."""
    from tests.ingest.logtools import to_rosbag2
    from workbench.sim.simulate import SimConfig, simulate

    seeds = {"mcap": root / "walk.mcap", "mcap-ros1": root / "walk-ros1.mcap", "bag": root / "walk.bag",
             "ros2-sqlite3": root / "walk-sqlite3", "ros2-mcap": root / "walk-mcap", "ingest": root / "ingest.mcap",
             "dataset": root / "dataset", "model": root / "model"}
    for fmt in ("mcap", "mcap-ros1", "bag"):
        if not seeds[fmt].exists():
            simulate(SimConfig("grass", duration=SEED_DURATION_S, format=fmt), seeds[fmt])
    for storage in ("sqlite3", "mcap"):
        if not seeds[f"ros2-{storage}"].exists():  # the MCAP's CDR bytes as they are, through rosbags' writer
            to_rosbag2(seeds["mcap"], seeds[f"ros2-{storage}"], storage)
    if not seeds["ingest"].exists():
        simulate(SimConfig("grass", duration=DATASET_DURATION_S), seeds["ingest"])
    if not seeds["dataset"].exists():
        _ingest(seeds["ingest"], seeds["dataset"])
    if not seeds["model"].exists():
        _model(seeds["dataset"], seeds["model"])
    return seeds


def _ingest(rec: Path, out: Path) -> None:
    from workbench.ingest.config import IngestConfig
    from workbench.ingest.pipeline import Labels, ingest_recording

    shard = out.with_name(out.name + ".one")
    ingest_recording(rec, shard, IngestConfig(), Labels(terrain="grass"), "0")
    from workbench.datasets.shards import merge

    merge([shard], out)  # the layout `workbench ingest` writes: info.json and shards/


def _model(dataset: Path, out: Path) -> None:
    """An untrained model of the dataset's features, saved as training saves one (model.json + safetensors)."""
    from workbench.datasets import load
    from workbench.models.meta import ModelMeta
    from workbench.models.model import PaternModel
    from workbench.models.networks import Architecture

    d = load(dataset)
    names = list(d.info.features.names)
    meta = ModelMeta(preferences=[["concrete"], ["grass"]], feature_names=names, feature_groups=d.info.features.groups)
    features = np.asarray(d.features)
    PaternModel(Architecture(), len(names), meta, mean=features.mean(0), std=features.std(0) + 1e-6).save(out)


def seed_files(seed: Path) -> list[Path]:
    """The files of a seed input that its mutations may change (relative to `seed`, or itself for a file)."""
    if seed.is_file():
        return [Path(seed.name)]
    return sorted(p.relative_to(seed) for p in seed.rglob("*") if p.is_file())


# --------------------------------------------------------------------------------------------------- mutations

INTERESTING = [0, 1, 2, 7, 8, 0x7F, 0x80, 0xFF, 0x100, 0xFFFF, 0x10000, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFF,
               2**32, 2**62, 2**63 - 1, 2**63, 2**64 - 1]


def _flip(data: bytearray, rng: random.Random) -> None:
    for _ in range(rng.randint(1, 8)):
        data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)


def _overwrite(data: bytearray, rng: random.Random) -> None:
    at = rng.randrange(len(data))
    n = min(rng.randint(1, 16), len(data) - at)
    fill = rng.choice([lambda: rng.randrange(256), lambda: 0, lambda: 0xFF])
    data[at:at + n] = bytes(fill() for _ in range(n))


def _truncate(data: bytearray, rng: random.Random) -> None:
    # most cuts where a file's structure is: its first and last few KB
    n = len(data)
    keep = rng.choice([rng.randrange(n), rng.randrange(min(n, 4096)), n - 1 - rng.randrange(min(n, 4096))])
    del data[max(keep, 0):]


def _splice(data: bytearray, rng: random.Random) -> None:
    n = len(data)
    a, size = rng.randrange(n), rng.randint(1, max(1, min(n // 4, 4096)))
    block = bytes(data[a:a + size])
    b = rng.randrange(n)
    kind = rng.randrange(3)
    if kind == 0:
        data[b:b] = block  # inserted
    elif kind == 1:
        data[b:b + len(block)] = block  # copied over
    else:
        del data[a:a + size]  # cut out


def _int_field(data: bytearray, at: int, width: int, rng: random.Random, old: int | None = None) -> None:
    """Overwrite the little-endian integer of `width` bytes at `at` with an interesting value."""
    if at < 0 or at + width > len(data):
        return
    if old is None:
        old = int.from_bytes(data[at:at + width], "little")
    choices = [*INTERESTING, old + 1, old - 1, old * 2, old // 2, rng.randrange(2 ** (8 * width))]
    data[at:at + width] = (rng.choice(choices) % 2 ** (8 * width)).to_bytes(width, "little")


def _mcap_records(data: bytes, start: int = 8) -> list[int]:
    """Offsets of the top-level records of an MCAP file (opcode, uint64 length), as far as they parse."""
    out, pos = [], start
    while pos + 9 <= len(data) and len(out) < 100_000:
        out.append(pos)
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        pos += 9 + length
    return out


def _bag_records(data: bytes) -> list[tuple[int, int]]:
    """(offset, header length) of a ROS1 bag's records (uint32 header length, header, uint32 data length, data)."""
    out, pos = [], 13
    while pos + 8 <= len(data) and len(out) < 100_000:
        (n,) = struct.unpack_from("<I", data, pos)
        if pos + 8 + n > len(data):
            break
        out.append((pos, n))
        (size,) = struct.unpack_from("<I", data, pos + 4 + n)
        pos += 8 + n + size
    return out


def _length(data: bytearray, rng: random.Random, name: str) -> None:
    """A length field (or another integer field) of the format's records set to an interesting value."""
    if name.endswith((".mcap",)) and (records := _mcap_records(bytes(data))):
        at = rng.choice(records)
        # the record's own length, or an integer field in its body (sizes, counts, offsets, string lengths)
        field_at = at + 1 if rng.random() < 0.5 else at + 9 + 4 * rng.randrange(12)
        _int_field(data, field_at, rng.choice([8, 4]), rng)
    elif name.endswith(".bag") and (recs := _bag_records(bytes(data))):
        at, n = rng.choice(recs)
        # the header length, the data length, or a field's length / value inside the header
        where = rng.choice([at, at + 4 + n, at + 4 + 4 * rng.randrange(max(1, n // 4))])
        _int_field(data, where, 4, rng)
    elif name.endswith(".npy") and len(data) > 10:
        _int_field(data, 8, 2, rng)  # the header's length
    elif name.endswith(".safetensors") and len(data) > 8:
        _int_field(data, 0, 8, rng)  # the JSON header's length
    elif name.endswith(".parquet") and len(data) > 8:
        _int_field(data, len(data) - 8, 4, rng)  # the footer's length
    else:  # sqlite pages and the rest: an integer field anywhere, its first 4 KB (sqlite's header) most often
        at = rng.randrange(min(len(data), 4096)) if rng.random() < 0.7 else rng.randrange(len(data))
        _int_field(data, at, rng.choice([1, 2, 4, 8]), rng)


ODD_VALUES: list[Any] = [None, True, 0, -1, 1, 2**63, 10**400, 1e308, -0.5, math.nan, math.inf, "", "x", "../..",
                         "a" * 300, [], [1], {}, {"a": 1}]


def _edit_tree(value: Any, rng: random.Random) -> Any:
    """`value` (parsed JSON/YAML) with one node replaced, deleted or duplicated."""
    path: list[Any] = []
    node = value
    while isinstance(node, (dict, list)) and node and rng.random() < 0.8:
        key = rng.choice(list(node)) if isinstance(node, dict) else rng.randrange(len(node))
        path.append(key)
        node = node[key]
    if not path:
        return rng.choice(ODD_VALUES)
    parent = value
    for key in path[:-1]:
        parent = parent[key]
    key, action = path[-1], rng.randrange(4)
    if action == 0:
        del parent[key]
    elif action == 1 and isinstance(parent, list):
        parent.insert(key, parent[key])
    elif action == 2 and isinstance(node, (int, float)) and not isinstance(node, bool):
        parent[key] = rng.choice([node + 1, node - 1, -node, node * 1000, 0, math.nan])
    else:
        parent[key] = rng.choice(ODD_VALUES)
    return value


def _structured(data: bytearray, rng: random.Random, name: str) -> bool:
    """Edit the JSON/YAML that the file is or holds (safetensors' and npy's headers); False where it holds none."""
    if name.endswith((".json", ".yaml")):
        try:
            if name.endswith(".yaml"):
                from ruamel.yaml import YAML

                tree = YAML(typ="safe").load(bytes(data).decode())
            else:
                tree = json.loads(bytes(data))
        except Exception:  # noqa: BLE001 (an earlier mutation of this case broke it: another kind is used)
            return False
        # JSON is YAML too: a metadata.yaml is written back as JSON (nan and inf as .nan / .inf)
        text = json.dumps(_edit_tree(tree, rng))
        if name.endswith(".yaml"):
            text = text.replace("NaN", ".nan").replace("-Infinity", "-.inf").replace("Infinity", ".inf")
        data[:] = text.encode()
        return True
    if name.endswith(".safetensors") and len(data) > 8:
        (n,) = struct.unpack_from("<Q", data, 0)
        try:
            header = json.loads(bytes(data[8:8 + n]))
        except ValueError:
            return False
        text = json.dumps(_edit_tree(header, rng)).encode()
        data[:8 + n] = struct.pack("<Q", len(text)) + text
        return True
    return False


MUTATIONS: list[tuple[str, Callable[..., Any]]] = [
    ("bitflip", lambda d, rng, name: _flip(d, rng)), ("bytes", lambda d, rng, name: _overwrite(d, rng)),
    ("truncate", lambda d, rng, name: _truncate(d, rng)), ("splice", lambda d, rng, name: _splice(d, rng)),
    ("length", _length), ("structured", _structured)]


def mutate(seed: Path, dst: Path, rng: random.Random, rehash: bool = False) -> list[str]:
    """Copy `seed` (a file or a folder) to `dst` and apply 1-3 mutations to its files; what was done, in words.
    `rehash` (datasets): rewrite the checksums info.json records for the changed files, so that the mutated bytes
    reach the parsers behind the hash check."""
    if seed.is_dir():
        shutil.copytree(seed, dst)
    else:
        shutil.copyfile(seed, dst)
        for side in seed.parent.glob(seed.name + ".*.json"):  # a bag's sidecar
            shutil.copyfile(side, dst.parent / (dst.name + side.name[len(seed.name):]))
    files = seed_files(dst) + ([Path(p.name) for p in dst.parent.glob(dst.name + ".*.json")] if dst.is_file() else [])
    done = []
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        rel = rng.choice(files)
        target = dst / rel if dst.is_dir() else dst.parent / rel
        data = bytearray(target.read_bytes())
        if not data:
            continue
        kind, fn = rng.choice(MUTATIONS)
        if fn(data, rng, target.name) is False:
            kind, fn = "bitflip", MUTATIONS[0][1]
            fn(data, rng, target.name)
        target.write_bytes(bytes(data))
        done.append(f"{kind} {rel}")
        if rehash and dst.is_dir() and target.parent != dst:
            _rehash(dst, target)
    return done


def _rehash(dataset: Path, changed: Path) -> None:
    """The shard's info.json checksums of `changed`, and the dataset's entry of that info.json, made to agree."""
    shard_info = changed.parent / "info.json"
    try:
        info = json.loads(shard_info.read_text())
        if changed.name != "info.json":
            role = next(r for r, name in info["files"].items() if name == changed.name)
            info["checksums"][role] = {"sha256": hashlib.sha256(changed.read_bytes()).hexdigest(),
                                       "size_bytes": changed.stat().st_size}
            shard_info.write_text(json.dumps(info, indent=1, sort_keys=True) + "\n")
        top = json.loads((dataset / "info.json").read_text())
        rel = str(changed.parent.relative_to(dataset))
        for ref in top["shards"]:
            if ref["path"] == rel:
                ref["info_sha256"] = hashlib.sha256(shard_info.read_bytes()).hexdigest()
        (dataset / "info.json").write_text(json.dumps(top, indent=1, sort_keys=True) + "\n")
        for folder in (shard_info.parent, dataset):  # and the sidecars that hash each info.json
            _resign(folder)
    except (ValueError, KeyError, TypeError, StopIteration, AttributeError, OSError):
        pass  # the mutation broke what the rehash reads: the case runs as it is


def _resign(folder: Path) -> None:
    """An `info.sha256` beside an info.json made to agree with it (`sha256sum -c` format), where there is one."""
    side = folder / "info.sha256"
    if side.is_file():
        side.write_text(f"{hashlib.sha256((folder / 'info.json').read_bytes()).hexdigest()}  info.json\n")
