#!/usr/bin/env python3
"""Markdown tables of bench/quality_length.sh's output folder: per pair, the crossfade and, per iteration
count, the raw output, the delivered output (robust foot fix) and GANimator's fix, printed on stdout.

usage: quality_table.py OUTDIR
Standard library only.
"""
import json
import os
import sys


def fmt(v, scale=1.0, prec=3):
    return "-" if v is None else f"{v * scale:.{prec}f}"


def row(label, r):
    pj, pd, fs = r["peak_jerk"], r.get("pose_distance") or {}, r["foot_skating"]
    worst = max((w["value"] for w in pj["windows"] if w["value"] is not None), default=None)
    return (f"| {label} | {fmt(worst, 1e3, 1)} ({fmt(pj['source_p99'], 1e3, 1)}) | "
            f"{fmt(r['l2_acceleration']['mean'], 1e3, 2)} | {fmt(fs['ratio'], 1, 2)} | "
            f"{fmt(pd.get('own'))} / {fmt(pd.get('other'))} | {fmt(pd.get('coverage'), 1, 1)} | "
            f"{fmt(r['coverage_gt2gen'], 1, 1)} |")


def main():
    out = sys.argv[1]
    with open(os.path.join(out, "run.txt")) as f:
        print("```\n" + f.read().strip() + "\n```\n")
    for pair in sorted(p for p in os.listdir(out) if os.path.isdir(os.path.join(out, p))):
        d = os.path.join(out, pair)
        with open(os.path.join(d, "clips")) as f:
            print(f"### {pair} ({f.read().strip()})\n")
        print("| output | peak jerk in the window, mm/f³ (src p99) | L2 acc mm/f | skating ratio | "
              "pose own / other (body h.) | pose cov % | cov gt2gen % |")
        print("|---|---|---|---|---|---|---|")
        if os.path.exists(os.path.join(d, "crossfade.json")):
            with open(os.path.join(d, "crossfade.json")) as f:
                print(row("crossfade", json.load(f)))
        iters = sorted({int(n.split(".")[0]) for n in os.listdir(d) if n.endswith(".robust.json")})
        for n in iters:
            with open(os.path.join(d, f"{n}.robust.json")) as f:
                r = json.load(f)
            print(row(f"{n} it/group, raw", r))
            if r.get("delivered"):
                print(row(f"{n} it/group, delivered (robust fix)", r["delivered"]))
            g = os.path.join(d, f"{n}.ganimator.json")
            if os.path.exists(g):
                with open(g) as f:
                    gr = json.load(f)
                if gr.get("delivered"):
                    print(row(f"{n} it/group, GANimator's fix", gr["delivered"]))
        print()


if __name__ == "__main__":
    main()
