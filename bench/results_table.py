#!/usr/bin/env python3
"""Markdown tables of bench/results.sh's output folder (one table per clip pair), printed on stdout.

usage: results_table.py OUTDIR
Reads OUTDIR/run.txt and, per pair folder, ROW.json (skelblend eval reports), ROW.seconds, ROW.card.
Standard library only.
"""
import json
import os
import sys

ROWS = ["crossfade", "ganimator", "unconditioned", "film", "all_stages", "skelblend"]
LABELS = {"crossfade": "crossfade (aligned)", "ganimator": "ganimator (`--preset ganimator`)",
          "unconditioned": "unconditioned (`cond_stages=none`)", "film": "FiLM (`cond_type=film`)",
          "all_stages": "all stages (`cond_stages=all`)", "skelblend": "skelblend default"}


def fmt(v, scale=1.0, prec=3):
    if v is None:
        return "-"
    return f"{v * scale:.{prec}f}"


def read(path):
    try:
        with open(path) as f:
            return f.read().strip()
    except OSError:
        return ""


def metric_row(label, r, rec_s, secs, card):
    """One table row from a report (a model's raw report, its 'delivered' part, or a --motion report)."""
    pj = r["peak_jerk"]
    jerk = f"{fmt(pj['mean'], 1e3, 1)} ({fmt(pj['source_p99'], 1e3, 1)})"
    pd = r.get("pose_distance") or {}
    pose = f"{fmt(pd.get('own'))} / {fmt(pd.get('other'))}"
    return (f"| {label} | {fmt(r['coverage_gt2gen'], 1, 1)} | {fmt(r['coverage_gen2gt'], 1, 1)} | "
            f"{fmt(r['global_diversity'])} | {fmt(r['local_diversity'])} | {pose} | {fmt(pd.get('coverage'), 1, 1)} | "
            f"{rec_s} | {fmt(r['l2_velocity']['mean'], 1e3, 2)} | {fmt(r['l2_acceleration']['mean'], 1e3, 2)} | {jerk} | "
            f"{fmt(r['foot_skating']['ratio'], 1, 2)} | {secs} | {card} |")


def main():
    out = sys.argv[1]
    run = read(os.path.join(out, "run.txt"))
    print("```\n" + run + "\n```\n")
    preset, iters = read(os.path.join(out, "preset")), read(os.path.join(out, "iters"))
    if preset != "paper" or not iters.isdigit() or int(iters) < 15000:
        print(f"**Not quality** (preset `{preset}`, {iters} iterations per group): these rows support no claim "
              "that one method beats another; they show that every row runs through the same code.\n")
    for pair in sorted(d for d in os.listdir(out) if os.path.isdir(os.path.join(out, d))):
        d = os.path.join(out, pair)
        print(f"### {pair} ({read(os.path.join(d, 'family'))}: {read(os.path.join(d, 'clips'))})\n")
        print("| row | cov gt2gen % | cov gen2gt % | global div | local div | pose own / other (body h.) | "
              "pose cov % | rec. err ×1e5 | L2 vel mm/f | L2 acc mm/f | peak jerk mm/f³ (src p99) | skating ratio | "
              "train s | card |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for row in ROWS:
            p = os.path.join(d, row + ".json")
            if not os.path.exists(p):
                print(f"| {LABELS[row]} | " + " | ".join(["(missing)"] + ["-"] * 12) + " |")
                continue
            with open(p) as f:
                r = json.load(f)
            rec = r.get("reconstruction_error")
            rec_s = "-" if not rec else " / ".join(fmt(v, 1, 1) for v in rec.values())
            secs = read(os.path.join(d, row + ".seconds")) or "-"
            card = read(os.path.join(d, row + ".card")) or ("-" if row == "crossfade" else "?")
            label = LABELS[row]
            if os.path.exists(os.path.join(d, row + ".interrupted")):
                label += " (interrupted: fewer iterations)"
            print(metric_row(label + (", raw" if r.get("delivered") else ""), r, rec_s, secs, card))
            if r.get("delivered"):  # what blend writes: the same model's output after the foot fix
                print(metric_row(label + ", delivered", r["delivered"], "", "", ""))
        print()


if __name__ == "__main__":
    main()
