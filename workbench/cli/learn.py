"""`train` (PATERN⁻ from labeled datasets and a ranking), `adapt` (PATERN⁺ from new, unlabeled data) and `label`
(an operator's answer for a cluster of a PATERN⁺)."""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path
from typing import TYPE_CHECKING

from ..adapt.choices import ANCHORS, BALANCE, DEFAULT_ANCHOR, DEFAULT_BALANCE, DEFAULT_NOVEL_SPLIT, NOVEL_SPLITS
from ..devices import DEVICES, resolve_device
from ..errors import WorkbenchError
from ..files import check_out, write_text
from ..records import to_json
from .common import command, output_flags

if TYPE_CHECKING:
    from ..adapt.report import AdaptReport


def add_parsers(sub: argparse._SubParsersAction) -> None:
    t = command(sub, cmd_train, help="train PATERN⁻ from labeled datasets and an operator's ranking")
    t.add_argument("datasets", nargs="+", metavar="DATASET", help="labeled dataset folders (from ingest)")
    t.add_argument("--preferences", required=True, help='TOML: order = ["concrete", "grass", "marble_rocks"]')
    t.add_argument("--out", required=True, help="model folder to create")
    t.add_argument("--epochs", type=int, help="cap on every network's epochs (default: early stopping within 40 per "
                                             "encoder and 150 per utility; a low cap leaves the utilities unfit)")
    t.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    t.add_argument("--device", choices=DEVICES, default="cpu",
                   help="where to train: cpu (default), cuda, or auto (a CUDA GPU if torch sees one)")
    t.add_argument("--no-verify", action="store_true",
                   help="do not hash the datasets' patches.npy against info.json (for a big dataset you trust; "
                        "sizes and the other files' hashes are still checked)")
    output_flags(t, force="overwrite --out if it exists", quiet="no per-epoch progress or summary")

    a = command(sub, cmd_adapt, help="PATERN⁺: detect novel terrain, extrapolate its preference, retrain")
    a.add_argument("model", help="a PATERN⁻ model folder (from train)")
    a.add_argument("--known", nargs="+", required=True, metavar="DATASET", help="the labeled datasets it knows")
    a.add_argument("--novel", nargs="+", required=True, metavar="SOURCE",
                   help="unlabeled datasets or recordings (ingested with the model's configuration)")
    a.add_argument("--out", help="PATERN⁺ model folder to create")
    a.add_argument("--dry-run", action="store_true", help="report novelty and decisions; retrain nothing")
    a.add_argument("--report", help="also write the report as JSON here")
    a.add_argument("--threshold", type=float, default=1.0, help="μ: extrapolation distance in Φ_pro (default 1.0)")
    a.add_argument("--seed", type=int, default=0, help="random seed for clustering and retraining (default 0)")
    a.add_argument("--device", choices=DEVICES, default="cpu",
                   help="where to retrain: cpu (default), cuda, or auto (a CUDA GPU if torch sees one)")
    a.add_argument("--rule", choices=("paper", "workbench"), default="workbench",
                   help="paper: novel by (u_vis-u_pro)² alone, extrapolated within μ alone; workbench (default): "
                        "also the Φ_vis distance, and the feature guard")
    a.add_argument("--no-feature-guard", action="store_true",
                   help="extrapolate within μ alone, without checking the features (the paper's rule has none)")
    a.add_argument("--no-keep-familiar", action="store_true",
                   help="retrain on the extrapolated novel samples only, not the new logs' familiar ones")
    a.add_argument("--balance", choices=BALANCE, default=DEFAULT_BALANCE,
                   help="retraining's triplets and ranking pairs: clusters (default; each known terrain and each "
                        "extrapolated cluster drawn equally often) or none (samples uniformly, the paper)")
    a.add_argument("--novel-split", choices=NOVEL_SPLITS, default=DEFAULT_NOVEL_SPLIT,
                   help="extrapolated clusters in retraining: train (default; every sample trains, validation stays "
                        "on the known terrains) or stretches (the ordinary 75/25 rule with its guard)")
    a.add_argument("--anchor", choices=ANCHORS, default=DEFAULT_ANCHOR,
                   help="the retrained u_vis's level: base (default; the known data's mean utility kept at the base "
                        "model's, so the planner weighs preferences as before) or none (where retraining left it)")
    a.add_argument("--heldout", nargs="+", metavar="DATASET",
                   help="labeled datasets adaptation never sees: both models are measured on them (needs --truth)")
    a.add_argument("--truth", metavar="PREFS.toml",
                   help="the true ranking of the held-out terrains (TOML, as train --preferences)")
    a.add_argument("--no-verify", action="store_true",
                   help="do not hash the datasets' patches.npy against info.json (for a big dataset you trust; "
                        "sizes and the other files' hashes are still checked)")
    output_flags(a, force="overwrite --out; write it even if nothing is novel", quiet="no progress")

    lb = command(sub, cmd_label, help="PATERN⁺ with an operator's answer for one of its novel clusters")
    lb.add_argument("model", metavar="MODEL_PLUS", help="a PATERN⁺ model folder (from adapt, or from label)")
    lb.add_argument("--cluster", required=True, metavar="NAME",
                    help="the cluster: its name as adapt reported it (novel-4, novel-2≈grass) or its novel-K id")
    lb.add_argument("--as", dest="terrain", metavar="TERRAIN",
                    help="it ranks as this known terrain of the ranking; it is named novel-K=TERRAIN")
    lb.add_argument("--rank", type=int, metavar="N",
                    help="it joins rank group N of the model's ranking (1 = most preferred; the number of groups + 1: "
                         "a new least-preferred group of its own); it keeps the name novel-K")
    lb.add_argument("--out", required=True, help="PATERN⁺ model folder to create")
    lb.add_argument("--by", help="who answers, recorded in model.json (default: $USER, else \"operator\")")
    lb.add_argument("--known", nargs="+", metavar="DATASET",
                    help="the model's known datasets where they are now, if moved (in model.json's order)")
    lb.add_argument("--novel", nargs="+", metavar="SOURCE",
                    help="its novel sources where they are now, if moved (in model.json's order)")
    lb.add_argument("--base", metavar="MODEL", help="its base model (PATERN⁻) where it is now, if moved")
    lb.add_argument("--report", help="also write the re-run's adapt report as JSON here")
    lb.add_argument("--no-verify", action="store_true",
                    help="do not hash the datasets' patches.npy against info.json (their sha256 as the model "
                         "recorded them is still checked)")
    output_flags(lb, force="overwrite --out if it exists", quiet="no progress")


