"""The models each evaluated method drives with, built (and cached in a work folder) from the user's PATERN⁻
model and known datasets plus what the simulated deployment records: labeled daytime walks on the novel
terrains for the supervised baselines, and a recording of each environment for PATERN⁺."""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from .. import __version__
from ..adapt.pipeline import AdaptConfig, ingest_config_of, adapt
from ..errors import WorkbenchError
from ..hashing import sha256
from ..ingest.pipeline import Labels, ingest
from ..models.model import PaternModel, load
from ..models.preferences import Preferences
from ..models.rca import RcaConfig, train_rca_from_datasets
from ..models.train_cli import train_from_datasets
from ..models.training import config_of
from ..sim import robot
from ..sim.scenarios import scenario
from ..sim.simulate import SimConfig, Simulation, simulate
from .worlds import ENV_SCENARIOS, EvalWorld

def world_terrains() -> set[str]:
    """Every terrain the evaluation worlds contain."""
    return {t for name, _ in ENV_SCENARIOS.values() for t in
            (scenario(name).background, *(r.terrain for r in scenario(name).regions))}


@dataclass(frozen=True)
class SuiteConfig:
    seed: int = 0  # walks, experience recordings, training and adaptation derive from it
    walk_s: float = 20.0  # labeled daytime walk on each novel terrain, s (the paper added 8 trajectories each)
    experience_s: float = 25.0  # each of an environment's two experience recordings for PATERN⁺, s
    train_epochs: int | None = None  # cap on training epochs of the baselines (the quick run); None: defaults


