"""The models each evaluated method drives with, built (and cached in a work folder) from the user's PATERN⁻
model and known datasets plus what the simulated deployment records: labeled daytime walks on the novel
terrains for the supervised baselines, and PATERN⁻'s own closed-loop runs in each environment for PATERN⁺."""

from __future__ import annotations

import functools
import json
import shutil
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..adapt.pipeline import AdaptConfig, adapt
from ..adapt.report import AdaptReport
from ..datasets.reader import load as load_dataset
from ..errors import WorkbenchError
from ..files import write_text
from ..hashing import sha256
from ..ingest.fleet import ingest
from ..ingest.pipeline import Labels
from ..models.data import check_schema, ingest_config_of, train_from_datasets
from ..models.model import PaternModel, load
from ..models.preferences import Preferences
from ..models.rca import RcaConfig, train_rca_from_datasets
from ..models.training import config_of
from ..records import RecordError, from_json, to_json
from ..sim.scenarios import scenario
from ..sim.simulate import SimConfig, simulate
from .closed_loop import LoopConfig
from .deploy import deploy, off_route_walk
from .names import ABLATIONS, DEGENERATE_SPREAD, ROUNDS, SUPPLEMENT, round_of, round_row
from .worlds import ENV_SCENARIOS, EvalWorld, robot_profile


def world_terrains() -> set[str]:
    """Every terrain the evaluation worlds contain."""
    return {t for name, _ in ENV_SCENARIOS.values() for t in
            (scenario(name).background, *(r.terrain for r in scenario(name).regions))}


# What each PATERN⁺ ablation changes: adaptation settings, and whether PATERN⁻ is retrained without f_pro jitter.
ABLATION_SETTINGS: dict[str, tuple[dict, bool]] = {
    "patern+": ({}, False),
    "patern+/rule=paper": ({"rule": "paper"}, False),
    "patern+/no_guard": ({"feature_guard": False}, False),
    "patern+/no_familiar": ({"keep_familiar": False}, False),
    "patern+/no_jitter": ({}, True),
    "patern+/balance=none": ({"balance": "none"}, False),
    "patern+/novel_split=stretches": ({"novel_split": "stretches"}, False),
    "patern+/anchor=none": ({"anchor": "none"}, False),
    SUPPLEMENT: ({}, False),  # PATERN⁺'s settings; its sources add the supplementary walks
    **{row: ({}, False) for row in ROUNDS},  # PATERN⁺'s settings; its sources add the earlier rounds' deployments
}
assert set(ABLATION_SETTINGS) == {"patern+", SUPPLEMENT, *ROUNDS, *ABLATIONS}


@dataclass(frozen=True)
class SuiteConfig:
    seed: int = 0  # walks, deployments, training and adaptation derive from it
    walk_s: float = 20.0  # labeled daytime walk on each novel terrain, s (the paper added 8 trajectories each)
    deployments: int = 2  # PATERN⁻'s closed-loop runs per environment that PATERN⁺ adapts on
    # Each deployment's recording starts with the robot standing this long at its start, as a driver records it
    # (placed, standing, then walking): the first metres keep their 2 s of IMU history and earlier camera views.
    standstill_s: float = 3.0
    heldout_s: float = 10.0  # fresh labeled walk per terrain of an environment, in its lighting: out-of-sample
    # The paper's supplementary data (its trail: "approximately five minutes of combined additional data"): per
    # novel terrain of an environment, one unlabelled walk this long in its lighting, recorded away from the scored
    # route (in the terrain's own scenario, after `standstill_s` of standing); the `patern+/supplement` row adapts
    # on it beside the deployments.
    supplement_s: float = 0.0