def cmd_train(args: argparse.Namespace) -> int:
    """Train f_vis, f_pro (triplet loss), u_vis (margin ranking) and u_pro (MSE to u_vis)."""
    from ..datasets.checksums import full_verification
    from ..models.data import train_from_datasets
    from ..models.preferences import read_preferences

    prefs = read_preferences(args.preferences)
    out = Path(args.out)
    check_out(out, args.force)
    if args.epochs is not None and args.epochs < 1:
        raise WorkbenchError(f"--epochs must be at least 1, not {args.epochs}")
    with full_verification(not args.no_verify):  # every file of every dataset hashed (once) before it is trained on
        model = train_from_datasets(args.datasets, prefs, args.preferences, seed=args.seed, epochs=args.epochs,
                                    log=None if args.quiet else _log, device=resolve_device(args.device))
    model.save(out, force=args.force)
    if not args.quiet:
        print(f"wrote {out}")
        for k, v in model.meta.metrics.items():
            print(f"  {k:<18} {v:.4f}" if isinstance(v, float) else f"  {k:<18} {v}")
    return 0


def cmd_adapt(args: argparse.Namespace) -> int:
    """Find visually novel samples in new data, cluster how they feel, give each cluster the preference of the known
    terrain it feels like (or report no_match), retrain."""
    from ..adapt.pipeline import AdaptConfig, adapt
    from ..adapt.report import format_report
    from ..datasets.checksums import full_verification
    from ..models.preferences import read_preferences

    if not args.out and not args.dry_run:
        raise WorkbenchError("adapt needs --out MODEL_PLUS (or --dry-run)")
    if args.heldout and not args.truth:
        raise WorkbenchError("--heldout needs --truth PREFS.toml, the true ranking of the held-out terrains")
    if args.truth and not args.heldout:
        raise WorkbenchError("--truth goes with --heldout DATASET... (the labeled data it ranks)")
    truth = read_preferences(args.truth) if args.truth else None
    out = Path(args.out) if args.out else None
    if out is not None:
        check_out(out, args.force)
    if args.report:
        check_out(Path(args.report), True, file=True)
    if not args.threshold > 0:
        raise WorkbenchError(f"--threshold must be positive, not {args.threshold}")
    cfg = AdaptConfig(mu=args.threshold, seed=args.seed, rule=args.rule, feature_guard=not args.no_feature_guard,
                      keep_familiar=not args.no_keep_familiar, device=resolve_device(args.device),
                      balance=args.balance, novel_split=args.novel_split, anchor=args.anchor)
    with full_verification(not args.no_verify):
        plus, report = adapt(args.model, args.known, args.novel, cfg, log=None if args.quiet else _log,
                             retrain=not args.dry_run,
                             heldout=args.heldout, truth=truth)
    print(format_report(report))
    if args.dry_run:
        print("dry run: decisions only, no model written")
        return _write_report(args, report)
    assert out is not None  # checked above: --out is required without --dry-run
    if plus is None:
        if not report.clusters:
            print("nothing novel: the model already covers these logs; no model written")
        else:
            print("no cluster could be extrapolated; no model written")
        if args.force:
            from ..models import load as load_model

            load_model(args.model).save(out, force=True)
            print(f"wrote {out} (unchanged, --force)")
    else:
        plus.save(out, force=args.force)
        print(f"wrote {out} (PATERN⁺)")
    return _write_report(args, report)


