#!/usr/bin/env python3
"""Markdown tables of bench/quality_length.sh's output folder: per pair, the crossfade and, per iteration
count, the raw output, the delivered output (robust foot fix) and GANimator's fix, printed on stdout.

usage: quality_table.py OUTDIR [PLOT.svg]
With PLOT.svg, also a self-contained SVG: per pair, the worst transition window's peak jerk (raw, robust
fix, GANimator's fix, crossfade) and the pose coverage against iterations per group. Standard library only.
"""
import json
import math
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
            f"{fmt(r['coverage_gt2gen'], 1, 1)} | {fmt(r.get('pace'), 1, 2)} |")


def load(d, name):
    p = os.path.join(d, name)
    if not os.path.exists(p):
        return None
    with open(p) as f:
        return json.load(f)


def worst_jerk(r):
    vals = [w["value"] for w in r["peak_jerk"]["windows"] if w["value"] is not None]
    return max(vals) if vals else None


def plot(out, path):
    """Two panels per pair (peak jerk, pose coverage) over iterations per group, log-spaced x."""
    pairs = sorted(p for p in os.listdir(out) if os.path.isdir(os.path.join(out, p)))
    W, H, pad = 360, 220, 48
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{2 * W}" height="{len(pairs) * H + 40}" '
           'font-family="sans-serif" font-size="11">', '<rect width="100%" height="100%" fill="white"/>']
    colours = {"raw": "#1f77b4", "robust fix": "#2ca02c", "GANimator's fix": "#d62728", "crossfade": "#7f7f7f"}
    for k, pair in enumerate(pairs):
        d = os.path.join(out, pair)
        iters = sorted({int(n.split(".")[0]) for n in os.listdir(d) if n.endswith(".robust.json")})
        if not iters:
            continue
        series_j = {"raw": [], "robust fix": [], "GANimator's fix": []}
        series_c = {"raw": [], "robust fix": [], "GANimator's fix": []}
        for n in iters:
            r, g = load(d, f"{n}.robust.json"), load(d, f"{n}.ganimator.json")
            for name, rep in (("raw", r), ("robust fix", r and r.get("delivered")), ("GANimator's fix",
                                                                                    g and g.get("delivered"))):
                if rep:
                    series_j[name].append((n, worst_jerk(rep) * 1e3))
                    series_c[name].append((n, (rep.get("pose_distance") or {}).get("coverage")))
        cf = load(d, "crossfade.json")
        for col, (title, series, unit) in enumerate((("peak jerk in the transition window", series_j, "mm/frame³"),
                                                     ("pose coverage, clip frames within 0.05 body h.",
                                                      series_c, "%"))):
            x0, y0 = col * W + pad, k * H + 30
            w, h = W - pad - 16, H - 70
            ys = [v for s in series.values() for _, v in s if v is not None]
            if col == 0 and cf:
                ys.append(worst_jerk(cf) * 1e3)
            top = max(ys + [1.0]) * 1.1 if col == 0 else 100.0
            lo, hi = math.log(min(iters)) - 0.3, math.log(max(iters)) + 0.3
            X = lambda n: x0 + w * (math.log(n) - lo) / (hi - lo)
            Y = lambda v: y0 + h - h * v / top
            svg.append(f'<text x="{x0}" y="{y0 - 8}">{pair}: {title}</text>')
            svg.append(f'<rect x="{x0}" y="{y0}" width="{w}" height="{h}" fill="none" stroke="#999"/>')
            svg.append(f'<text x="{x0 - 40}" y="{y0 + 10}">{top:.0f}</text><text x="{x0 - 40}" y="{y0 + h}">0</text>')
            svg.append(f'<text x="{x0 - 44}" y="{y0 + h / 2}">{unit}</text>')
            for n in iters:
                svg.append(f'<text x="{X(n) - 10}" y="{y0 + h + 14}">{n}</text>')
            svg.append(f'<text x="{x0 + w / 2 - 50}" y="{y0 + h + 28}">iterations per group</text>')
            if col == 0 and cf:
                yv = Y(worst_jerk(cf) * 1e3)
                svg.append(f'<line x1="{x0}" x2="{x0 + w}" y1="{yv:.1f}" y2="{yv:.1f}" stroke="{colours["crossfade"]}" '
                           'stroke-dasharray="4 3"/>')
            for j, (name, s) in enumerate(series.items()):
                pts = [(X(n), Y(v)) for n, v in s if v is not None]
                if pts:
                    svg.append('<polyline fill="none" stroke-width="2" stroke="' + colours[name] + '" points="' +
                               " ".join(f"{a:.1f},{b:.1f}" for a, b in pts) + '"/>')
                    for a, b in pts:
                        svg.append(f'<circle cx="{a:.1f}" cy="{b:.1f}" r="3" fill="{colours[name]}"/>')
    lx = 10
    for name, c in colours.items():
        svg.append(f'<rect x="{lx}" y="{len(pairs) * H + 22}" width="12" height="4" fill="{c}"/>'
                   f'<text x="{lx + 16}" y="{len(pairs) * H + 28}">{name}</text>')
        lx += 130
    svg.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(svg) + "\n")


def main():
    out = sys.argv[1]
    with open(os.path.join(out, "run.txt")) as f:
        print("```\n" + f.read().strip() + "\n```\n")
    for pair in sorted(p for p in os.listdir(out) if os.path.isdir(os.path.join(out, p))):
        d = os.path.join(out, pair)
        with open(os.path.join(d, "clips")) as f:
            print(f"### {pair} ({f.read().strip()})\n")
        print("| output | peak jerk in the window, mm/f³ (src p99) | L2 acc mm/f | skating ratio | "
              "pose own / other (body h.) | pose cov % | cov gt2gen % | pace |")
        print("|---|---|---|---|---|---|---|---|")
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
    if len(sys.argv) > 2:
        plot(out, sys.argv[2])


if __name__ == "__main__":
    main()
