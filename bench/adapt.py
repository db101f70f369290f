"""Benchmark adapting PATERN⁻ to the novel sample logs: wall time and peak memory.

Run: python bench/adapt.py          (target: <= 2 minutes on this 2-core machine)
"""

from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path

from workbench.adapt.pipeline import AdaptConfig, adapt
from workbench.adapt.report import format_report
from workbench.cli import main as cli

ROOT = Path(__file__).resolve().parents[1] / "recordings"
KNOWN = {"concrete": "concrete_day.mcap", "grass": "grass_day.bag", "marble_rocks": "marble_rocks_day.mcap"}
NOVEL = ["pebble_pavement_day.mcap", "bush_day.mcap", "grass_night.mcap", "mud_day.mcap"]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        known = []
        for terrain, rec in KNOWN.items():
            out = Path(tmp) / terrain
            cli(["ingest", str(ROOT / rec), "--terrain", terrain, "--out", str(out), "--quiet"])
            known.append(str(out))
        prefs = Path(tmp) / "prefs.toml"
        prefs.write_text('order = ["concrete", "grass", "marble_rocks"]\n')
        model = Path(tmp) / "patern-"
        cli(["train", *known, "--preferences", str(prefs), "--out", str(model), "--quiet"])
        rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        t0 = time.perf_counter()
        # The novel logs as recordings: ingesting them on the fly is part of the command's work.
        plus, report = adapt(str(model), known, [str(ROOT / n) for n in NOVEL], AdaptConfig())
        plus.save(Path(tmp) / "patern+")
        wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(format_report(report))
    print(f"adapt on the sample logs ({report.n_novel_samples} novel-source samples, 4 recordings ingested on the "
          f"fly): {wall:.1f} s wall; peak RSS {peak:.0f} MiB (before adapting: {rss_before:.0f} MiB)")


if __name__ == "__main__":
    main()