def cmd_label(args: argparse.Namespace) -> int:
    """Give one novel cluster of a PATERN⁺ model an operator's answer, for a cluster adapt reported no_match or to
    correct an extrapolated one: --as TERRAIN (it ranks as that known terrain) or --rank N (it joins rank group N,
    1 = most preferred; the number of groups + 1 makes a new least-preferred group).

    The adaptation is re-run from what model.json records (base model, known datasets, novel sources, μ, rule,
    seed; each checked by its sha256) with the operator's answers, earlier ones kept, in place of those decisions:
    the answered cluster is retrained with its new rank as adapt retrains an extrapolated one."""
    from ..adapt.label import default_by, format_label, label
    from ..datasets.checksums import full_verification

    if (args.terrain is None) == (args.rank is None):
        raise WorkbenchError("give the cluster's answer as exactly one of --as TERRAIN or --rank N")
    out = Path(args.out)
    check_out(out, args.force, replaceable=lambda p: (p / "model.json").is_file(), what="model")
    if args.report:
        check_out(Path(args.report), True, file=True)
    with full_verification(not args.no_verify):
        result = label(args.model, args.cluster, terrain=args.terrain, rank=args.rank, by=args.by or default_by(),
                       known=args.known, novel=args.novel, base=args.base, log=None if args.quiet else _log)
    print(format_label(result))
    result.model.save(out, force=args.force)
    print(f"wrote {out} (PATERN⁺)")
    return _write_report(args, result.report)


def _write_report(args: argparse.Namespace, report: AdaptReport) -> int:
    if args.report:
        write_text(args.report, json.dumps(to_json(report), indent=1, allow_nan=False) + "\n")
    return 0


def _log(msg: str) -> None:
    """Training's and adaptation's progress lines: INFO on the command's logger (`-q` leaves them out)."""
    logging.getLogger("workbench.cli").info(msg)