class Suite:
    """Builds each method's model on first use; artifacts whose inputs are unchanged are reused from `work`."""

    def __init__(self, work: Path, model_path: str, known: list[str], truth: Preferences, cfg: SuiteConfig,
                 log: Callable[[str], None] | None = None):
        self.work, self.model_path, self.known, self.truth, self.cfg = Path(work), model_path, known, truth, cfg
        self.log = log or (lambda msg: None)
        if self.work.exists() and not self.work.is_dir():
            raise WorkbenchError("--work must be a folder (or absent), not a file", self.work)
        self.base = load(model_path)
        self.known_terrains = self._check_known()
        self._models: dict[tuple[str, str], PaternModel | None] = {}
        self.inputs = {"model": sha256(model_path), "known": [sha256(k) for k in known], "suite": asdict(cfg),
                       "truth": truth.to_json(), "workbench": __version__}

    def _check_known(self) -> set[str]:
        """The known datasets must be labeled, ranked by the truth, and the model's kind of data: found now,
        before any trial runs, rather than when the first baseline is built."""
        from ..adapt.pipeline import check_schema
        from ..datasets.reader import load as load_dataset

        where = ", ".join(map(str, self.known))
        ds = load_dataset([str(k) for k in self.known] if len(self.known) > 1 else str(self.known[0]))
        check_schema(self.base, ds, where)
        labels = {t for t in ds.labels if t is not None}
        if not labels:
            raise WorkbenchError("--known needs labeled datasets (ingest with --terrain or --labels)", where)
        unranked = sorted(labels - set(self.truth.terrains))
        if unranked:
            raise WorkbenchError(f"the operator's ranking over the evaluation worlds has no place for "
                                 f"{', '.join(unranked)}", where)
        return labels

    # -- the models
    def model(self, method: str, world: EvalWorld) -> PaternModel | None:
        """The model `method` drives with in `world` (None: the geometric planner)."""
        if method == "geometric":
            return None
        if method == "patern-":
            return self.base
        key = (method, world.key if method == "patern+" else "all")
        if key not in self._models:
            build = {"rca": self._rca, "fully_supervised": self._supervised, "patern+": self._adapted}[method]
            self._models[key] = build(world)
        return self._models[key]

    def _rca(self, world: EvalWorld) -> PaternModel:
        data = self.known + self._walks()
        cfg = RcaConfig(seed=self.cfg.seed, **({"epochs": self.cfg.train_epochs} if self.cfg.train_epochs else {}))
        return self._cached("rca", {"data": data, "rca": asdict(cfg)},
                            lambda: train_rca_from_datasets([str(d) for d in data], cfg))

    def _supervised(self, world: EvalWorld) -> PaternModel:
        data = [str(d) for d in self.known + self._walks()]
        prefs = self.truth.restricted(self.known_terrains | world_terrains())  # the walks cover the rest
        cfg = config_of(self.base.meta)
        return self._cached("fully_supervised", {"data": data, "prefs": prefs.to_json()},
                            lambda: train_from_datasets(data, prefs, "operator truth (evaluate)", seed=self.cfg.seed,
                                                        epochs=self.cfg.train_epochs, config=cfg))

    def _adapted(self, world: EvalWorld) -> PaternModel:
        sources = [str(p) for p in self._experience(world)]
        name = f"patern+-{world.key}"

        def build() -> PaternModel:
            self.log(f"adapting PATERN⁻ on {len(sources)} recordings of environment {world.key}")
            plus, report = adapt(self.model_path, self.known, sources, AdaptConfig(seed=self.cfg.seed))
            if plus is None:
                why = "no novel cluster could be extrapolated" if report["clusters"] else "nothing was novel"
                self.log(f"{name}: {why}; PATERN⁺ is PATERN⁻ here")
                return self.base
            for c in report["clusters"]:
                self.log(f"  {c['name']}: {c['n_samples']} samples, decision {c['decision']}")
            return plus
        return self._cached(name, {"sources": sources}, build)

    # -- what the simulated deployment records
    def _walks(self) -> list[Path]:
        """A labeled daytime walk on each terrain of the evaluation worlds that the known data lacks."""
        novel = sorted(world_terrains() - self.known_terrains)
        out = []
        for i, terrain in enumerate(novel):
            rec = self.work / "walks" / f"{terrain}.mcap"
            self._once(rec, {"walk": terrain, "s": self.cfg.walk_s},
                       lambda: simulate(SimConfig(terrain, duration=self.cfg.walk_s, seed=self.cfg.seed + 100 + i), rec))
            ds = self.work / "datasets" / terrain
            self._once(ds, {"walk": terrain, "rec": sha256(rec)},
                       lambda: ingest([rec], ds, ingest_config_of(self.base), Labels(terrain=terrain), force=True))
            out.append(ds)
        return out

    def _experience(self, world: EvalWorld) -> list[Path]:
        """Two recordings in the evaluation world at its lighting: along the route, and straight to the goal."""
        sim = world.sim
        paths = {"route": np.asarray(sim.scenario.route, float),
                 "straight": np.array([world.start[:2], world.goal], float)}
        out = []
        env = list(ENV_SCENARIOS).index(world.key)
        for j, (kind, waypoints) in enumerate(paths.items()):
            rec = self.work / "experience" / f"env{world.key}-{kind}.mcap"
            config = replace(sim.config, duration=self.cfg.experience_s, seed=self.cfg.seed + 1000 + 10 * env + j)
            rng = np.random.default_rng([self.cfg.seed, env, j])
            traj = robot.follow(waypoints, config.robot, rng, max_duration=self.cfg.experience_s)
            run = Simulation(config, sim.scenario, sim.world, traj, float(traj.t[-1]))
            # The world is fixed by its scenario and seed; the walk by its waypoints and the seeds above.
            self._once(rec, {"experience": world.key, "kind": kind, "world_seed": sim.config.seed,
                             "lighting": world.lighting, "waypoints": waypoints.round(6).tolist()},
                       lambda: simulate(config, rec, sim=run))
            out.append(rec)
        return out

    # -- caching
    def _key(self, extra: dict) -> str:
        return json.dumps({**self.inputs, **extra}, sort_keys=True, default=str)

    def _once(self, path: Path, extra: dict, make: Callable[[], object]) -> None:
        stamp = path.with_name(f".{path.name}.key")
        key = self._key(extra)
        if path.exists() and stamp.is_file() and stamp.read_text() == key:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir():
            shutil.rmtree(path)
        make()
        stamp.write_text(key)

    def _cached(self, name: str, extra: dict, make: Callable[[], PaternModel]) -> PaternModel:
        path = self.work / "models" / name
        self._once(path, extra, lambda: self.log(f"building the {name} model") or make().save(path, force=True))
        return load(path)
