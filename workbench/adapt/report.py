"""The adapt report as text: novelty per source and signal, the cluster decisions, in- and out-of-sample metrics."""

from __future__ import annotations

SIGNAL_NAMES = {"utility_gap": "utility gap", "vis_distance": "Φ_vis distance"}


def format_report(report: dict) -> str:
    guard = "on" if report["feature_guard"] else "off"
    lines = [f"{report['n_flagged']} of {report['n_novel_samples']} samples are visually novel "
             f"(rule {report['rule']}, feature guard {guard})"]
    for s in report["per_source"]:
        own = ", ".join(f"{SIGNAL_NAMES[k]} {f:.0%}" for k, f in s["novel_fraction_by_signal"].items())
        lines.append(f"  {s['source']}: {s['novel_fraction']:.0%} of {s['n_samples']} samples novel "
                     f"(on its own: {own})")
    if report["clusters"]:
        lines += _clusters(report)
    for key in ("metrics_before", "metrics_after"):
        if key in report:
            m = report[key]
            lines.append(f"in-sample {key.replace('_', ' ')}: novel {m['novel_fraction']:.0%}, (u_vis-u_pro)² "
                         f"{m['disagreement_mean']:.3f}, u_vis ranking {m['rank_acc_vis']:.1%}")
    if "metrics_out_of_sample" in report:
        lines += _out_of_sample(report["metrics_out_of_sample"])
    return "\n".join(lines)


def _clusters(report: dict) -> list[str]:
    rows = [["cluster", "samples", "novelty", "nearest known", "Φ_pro dist", "μ", "feel dist", "decision",
             "decided by", "rank"]]
    for c in report["clusters"]:
        # With the guard off the feature distance is still shown, but nothing was held against it.
        limit = f"{c['feature_guard']:.2f}" if report["feature_guard"] else "off"
        rows.append([c["name"], str(c["n_samples"]), f"{c['novelty_mean']:.3f}", c["nearest_known"],
                     f"{c['distance']:.2f}", f"{c['threshold']:g}", f"{c['feature_distance']:.2f}/{limit}",
                     c["decision"], c["decided_by"], str(c["assigned_rank"] or "-")])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  " + "  ".join(x.ljust(w) for x, w in zip(r, widths)) for r in rows]
    for c in report["clusters"]:
        ranges = ", ".join(f"{t['source']} {t['start_s']:.1f}-{t['end_s']:.1f} s" for t in c["time_ranges"][:4])
        lines.append(f"  {c['name']}: {c['reason']}; {ranges}")
    if report.get("needs_operator_label"):
        lines.append("needs an operator's label: " + ", ".join(report["needs_operator_label"]))
    if report.get("familiar"):
        lines.append("familiar samples retrained with their known terrain: "
                     + ", ".join(f"{t} {n}" for t, n in report["familiar"].items()))
    return lines


def _out_of_sample(oos: dict) -> list[str]:
    lines = [f"out-of-sample metrics on {len(oos['datasets'])} held-out dataset(s), "
             f"{oos['before']['n_samples']} labeled samples:"]
    for key in ("before", "after"):
        if key in oos:
            m = oos[key]
            acc = "n/a (one rank)" if m["rank_acc_vis"] is None else f"{m['rank_acc_vis']:.1%}"
            costs = ", ".join(f"{t} {c:.3f}" for t, c in m["cost_by_terrain"].items())
            lines.append(f"  {key}: u_vis ranking {acc}, novel {m['novel_fraction']:.0%}, mean cost {costs}")
    return lines