class Suite:
    """Builds each method's model on first use; artifacts whose inputs are unchanged are reused from `work`.
    `provenance` collects, per model built, its cost spread over the worlds' terrains and (PATERN⁺) what it
    was adapted on."""

    def __init__(self, work: Path, model_path: str, known: list[str], truth: Preferences, cfg: SuiteConfig,
                 loop: LoopConfig, log: Callable[[str], None] | None = None):
        self.work, self.model_path, self.known, self.truth, self.cfg = Path(work), model_path, known, truth, cfg
        self.loop = loop  # the deployments drive as the trials do
        self.log = log or (lambda msg: None)
        if self.work.exists() and not self.work.is_dir():
            raise WorkbenchError("the work folder must be a folder (or absent), not a file", self.work)
        self.base = load(model_path)
        # The robot the model's data came from drives and records in the worlds (its camera, body, sensors).
        self.profile = robot_profile(ingest_config_of(self.base).robot.name)
        self.known_terrains = self._check_known()
        self._models: dict[str, PaternModel | None] = {}
        # (labels, patches, views) the cost spread is measured on, loaded on first use
        self._probe: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.provenance: dict[str, dict] = {}
        self.folders: dict[str, Path] = {}  # model name -> the folder it was loaded from (what `export` reads)
        # The supplement's length is left out: only its walks and its row's model depend on it (their keys say so).
        self.inputs = {"model": sha256(model_path), "known": [sha256(k) for k in known],
                       "suite": asdict(replace(cfg, supplement_s=0.0)),
                       "truth": truth.to_json(), "workbench": __version__}

    def _check_known(self) -> set[str]:
        """The known datasets must be labeled, ranked by the truth, and the model's kind of data: found now,
        before any trial runs, rather than when the first baseline is built."""
        where = ", ".join(map(str, self.known))
        ds = load_dataset([str(k) for k in self.known] if len(self.known) > 1 else str(self.known[0]))
        check_schema(self.base, ds, where)
        labels = {t for t in ds.labels if t is not None}
        if not labels:
            raise WorkbenchError("the known datasets must be labeled (ingested with a terrain or label ranges)", where)
        unranked = sorted(labels - set(self.truth.terrains))
        if unranked:
            raise WorkbenchError(f"the operator's ranking over the evaluation worlds has no place for "
                                 f"{', '.join(unranked)}", where)
        return labels

    # -- the models
    def model(self, method: str, world: EvalWorld, adapt_world: EvalWorld | None = None) -> PaternModel | None:
        """The model `method` drives with in `world` (None: the geometric planner). PATERN⁺ and its ablations
        adapt on deployments in `adapt_world` (default: `world` itself)."""
        if method == "geometric":
            return None
        name = self.name(method, adapt_world or world)
        if name not in self._models:
            if method == "patern-":
                model = self.base
            elif method.startswith("patern+"):
                model = self._adapted(name, method, adapt_world or world)
            else:
                model = {"rca": self._rca, "fully_supervised": self._supervised}[method]()
            self.provenance.setdefault(name, {}).update(self._spread(model))
            self._models[name] = model
            self.folders.setdefault(name, Path(self.model_path) if method == "patern-" else self.work / "models" / name)
        return self._models[name]

    @staticmethod
    def name(method: str, adapt_world: EvalWorld) -> str:
        """The name of the model `method` drives with: one per environment and world seed for PATERN⁺."""
        if method.startswith("patern+"):
            return f"{method.replace('/', '_')}-{adapt_world.key}-world{adapt_world.world_seed}"
        return method

    def _rca(self) -> PaternModel:
        data = self.known + self._walks()
        cfg = RcaConfig(seed=self.cfg.seed)
        return self.cached("rca", {"data": data, "rca": asdict(cfg)},
                           lambda: train_rca_from_datasets([str(d) for d in data], cfg))

    def _supervised(self) -> PaternModel:
        data = [str(d) for d in self.known + self._walks()]
        prefs = self.truth.restricted(self.known_terrains | world_terrains())  # the walks cover the rest
        cfg = replace(config_of(self.base.meta), seed=self.cfg.seed)
        return self.cached("fully_supervised", {"data": data, "prefs": prefs.to_json()},
                           lambda: train_from_datasets(data, prefs, "operator truth (evaluate)", seed=self.cfg.seed,
                                                       config=cfg))

    def _no_jitter_base(self) -> str:
        """PATERN⁻ retrained on the known data exactly as the user's model, but without f_pro's input jitter."""
        cfg = replace(config_of(self.base.meta), feature_noise=0.0)
        known = [str(k) for k in self.known]
        self.cached("patern-_no_jitter", {"training": asdict(cfg)},
                    lambda: train_from_datasets(known, self.base.preferences, "the PATERN⁻ model's ranking",
                                                seed=cfg.seed, config=cfg))
        return str(self.work / "models" / "patern-_no_jitter")

    def _adapted(self, name: str, method: str, world: EvalWorld) -> PaternModel:
        settings, no_jitter = ABLATION_SETTINGS[method]
        deployments = self._deployments(world)
        k = round_of(method)
        for r in range(1, k):  # each earlier round's PATERN⁺ deployed, its runs recorded and aggregated
            deployments += self._deployments(world, round_row(r))
        if k > 1 and not self._still_novel(round_row(k - 1), world, deployments[-self.cfg.deployments:]):
            self.log(f"{name}: nothing in round {k - 1}'s deployments is novel to it; round {k} is round {k - 1}")
            prev = self.model(round_row(k - 1), world)
            assert prev is not None
            self.provenance[name] = {**self.provenance[self.name(round_row(k - 1), world)], "stopped_early": True}
            self.folders[name] = self.folders[self.name(round_row(k - 1), world)]
            return prev
        supplement = self._supplement(world) if method == SUPPLEMENT else []
        sources = [d["recording"] for d in deployments] + [w["recording"] for w in supplement]
        heldout = [str(p) for p in self.heldout(world)]
        base_path = self._no_jitter_base() if no_jitter else self.model_path
        cfg = AdaptConfig(seed=self.cfg.seed, **settings)
        report_path = self.work / "models" / f"{name}.report.json"
        novel = sorted(set(world.sim.world.terrains) - self.known_terrains)
        walked = {t: round(sum(d["walked_m"].get(t, 0.0) for d in deployments + supplement), 2) for t in novel}
        for t, m in walked.items():
            if m == 0:
                self.log(f"{name}: no deployment set foot on the novel terrain {t} ({_drivers(deployments)}); "
                         f"PATERN⁺ can only learn what it walked (the paper's limitation)")

        def build() -> PaternModel:
            self.log(f"adapting on {len(sources)} recording(s) ({_drivers(deployments, len(supplement))}) in "
                     f"environment {world.key} "
                     f"(world seed {world.world_seed}){f' ({method})' if method != 'patern+' else ''}")
            plus, report = adapt(base_path, self.known, sources, cfg, heldout=heldout,
                                 truth=self.truth.restricted(self.known_terrains | world_terrains()))
            for c in report.clusters:
                self.log(f"  {c.name}: {c.n_samples} samples, decision {c.decision} ({c.decided_by})")
            write_text(report_path, json.dumps(to_json(report), indent=1, allow_nan=False) + "\n")
            if plus is None:
                why = "no novel cluster could be extrapolated" if report.clusters else "nothing was novel"
                self.log(f"{name}: {why}; PATERN⁺ is PATERN⁻ here")
                return load(base_path)
            return plus

        model = self.cached(name, {"sources": [sha256(s) for s in sources], "heldout": heldout,
                                   "adapt": asdict(cfg), "no_jitter": no_jitter}, build)
        try:
            report = from_json(AdaptReport, json.loads(report_path.read_text()))
        except (RecordError, json.JSONDecodeError) as e:
            raise WorkbenchError(f"cached adapt report is damaged ({e}); delete it to rebuild", report_path) from None
        in_sample = {"metrics_before": report.metrics_before, "metrics_after": report.metrics_after}
        self.provenance[name] = {
            "adapted_in": {"env": world.key, "world_seed": world.world_seed}, "deployments": deployments,
            "supplement": supplement,
            "novel_walked_m": walked, "retrained": bool(report.retrained),
            "clusters": [{"name": c.name, "n_samples": c.n_samples, "decision": c.decision,
                          "decided_by": c.decided_by, "assigned_terrain": c.assigned_terrain, "seconds": c.seconds,
                          "metres": c.metres, "n_train": c.n_train, "n_val": c.n_val, "n_dropped": c.n_dropped}
                         for c in report.clusters],
            "warnings": report.warnings,
            "novel_fraction_by_signal": [{"source": s.source, "novel_fraction": s.novel_fraction,
                                          "novel_fraction_by_signal": s.novel_fraction_by_signal}
                                         for s in report.per_source],
            "metrics_in_sample": to_json({k: m for k, m in in_sample.items() if m is not None}),
            "metrics_out_of_sample": to_json(report.metrics_out_of_sample),
        }
        return model

    def _spread(self, model: PaternModel) -> dict[str, Any]:
        """Mean cost exp(-u_vis) per terrain of the worlds, on the known data and the daytime walks."""
        if self._probe is None:
            ds = load_dataset([str(p) for p in self.known + self._walks()])
            self._probe = (np.array(["" if t is None else t for t in ds.labels], dtype=object),
                           np.asarray(ds.patches), ds.views)
        labels, patches, views = self._probe
        _, u = model.embed_views(patches, views)
        cost = {t: round(float(np.exp(-u[labels == t]).mean()), 4) for t in sorted(world_terrains())
                if (labels == t).any()}
        spread = max(cost.values()) - min(cost.values())
        return {"cost_by_terrain": cost, "cost_spread": round(spread, 4),
                "degenerate": bool(spread < DEGENERATE_SPREAD)}

    # -- what the simulated deployment records
    def _walks(self) -> list[Path]:
        """A labeled daytime walk on each terrain of the evaluation worlds that the known data lacks."""
        novel = sorted(world_terrains() - self.known_terrains)
        return [self._labeled_walk(self.work / "walks", t, "day", self.cfg.walk_s, self.cfg.seed + 100 + i)
                for i, t in enumerate(novel)]

    def heldout(self, world: EvalWorld) -> list[Path]:
        """A fresh labeled walk on each terrain of `world` in its lighting, on seeds nothing else uses: the
        out-of-sample check of what adaptation learned."""
        if self.cfg.heldout_s <= 0:
            return []
        env = list(ENV_SCENARIOS).index(world.key)
        return [self._labeled_walk(self.work / "heldout", t, world.lighting, self.cfg.heldout_s,
                                   self.cfg.seed + 5000 + 100 * env + i)
                for i, t in enumerate(sorted(world.sim.world.terrains))]

    def _labeled_walk(self, folder: Path, terrain: str, light: str, duration: float, seed: int) -> Path:
        rec = folder / f"{terrain}-{light}-{seed}.mcap"
        self.once(rec, {"walk": terrain, "lighting": light, "s": duration, "seed": seed},
                  lambda: simulate(SimConfig.for_profile(terrain, self.profile, duration=duration, seed=seed,
                                                         lighting=light), rec))
        ds = folder / f"{terrain}-{light}-{seed}"
        self.once(ds, {"walk": terrain, "rec": sha256(rec)},
                  lambda: ingest([rec], ds, ingest_config_of(self.base), Labels(terrain=terrain), force=True))
        return ds

    def _supplement(self, world: EvalWorld) -> list[dict]:
        """One unlabelled walk of `supplement_s` per novel terrain of `world`, in its lighting, in the terrain's
        own scenario (never the scored route), on seeds nothing else uses; with the metres it walked per terrain."""
        if self.cfg.supplement_s <= 0:
            raise WorkbenchError("the supplement row needs a supplement length (--supplement SECONDS > 0)")
        env = list(ENV_SCENARIOS).index(world.key)
        out = []
        for i, t in enumerate(sorted(set(world.sim.world.terrains) - self.known_terrains)):
            seed = self.cfg.seed + 9000 + 100 * env + i
            rec = self.work / "supplement" / f"{t}-{world.lighting}-{seed}-{self.cfg.supplement_s:g}s.mcap"
            meta = rec.with_suffix(".json")
            self.once(rec, {"supplement": t, "lighting": world.lighting, "s": self.cfg.supplement_s, "seed": seed,
                            "standstill_s": self.cfg.standstill_s},
                      functools.partial(self._walk_off_route, t, world.lighting, seed, rec, meta))
            out.append(json.loads(meta.read_text()))
        return out

    def _walk_off_route(self, terrain: str, lighting: str, seed: int, rec: Path, meta: Path) -> None:
        walk = off_route_walk(terrain, lighting, seed, rec, seconds=self.cfg.supplement_s,
                              standstill_s=self.cfg.standstill_s, profile=self.profile)
        write_text(meta, json.dumps(walk, indent=1) + "\n")

    def _deployments(self, world: EvalWorld, driver: str = "patern-") -> list[dict]:
        """`driver`'s closed-loop runs in `world` (PATERN⁻'s, or an adaptation round's PATERN⁺), each written as
        a recording, on seeds the scored trials do not use (the trials are scored on other starts and noise)."""
        return [self._deployment(world, j, driver) for j in range(self.cfg.deployments)]

    def _deployment(self, world: EvalWorld, j: int, driver: str = "patern-") -> dict:
        env = list(ENV_SCENARIOS).index(world.key)
        k = 0 if driver == "patern-" else round_of(driver)
        seed = int(np.random.SeedSequence([self.cfg.seed, 7919, env, j] + ([k] if k else [])).generate_state(1)[0])
        tag = f"-round{k}" if k else ""
        rec = self.work / "deployments" / f"env{world.key}-world{world.world_seed}{tag}-{j}.mcap"
        meta = rec.with_suffix(".json")
        model = self.base if driver == "patern-" else self.model(driver, world)
        assert model is not None  # a learned driver
        extra = {"driver": driver, "driver_sha256": sha256(self.folders[self.name(driver, world)])} if k else {}
        self.once(rec, {"deployment": world.key, "world_seed": world.world_seed, "j": j, "seed": seed,
                        "start": world.start, "loop": asdict(self.loop), **extra},
                  lambda: write_text(meta, json.dumps({**deploy(world, model, seed, self.loop, rec,
                                                                self.cfg.standstill_s).to_json(), "driver": driver},
                                                      indent=1) + "\n"))
        return json.loads(meta.read_text())

    def _still_novel(self, driver: str, world: EvalWorld, deployments: list[dict]) -> bool:
        """Whether `driver`'s own deployments hold samples that are visually novel to it (a dry-run adapt)."""
        folder = str(self.folders[self.name(driver, world)])
        _, report = adapt(folder, self.known, [d["recording"] for d in deployments], AdaptConfig(seed=self.cfg.seed),
                          retrain=False)
        return report.n_flagged > 0

    # -- caching
    def _key(self, extra: dict) -> str:
        return json.dumps({**self.inputs, **extra}, sort_keys=True, default=str)

    def is_current(self, path: Path, extra: dict) -> bool:
        """Whether `path` exists and was made from this suite's inputs and `extra` (the key beside it says so)."""
        stamp = _stamp(path)
        return path.exists() and stamp.is_file() and stamp.read_text() == self._key(extra)

    def mark(self, path: Path, extra: dict) -> None:
        """Record that `path`, just made, was made from this suite's inputs and `extra`."""
        write_text(_stamp(path), self._key(extra))

    def once(self, path: Path, extra: dict, make: Callable[[], object]) -> None:
        """Make `path` with `make` unless it is current (a file or a folder; a stale folder is removed first)."""
        if self.is_current(path, extra):
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir():
            shutil.rmtree(path)
        make()
        self.mark(path, extra)

    def cached(self, name: str, extra: dict, make: Callable[[], PaternModel]) -> PaternModel:
        """The model `name` in the work folder, built by `make` unless it is current."""
        path = self.work / "models" / name
        self.once(path, extra, lambda: self.log(f"building the {name} model") or make().save(path, force=True))
        return load(path)


def _drivers(deployments: list[dict], walks: int = 0) -> str:
    """Who drove the deployments, counted: "PATERN⁻ 2, round 1 2" (and the supplement's walks)."""
    counts: dict[str, int] = {}
    for d in deployments:
        driver = d.get("driver", "patern-")
        who = "PATERN⁻" if driver == "patern-" else f"round {round_of(driver)}"
        counts[who] = counts.get(who, 0) + 1
    parts = [f"{who} {n}" for who, n in counts.items()] + ([f"supplement walks {walks}"] if walks else [])
    return ", ".join(parts)


def _stamp(path: Path) -> Path:
    """The key file beside a cached file or folder."""
    return path.with_name(f".{path.name}.key")
