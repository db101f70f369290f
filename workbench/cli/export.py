"""`export`: a model folder as the deployment artifact (ONNX graphs and export.json), around
`export.artifact.export`."""

from __future__ import annotations

import argparse

from .common import command, output_flags


def add_parsers(sub: argparse._SubParsersAction) -> None:
    e = command(sub, cmd_export, help="write a model's cost as ONNX graphs for deployment (patches and a whole BEV)")
    e.add_argument("model", metavar="MODEL", help="a model folder (PATERN⁻, PATERN⁺ or RCA)")
    e.add_argument("--out", required=True, metavar="DIR", help="the artifact folder to create")
    output_flags(e, force="overwrite --out if it is an earlier export", quiet="no summary")


def cmd_export(args: argparse.Namespace) -> int:
    """Write MODEL's planning cost exp(-u_vis) as two ONNX graphs: patch_cost.onnx (uint8 RGB patches N x 64 x 64 x 3
    -> cost N) and bev_cost.onnx (one uint8 RGB bird's-eye view of the documented size, with the camera's per-tile
    valid fraction -> the tile cost grid), and export.json saying how to call them. Both are checked against the
    model with onnxruntime before anything is written."""
    from ..export.artifact import export

    meta = export(args.model, args.out, force=args.force)
    if not args.quiet:
        b, t = meta["bev"], meta["tiles"]
        print(f"wrote {args.out}: patch_cost.onnx, bev_cost.onnx (BEV {b['height_px']} x {b['width_px']} px -> "
              f"{t['rows']} x {t['cols']} tiles), export.json")
    return 0
