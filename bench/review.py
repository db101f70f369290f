"""Benchmark `workbench review` of a 60-second log with PATERN⁻ vs PATERN⁺: wall time, × real time, and size.

Run: python bench/review.py [--model PATERN- --compare PATERN+] [--rate HZ]
Targets (2-core machine): <= 12 s for the 60 s log (>= 5x real time); <= 30 MB per minute of log.
Without --model, PATERN⁻ is trained on the known sample logs and adapted to the novel ones first (~1 minute).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from workbench.cli import main as cli

ROOT = Path(__file__).resolve().parents[1]
RECORDINGS = ROOT / "recordings"
KNOWN = {"concrete": "concrete_day.mcap", "grass": "grass_day.bag", "marble_rocks": "marble_rocks_day.mcap"}
NOVEL = ["pebble_pavement_day.mcap", "bush_day.mcap", "grass_night.mcap", "mud_day.mcap"]
TARGET_S, TARGET_MB_MIN = 12.0, 30.0


def models(tmp: Path) -> tuple[str, str, list[str]]:
    known = []
    for terrain, rec in KNOWN.items():
        out = tmp / terrain
        cli(["ingest", str(RECORDINGS / rec), "--terrain", terrain, "--out", str(out), "--quiet"])
        known.append(str(out))
    prefs = tmp / "prefs.toml"
    prefs.write_text('order = ["concrete", "grass", "marble_rocks"]\n')
    cli(["train", *known, "--preferences", str(prefs), "--out", str(tmp / "patern-"), "--quiet"])
    cli(["adapt", str(tmp / "patern-"), "--known", *known, "--novel", *[str(RECORDINGS / n) for n in NOVEL],
         "--out", str(tmp / "patern+"), "--quiet", "--force"])
    return str(tmp / "patern-"), str(tmp / "patern+"), known


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model")
    ap.add_argument("--compare")
    ap.add_argument("--known", nargs="+")
    ap.add_argument("--rate", type=float)
    args = ap.parse_args()
    from workbench.viz.review import ReviewConfig, review_recording

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        log = tmp / "pebble_pavement_60s.mcap"  # a novel terrain, so the two models disagree
        cli(["simulate", "pebble_pavement", "--duration", "60", "--seed", "11", "--out", str(log), "--quiet"])
        if args.model:
            minus, plus, known = args.model, args.compare, args.known
        else:
            minus, plus, known = models(tmp)
        cfg = ReviewConfig() if args.rate is None else ReviewConfig(rate_hz=args.rate)
        out = tmp / "review.rrd"
        t0 = time.perf_counter()
        s = review_recording(str(log), [minus] + ([plus] if plus else []), out, cfg, known_paths=known)
        wall = time.perf_counter() - t0
    mb = s.bytes / 1e6
    mb_min = mb / (s.duration_s / 60)
    print(s.describe())
    print(f"review of a {s.duration_s:.0f} s log ({' vs '.join(s.models)}, BEV/cost/plans at {cfg.rate_hz:g} Hz): "
          f"{wall:.1f} s wall (target <= {TARGET_S:g} s), {s.duration_s / wall:.1f}x real time (target >= 5x); "
          f"{mb:.1f} MB written, {mb_min:.1f} MB per minute of log (target <= {TARGET_MB_MIN:g})")


if __name__ == "__main__":
    main()
