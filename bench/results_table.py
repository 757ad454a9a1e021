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
        print("| row | cov gt2gen % | cov gen2gt % | global div | local div | rec. err ×1e5 | L2 vel mm/f | "
              "L2 acc mm/f | peak jerk mm/f³ (src p99) | skating ratio | train s | card |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for row in ROWS:
            p = os.path.join(d, row + ".json")
            if not os.path.exists(p):
                print(f"| {LABELS[row]} | " + " | ".join(["(missing)"] + ["-"] * 10) + " |")
                continue
            with open(p) as f:
                r = json.load(f)
            rec = r.get("reconstruction_error")
            rec_s = "-" if not rec else " / ".join(fmt(v, 1, 1) for v in rec.values())
            pj = r["peak_jerk"]
            jerk = f"{fmt(pj['mean'], 1e3, 1)} ({fmt(pj['source_p99'], 1e3, 1)})"
            secs = read(os.path.join(d, row + ".seconds")) or "-"
            card = read(os.path.join(d, row + ".card")) or ("-" if row == "crossfade" else "?")
            label = LABELS[row]
            if os.path.exists(os.path.join(d, row + ".interrupted")):
                label += " (interrupted: fewer iterations)"
            print(f"| {label} | {fmt(r['coverage_gt2gen'], 1, 1)} | {fmt(r['coverage_gen2gt'], 1, 1)} | "
                  f"{fmt(r['global_diversity'])} | {fmt(r['local_diversity'])} | {rec_s} | "
                  f"{fmt(r['l2_velocity']['mean'], 1e3, 2)} | {fmt(r['l2_acceleration']['mean'], 1e3, 2)} | {jerk} | "
                  f"{fmt(r['foot_skating']['ratio'], 1, 2)} | {secs} | {card} |")
        print()


if __name__ == "__main__":
    main()
